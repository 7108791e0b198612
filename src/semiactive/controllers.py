"""Controllers: measurements -> damper command, each with its own state.

Every controller plugs into the one compiled engine (:func:`semiactive.simulate`) through the
same small interface:

* ``kernel``: a numba ``@njit`` function called once per step inside the compiled loop,

  ``v = kernel(k, t, dt, meas, p, s, rec)``

  with the step index ``k``, time ``t`` [s], step ``dt`` [s], the measurements ``meas`` (see
  :data:`MEAS_NAMES`: ``x1, x2, x1', x2', d`` in m and m/s, and a force reading in N), the controller's parameters ``p``
  (read only), its state ``s`` (updated in place) and a record array ``rec`` of shape
  ``(n_samples, len(record_names))`` where it may store internal signals at row ``k``.
  It returns the wanted voltage [V]; the engine clips it to ``[0, v_max]`` (the amplifier).
  Compile it with the :func:`controller_kernel` decorator (numba with the fixed signature
  :data:`KERNEL_SIGNATURE`), so that the engine compiles once for all controllers and numba's
  on-disk cache works across processes.
* ``params()``, ``initial_state()``: float64 arrays for ``p`` and ``s``;
* ``record_names``: names of the recorded internal signals;
* ``to_config()``: a JSON-ready description.

Kernels take arrays and scalars only and read no globals, so they compile once and allocate
nothing per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, types

from .errors import check_nonnegative

__all__ = [
    "Controller",
    "Passive",
    "ConstantVoltage",
    "MEAS_NAMES",
    "KERNEL_SIGNATURE",
    "controller_kernel",
    "make_controller",
]

MEAS_NAMES = ("x1", "x2", "x1_dot", "x2_dot", "d", "f_meas")
"""Order of the measurement vector handed to a kernel (m, m, m/s, m/s, m, N).

The first five are what the paper assumes known; ``f_meas`` is the damper force a load cell
reads at ``t_k`` while the previous command ``v_(k-1)`` still acts (for controllers that use a
force sensor)."""


_vec = types.float64[::1]
KERNEL_SIGNATURE = types.float64(
    types.int64, types.float64, types.float64, _vec, _vec, _vec, types.float64[:, ::1]
)
"""``v = kernel(k, t, dt, meas, p, s, rec)``: int64, three float64, three contiguous float64
vectors and a C-contiguous float64 matrix -> float64."""

KERNEL_TYPE = types.FunctionType(KERNEL_SIGNATURE)
"""numba type of a compiled controller kernel as the engine receives it (a function pointer)."""


def controller_kernel(fn):
    """Decorator: compile ``fn`` as a controller kernel (``@njit(KERNEL_SIGNATURE, cache=True)``).

    Functions defined where numba cannot cache (a notebook cell) are compiled uncached.

    Examples
    --------
    >>> @controller_kernel
    ... def half_volt(k, t, dt, meas, p, s, rec):
    ...     return 0.5
    >>> half_volt(0, 0.0, 1e-4, np.zeros(6), np.zeros(0), np.zeros(0), np.zeros((1, 0)))
    0.5
    """
    try:
        return njit(KERNEL_SIGNATURE, cache=True)(fn)
    except RuntimeError:  # no file to cache beside (a notebook, a doctest): compile uncached
        return njit(KERNEL_SIGNATURE)(fn)


class Controller:
    """Base class: see the module docstring for the interface."""

    name: str = "controller"
    record_names: tuple[str, ...] = ()

    def params(self) -> np.ndarray:
        """Read-only parameter vector ``p`` of the kernel."""
        return np.zeros(0)

    def initial_state(self) -> np.ndarray:
        """Initial state vector ``s`` of the kernel (a fresh array each call)."""
        return np.zeros(0)

    def to_config(self) -> dict:
        """JSON-ready description of the controller."""
        return {"controller": self.name}


@controller_kernel
def _passive_kernel(k, t, dt, meas, p, s, rec):
    return 0.0


@controller_kernel
def _constant_kernel(k, t, dt, meas, p, s, rec):
    return p[0]


@dataclass(frozen=True)
class Passive(Controller):
    """Passive MR damper: attached but not energised, ``v = 0`` (the paper's passive case)."""

    name = "passive"
    kernel = staticmethod(_passive_kernel)


@dataclass(frozen=True)
class ConstantVoltage(Controller):
    """Constant command ``v = voltage`` [V] (clipped by the engine to ``[0, v_max]``)."""

    voltage: float = 2.5
    name = "constant"
    kernel = staticmethod(_constant_kernel)

    def __post_init__(self) -> None:
        object.__setattr__(self, "voltage", check_nonnegative("voltage", self.voltage))

    def params(self) -> np.ndarray:
        return np.array([self.voltage])

    def to_config(self) -> dict:
        return {"controller": self.name, "voltage": self.voltage}


CONTROLLER_NAMES = ("passive", "constant")


def make_controller(name: str, **options) -> Controller:
    """Build a controller by its CLI name (``passive`` or ``constant``)."""
    from .errors import InputError

    if name == "passive":
        return Passive()
    if name == "constant":
        return ConstantVoltage(**options)
    raise InputError(f"unknown controller {name!r} (choose {', '.join(CONTROLLER_NAMES)})")
