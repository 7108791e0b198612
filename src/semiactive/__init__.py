"""semiactive: semi-active MR-damper vehicle suspensions — simulate, identify, control.

Implements the adaptive semi-active suspension of the Nonlinear Dynamics paper with DOI
10.1007/s11071-014-1844-9 (quarter car, modified LuGre MR damper, Lyapunov-based adaptive
control). Equation numbers ``(n)`` in the code are the paper's.

The names below are imported on first use (PEP 562), so that ``import semiactive`` and the
command line start at once and load numba, SciPy or matplotlib only when a command needs them.
"""

from importlib import import_module

_LAZY = {
    "AdaptiveController": "adaptive",
    "AdaptiveGains": "adaptive",
    "ConstantVoltage": "controllers",
    "Controller": "controllers",
    "ForceTrackingController": "controllers",
    "Passive": "controllers",
    "controller_kernel": "controllers",
    "LinearDamper": "dampers",
    "ModifiedLuGre": "dampers",
    "default_damper": "dampers",
    "SimulationResult": "engine",
    "simulate": "engine",
    "InputError": "errors",
    "Outcome": "errors",
    "SimulationError": "errors",
    "hinf_norm": "robust",
    "hinf_synthesis": "robust",
    "FullCar": "vehicles",
    "HalfCar": "vehicles",
    "QuarterCar": "vehicles",
}
_MODULES = ("controllers", "dampers", "datasets", "metrics", "registry", "roads", "vehicles")

__all__ = sorted([*_LAZY, *_MODULES, "__version__"])


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("semiactive")
    except PackageNotFoundError:  # running from a source tree
        return "0.0.0+src"


def __getattr__(name: str):
    if name == "__version__":
        value = _version()
    elif name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    elif name in _MODULES:
        value = import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'semiactive' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
