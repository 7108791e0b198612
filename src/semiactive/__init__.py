"""semiactive: semi-active MR-damper vehicle suspensions — simulate, identify, control.

Implements the adaptive semi-active suspension of the Nonlinear Dynamics paper with DOI
10.1007/s11071-014-1844-9 (quarter car, modified LuGre MR damper, Lyapunov-based adaptive
control). Equation numbers ``(n)`` in the code are the paper's.

The code is in subpackages by layer, each importing only the layers below it: ``core``,
``io``, ``models``, ``analysis``, ``control``, ``sim`` and ``ident``, ``studies``, ``cli``.
The names below are imported on first use (PEP 562), so that ``import semiactive`` and the
command line start at once and load numba, SciPy or matplotlib only when a command needs them.
"""

from importlib import import_module

_LAZY = {
    "AdaptiveController": "control.adaptive",
    "AdaptiveGains": "control.adaptive",
    "ConstantVoltage": "control.controllers",
    "Controller": "control.controllers",
    "ForceTrackingController": "control.controllers",
    "Passive": "control.controllers",
    "controller_kernel": "control.controllers",
    "LinearDamper": "models.dampers",
    "ModifiedLuGre": "models.dampers",
    "default_damper": "models.dampers",
    "SimulationResult": "sim.engine",
    "simulate": "sim.engine",
    "InputError": "core.errors",
    "Outcome": "core.errors",
    "SimulationError": "core.errors",
    "hinf_norm": "control.robust",
    "hinf_synthesis": "control.robust",
    "FullCar": "models.vehicles",
    "HalfCar": "models.vehicles",
    "QuarterCar": "models.vehicles",
}
_MODULES = {
    "controllers": "control.controllers",
    "dampers": "models.dampers",
    "datasets": "ident.datasets",
    "metrics": "analysis.metrics",
    "registry": "control.registry",
    "roads": "models.roads",
    "vehicles": "models.vehicles",
}

__all__ = sorted([*_LAZY, *_MODULES, "__version__"])


def __getattr__(name: str):
    if name == "__version__":
        value = import_module(".core.version", __name__).__version__
    elif name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    elif name in _MODULES:
        value = import_module(f".{_MODULES[name]}", __name__)
    else:
        raise AttributeError(f"module 'semiactive' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
