"""Controllers: measurements -> damper command, each with its own state.

Every controller plugs into the one compiled engine (:func:`semiactive.simulate`) through the
same small interface:

* ``kernel``: a numba function called at each decision inside the compiled loop (every step
  by default; every ``control_dt`` given to :func:`semiactive.simulate`),

  ``kernel(k, t, dt, meas, p, s, v, rec)``

  with the decision's index ``k``, time ``t`` [s], the controller's period ``dt`` [s] (the
  engine step, or ``control_dt``), the measurements ``meas`` (the
  vehicle's :meth:`~semiactive.models.vehicles.Vehicle.measurement_layout`: ``q``, ``q'``, the road
  inputs ``d``, then per damper its stroke, rod velocity and the force a load cell reads at
  ``t_k`` while the previous voltage still acts, then the body accelerometers' readings and the
  wheel accelerometers'; for the quarter car ``[x1, x2, x1', x2', d, x, x', f_meas, x2'',
  x1'']``, :data:`QUARTER_MEAS`), the
  controller's parameters
  ``p`` (read only), its state ``s`` (updated in place), the output ``v`` (one wanted voltage
  [V] per damper, to be written) and ``rec``, a row where it may store internal signals (the
  engine keeps the rows of the recorded steps). The engine clips each voltage to
  ``[0, v_max]`` (the amplifier); a NaN or infinite voltage fails the run.
  Decorate it with :func:`controller_kernel`: the kernel is then inlined into the engine's
  compiled loop (a function-pointer call would cost about 40 % of a quarter-car step); numba
  compiles the engine once per kernel, vehicle size and damper models and caches it on disk.
* ``params()``, ``initial_state()``: float64 arrays for ``p`` and ``s``;
* ``name``: the name results and tables use;
* ``record_names``, ``record_units``: names and units of the recorded internal signals
  (columns of the time series);
* ``from_setup(setup)``: the class method the registry (:mod:`semiactive.control.registry`) builds
it
  with, from a :class:`~semiactive.control.registry.ControllerSetup` (vehicle, damper, ``dt``,
  options); the base class's calls ``cls()``;
* ``check_vehicle(vehicle)``: raise :class:`~semiactive.core.errors.InputError` for a vehicle the
  controller cannot drive (default: any);
* ``to_config()``: a JSON-ready description.

Kernels take arrays and scalars only and read no globals, and allocate nothing per step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np
from numba import njit
from numba.extending import overload

from semiactive.core.errors import InputError, check_nonnegative
from semiactive.core.jit import bind_kernel, kernel_type
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import LUGRE_ARRAY, track_force

__all__ = [
    "Controller",
    "ForceTrackingController",
    "LuGreLike",
    "Passive",
    "ConstantVoltage",
    "QUARTER_MEAS",
    "controller_kernel",
    "controller_step",
    "kernel_token",
]

QUARTER_MEAS = Layout(x1=1, x2=1, x1_dot=1, x2_dot=1, d=1, stroke=1, stroke_dot=1, f_meas=1,
                      x2_ddot=1, x1_ddot=1)  # fmt: skip
"""The quarter car's measurement vector (m, m, m/s, m/s, m, m, m/s, N, m/s^2, m/s^2): the
paper's five known signals, the damper's stroke ``x2 - x1`` and rod velocity, the load cell's
force reading (for controllers that use a force sensor) and the body and wheel accelerometers'
readings ``x2''``, ``x1''``; the last three are what the sensors read at ``t_k``, while the
previous voltage still acts. The same as ``QuarterCar().measurement_layout()``."""
M_X1, M_X2, M_X1D, M_X2D, M_D, M_X, M_XD, M_F, M_A2, M_A1 = (QUARTER_MEAS.offset(n) for n in
                                                            QUARTER_MEAS.sizes)  # fmt: skip


_KERNELS: dict[type, object] = {}
_TOKENS: dict[int, object] = {}


def controller_kernel(fn):
    """Decorator: make ``fn`` a controller kernel ``fn(k, t, dt, meas, p, s, v, rec)``.

    It is compiled with ``@njit(inline="always")`` and registered under a kernel type
    (:func:`~semiactive.core.jit.kernel_type`), so that the engine can inline it. The returned
    function can also be called from Python (e.g. in tests).

    Examples
    --------
    >>> @controller_kernel
    ... def half_volt(k, t, dt, meas, p, s, v, rec):
    ...     v[:] = 0.5
    >>> v = np.zeros(1)
    >>> half_volt(0, 0.0, 1e-4, np.zeros(9), np.zeros(0), np.zeros(0), v, np.zeros(0))
    >>> v
    array([0.5])
    """
    jitted = njit(inline="always", error_model="numpy")(fn)
    token_type = kernel_type(f"{fn.__name__}_kernel", (), fn.__module__)
    _KERNELS[token_type] = jitted
    _TOKENS[id(jitted)] = token_type()
    bind_kernel(token_type, jitted)
    return jitted


def kernel_token(kernel):
    """The engine's token of a kernel made by :func:`controller_kernel` (``TypeError`` for
    any other function)."""
    try:
        return _TOKENS[id(kernel)]
    except KeyError:
        raise TypeError("a controller's kernel must be decorated with "
                        "@semiactive.control.controllers.controller_kernel") from None  # fmt: skip


def controller_step(token, k, t, dt, meas, p, s, v, rec):
    """Call the kernel of ``token`` (compiled code only: the engine's loop)."""
    raise NotImplementedError("controller_step is only callable from compiled code")


@overload(controller_step, inline="always")
def _controller_step_impl(token, k, t, dt, meas, p, s, v, rec):
    kernel = _KERNELS[token.instance_class]

    def impl(token, k, t, dt, meas, p, s, v, rec):
        kernel(k, t, dt, meas, p, s, v, rec)

    return impl


class Controller:
    """Base class: see the module docstring for the interface."""

    name: str = "controller"
    record_names: ClassVar[tuple[str, ...]] = ()
    record_units: ClassVar[tuple[str, ...]] = ()
    kernel: ClassVar[Callable[..., None]]
    """Set by each subclass (a function made by :func:`controller_kernel`); the base class has
    none, so :func:`~semiactive.control.registry.check_controller` finds it missing."""

    @classmethod
    def from_setup(cls, setup) -> Controller:
        """The controller for a :class:`~semiactive.control.registry.ControllerSetup` (the vehicle,
        damper, step and options it is built for); by default ``cls()``."""
        return cls()

    def params(self) -> np.ndarray:
        """Read-only parameter vector ``p`` of the kernel."""
        return np.zeros(0)

    def initial_state(self) -> np.ndarray:
        """Initial state vector ``s`` of the kernel (a fresh array each call)."""
        return np.zeros(0)

    def check_vehicle(self, vehicle) -> None:
        """Raise :class:`InputError` if the controller cannot drive ``vehicle`` (default: any)."""

    def to_config(self) -> dict:
        """JSON-ready description of the controller."""
        return {"controller": self.name}


def require_quarter_car(controller: Controller, vehicle) -> None:
    """:meth:`Controller.check_vehicle` of the controllers designed on the quarter car."""
    from semiactive.models.vehicles import QuarterCar

    if not isinstance(vehicle, QuarterCar):
        raise InputError(f"controller {controller.name!r} is designed for the quarter car, "
                         f"not the {vehicle.name} car")  # fmt: skip


@controller_kernel
def _passive_kernel(k, t, dt, meas, p, s, v, rec):
    for j in range(v.shape[0]):
        v[j] = 0.0


CONSTANT_PARAMS = Layout(voltage=1)
"""Parameters of the constant-voltage kernel: the command [V]."""
_C_VOLTAGE = CONSTANT_PARAMS.offset("voltage")


@controller_kernel
def _constant_kernel(k, t, dt, meas, p, s, v, rec):
    for j in range(v.shape[0]):
        v[j] = p[_C_VOLTAGE]


@dataclass(frozen=True)
class Passive(Controller):
    """Passive MR dampers: attached but not energised, ``v = 0`` (the paper's passive case)."""

    name = "passive"
    kernel = staticmethod(_passive_kernel)


@dataclass(frozen=True)
class ConstantVoltage(Controller):
    """Constant command ``v = voltage`` [V] on every damper (clipped by the engine to
    ``[0, v_max]``)."""

    voltage: float = 2.5
    name = "constant"
    kernel = staticmethod(_constant_kernel)

    def __post_init__(self) -> None:
        object.__setattr__(self, "voltage", check_nonnegative("voltage", self.voltage))

    @classmethod
    def from_setup(cls, setup) -> ConstantVoltage:
        return cls(setup.options.get("voltage", 2.5))

    def params(self) -> np.ndarray:
        return CONSTANT_PARAMS.pack(voltage=self.voltage)

    def to_config(self) -> dict:
        return {"controller": self.name, "voltage": self.voltage}


# -- clipped H-infinity: a linear force controller + inverse LuGre model (34) -----------------
FT_INPUTS = 5
"""Inputs ``y = [x1, x2, x1', x2', d]`` of the clipped H-infinity controller: the first slots of
:data:`QUARTER_MEAS`."""


def force_tracking_layout(nk: int) -> Layout:
    """Parameter layout of the clipped H-infinity kernel with a controller of order ``nk``."""
    return Layout(nk=1, damper=LUGRE_ARRAY.size, v_max=1, Ad=nk * nk, Bd=nk * FT_INPUTS,
                  Cd=nk, Dd=FT_INPUTS)  # fmt: skip


_FT0 = force_tracking_layout(0)
_FT_NK, _FT_DAMPER, _FT_VMAX, _FT_AD = (_FT0.offset(n) for n in ("nk", "damper", "v_max", "Ad"))


@controller_kernel
def _force_tracking_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`force_tracking_layout` (damper = [sa, s0, s1, s2, sb, a0]);
    s = [x_k (nk), z^, scratch (nk)]. Records the wanted force f_c and z^."""
    nk = int(p[_FT_NK])
    ny = FT_INPUTS
    ia = _FT_AD  # the blocks after Ad (of length nk * nk) in force_tracking_layout's order
    ib = ia + nk * nk
    ic = ib + nk * ny
    idd = ic + nk
    fc = 0.0
    for i in range(nk):
        fc += p[ic + i] * s[i]
    for j in range(ny):
        fc += p[idd + j] * meas[j]
    zh = s[nk]
    xd = meas[M_X2D] - meas[M_X1D]
    # (34) with the observer's z^, clipped; the observer (17) over the step
    v[0], zh_next = track_force(fc, zh, xd, p, _FT_DAMPER, p[_FT_VMAX], dt)
    rec[0] = fc
    rec[1] = zh
    # controller state update x_k+1 = Ad x_k + Bd y_k (y = x1, x2, x1', x2', d)
    for i in range(nk):
        acc = 0.0
        for j in range(nk):
            acc += p[ia + i * nk + j] * s[j]
        for j in range(ny):
            acc += p[ib + i * ny + j] * meas[j]
        s[nk + 1 + i] = acc  # scratch, copied back once every row is computed
    for i in range(nk):
        s[i] = s[nk + 1 + i]
    s[nk] = zh_next


class LuGreLike(Protocol):
    """What the controllers built on the inverse model (34) read of their damper (a
    :class:`~semiactive.models.dampers.ModifiedLuGre`): its parameters packed as
    :data:`~semiactive.models.damper_kernels.LUGRE_ARRAY` and its largest command [V]."""

    def as_array(self) -> np.ndarray: ...

    @property
    def v_max(self) -> float: ...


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
    damper: LuGreLike
    name: str = "hinf"
    gamma: float | None = None
    """The design's verified closed-loop H-infinity norm, if it comes from a synthesis."""
    record_names = ("f_c", "z_hat")
    record_units = ("N", "m")
    kernel = staticmethod(_force_tracking_kernel)

    def params(self) -> np.ndarray:
        Ad = np.atleast_2d(np.asarray(self.Ad, dtype=float))
        nk = Ad.shape[0]
        Bd = np.asarray(self.Bd, dtype=float).reshape(nk, FT_INPUTS)
        Cd = np.asarray(self.Cd, dtype=float).reshape(nk)
        Dd = np.asarray(self.Dd, dtype=float).reshape(FT_INPUTS)
        return force_tracking_layout(nk).pack(nk=nk, damper=self.damper.as_array(),
                                              v_max=self.damper.v_max, Ad=Ad, Bd=Bd, Cd=Cd,
                                              Dd=Dd)  # fmt: skip

    def check_vehicle(self, vehicle) -> None:
        require_quarter_car(self, vehicle)

    def initial_state(self) -> np.ndarray:
        nk = np.atleast_2d(self.Ad).shape[0]
        return np.zeros(2 * nk + 1)

    def to_config(self) -> dict:
        cfg = {"controller": self.name, "order": int(np.atleast_2d(self.Ad).shape[0])}
        if self.gamma is not None:
            cfg["gamma"] = float(self.gamma)
        return cfg
