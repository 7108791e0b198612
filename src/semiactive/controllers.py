"""Controllers: measurements -> damper command, each with its own state.

Every controller plugs into the one compiled engine (:func:`semiactive.simulate`) through the
same small interface:

* ``kernel``: a numba ``@njit`` function called once per step inside the compiled loop,

  ``v = kernel(k, t, dt, meas, p, s, rec)``

  with the step index ``k``, time ``t`` [s], step ``dt`` [s], the measurements ``meas`` (see
  :data:`MEAS_NAMES`: ``x1, x2, x1', x2', d`` in m and m/s, and a force reading in N), the
  controller's parameters ``p`` (read only), its state ``s`` (updated in place) and a record
  array ``rec`` of shape ``(n_samples, len(record_names))`` where it may store internal
  signals at row ``k``.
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

from .dampers import _lugre_inverse, _z_relax
from .errors import check_nonnegative

__all__ = [
    "Controller",
    "ForceTrackingController",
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


# -- clipped H-infinity: a linear force controller + inverse LuGre model (34) -----------------
@controller_kernel
def _force_tracking_kernel(k, t, dt, meas, p, s, rec):
    """p = [nk, sa, s0, s1, s2, sb, a0, v_max, Ad (nk*nk), Bd (nk*5), Cd (nk), Dd (5)];
    s = [x_k (nk), z^, scratch (nk)]. Records the wanted force f_c and z^."""
    nk = int(p[0])
    a0, vmax = p[6], p[7]
    ia = 8
    ib = ia + nk * nk
    ic = ib + nk * 5
    idd = ic + nk
    fc = 0.0
    for i in range(nk):
        fc += p[ic + i] * s[i]
    for j in range(5):
        fc += p[idd + j] * meas[j]
    zh = s[nk]
    xd = meas[3] - meas[2]
    v = _lugre_inverse(fc, zh, xd, p[1:7], vmax, 1e-12)  # (34) with the observer's z^, clipped
    rec[k, 0] = fc
    rec[k, 1] = zh
    # controller state update x_k+1 = Ad x_k + Bd y_k (y = x1, x2, x1', x2', d)
    for i in range(nk):
        acc = 0.0
        for j in range(nk):
            acc += p[ia + i * nk + j] * s[j]
        for j in range(5):
            acc += p[ib + i * 5 + j] * meas[j]
        s[nk + 1 + i] = acc  # scratch, copied back once every row is computed
    for i in range(nk):
        s[i] = s[nk + 1 + i]
    s[nk] = _z_relax(zh, xd, a0, np.exp(-a0 * abs(xd) * dt))  # observer (17)
    return v


@dataclass(frozen=True, eq=False)
class ForceTrackingController(Controller):
    """A discrete linear controller from ``y = [x1, x2, x1', x2', d]`` to a wanted damper force
    ``f_c``, turned into a voltage by the inverse LuGre model (34) with an observer ``z^`` (17)
    and clipped to ``[0, v_max]`` ("clipped" semi-active control).

    Parameters
    ----------
    Ad, Bd, Cd, Dd : array_like
        ``x_(k+1) = Ad x_k + Bd y_k``, ``f_c = Cd x_k + Dd y_k`` [N] at the engine's step.
    damper : ModifiedLuGre
        The damper model used by the inverse (34) and the observer.
    name : str
    """

    Ad: np.ndarray
    Bd: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    damper: object
    name: str = "hinf"
    record_names = ("f_c", "z_hat")
    kernel = staticmethod(_force_tracking_kernel)

    def params(self) -> np.ndarray:
        Ad = np.atleast_2d(np.asarray(self.Ad, dtype=float))
        nk = Ad.shape[0]
        Bd = np.asarray(self.Bd, dtype=float).reshape(nk, 5)
        Cd = np.asarray(self.Cd, dtype=float).reshape(nk)
        Dd = np.asarray(self.Dd, dtype=float).reshape(5)
        dp = self.damper.kernel_params()
        return np.concatenate([[nk], dp, [self.damper.v_max], Ad.ravel(), Bd.ravel(), Cd, Dd])

    def initial_state(self) -> np.ndarray:
        nk = np.atleast_2d(self.Ad).shape[0]
        return np.zeros(2 * nk + 1)

    def to_config(self) -> dict:
        return {"controller": self.name, "order": int(np.atleast_2d(self.Ad).shape[0])}
