"""The standard semi-active control laws, each a controller kernel in the one registry.

Sign conventions (those of the quarter car (1), at each corner): ``x1`` wheel, ``x2`` body
(the body point above the damper), rod velocity
``x' = x2' - x1'``; the damper force ``f`` acts on the body as ``-f`` and on the wheel as
``+f``; a semi-active damper only produces forces with ``f x' >= 0`` and its size is set by the
voltage ``v`` in ``[0, v_max]``. Every law reads the measurements at ``t_k``
(:data:`~semiactive.control.controllers.QUARTER_MEAS`) and its voltage is held over the step.

Each law (registry name), its rule, its source and the sensors it needs:

* ``skyhook-onoff``: ``v_max`` if ``x2' x' > 0``, else 0 (Karnopp, Crosby and Harwood,
  1974). Sensors: body velocity, rod velocity.
* ``skyhook``: the wanted force ``f_c = c_sky x2'`` (a body force ``-c_sky x2'``) where it is
  dissipative, else 0; ``v`` from the inverse model (34) with the observer ``z^`` (17).
  Sensors: body velocity, rod velocity.
* ``groundhook``: ``f_c = -c_gnd x1'`` (a wheel force ``-c_gnd x1'``) where dissipative, else
  0 (Valasek et al., 1997). Sensors: wheel velocity, rod velocity.
* ``hybrid``: ``alpha`` times the skyhook force plus ``1 - alpha`` times the groundhook force
  (Ahmadian et al., 2004). Sensors: body and wheel velocity, rod velocity.
* ``add``: ``v_max`` if ``x2'' x' > 0``, else 0 (Savaresi, Silani and Bittanti, ASME JDSMC
  127(2), 2005). Sensors: body accelerometer, rod velocity.
* ``sh-add``: the skyhook rule where ``x2''^2 - alpha^2 x2'^2 <= 0``, the ADD rule elsewhere
  (Savaresi and Spelta, ASME JDSMC, 2007). Sensors: body velocity and acceleration, rod
  velocity.
* ``lqr-clipped``: the LQR force of the linear car where dissipative, else 0; ``v``
  from (34) with ``z^`` (Tseng and Hedrick, Vehicle System Dynamics 23, 1994). Sensors:
  ``x1, x2, x1', x2', d`` and the rod velocity (on a half or full car: every coordinate, every
  road input and each damper's rod velocity).
* ``modal-skyhook``: sky-hook forces on the body's heave, pitch and roll, shared out to the
  dampers by least squares, each clipped to what its damper can produce. Sensors: the body's
  heave, pitch and roll rates, the rod velocities.

Every car: on a half or full car each of these laws but ``lqr-clipped`` and ``modal-skyhook``
drives every damper from its own corner's measurements (:mod:`semiactive.control.corners`:
the body point above the damper, its wheel, its road, its stroke, its load cell, an
accelerometer on the body at the corner), with gains designed on the corner's own quarter car
(:meth:`~semiactive.models.vehicles.Vehicle.corner_cars`: its wheel, tyre and spring, and its
share of the sprung mass, the static load the body puts on it). ``lqr-clipped`` is the LQR of
the whole linear vehicle and ``modal-skyhook`` reads the whole body's motion.

Default gains come from documented criteria, not from tuning on a road (see each class).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numba import njit

from semiactive.control.controllers import QUARTER_MEAS, Controller, LuGreLike, controller_kernel
from semiactive.control.corners import (
    C_A2,
    C_X1,
    C_X1D,
    C_X2D,
    C_XD,
    QUARTER_WIRING,
    CornerWiring,
    corner_signal,
    corner_wiring,
)
from semiactive.core.errors import InputError, check_nonnegative, check_positive
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import LUGRE_ARRAY, track_force
from semiactive.models.vehicles import QuarterCar

__all__ = [
    "ADD",
    "CorneredLaw",
    "HOOK_PARAMS",
    "HookController",
    "LQRClipped",
    "MODAL_NAMES",
    "ModalSkyhook",
    "SHADD",
    "SHADD_CROSSING_HZ",
    "SkyhookOnOff",
    "critical_gains",
    "hook_layout",
    "LQRDesign",
    "lqr_design",
    "lqr_gain",
    "least_squares_share",
    "lqr_layout",
    "modal_gains",
    "modal_layout",
    "static_shift",
    "two_state_layout",
]

SHADD_CROSSING_HZ = 2.616
"""[Hz] Where two-state skyhook and ADD cross in body acceleration on the default quarter car
with the identified damper (:func:`semiactive.studies.frequency.shadd_crossing`, 24 frequencies over
0.5-25 Hz, road velocity 0.02 m/s): ADD is better from here to about 7 Hz, skyhook below. The
default switching frequency of ``sh-add`` (``alpha = 2 pi f`` = 16.4 rad/s)."""

HOOK_ZETA = 1.0 / math.sqrt(2.0)
"""Damping ratio the default skyhook and groundhook gains give the body and the wheel modes
(``c = 2 zeta sqrt(k m)``): 0.707, the flattest transmissibility without a resonance peak."""


def critical_gains(car, zeta: float = HOOK_ZETA) -> tuple[float, float]:
    """Default ``(c_sky, c_gnd)`` [N s/m]: the dampers to the sky and to the ground that give
    the body mode (``k2``, ``m2``) and the wheel mode (``k1``, ``m1``) the damping ratio
    ``zeta``."""
    return 2.0 * zeta * math.sqrt(car.k2 * car.m2), 2.0 * zeta * math.sqrt(car.k1 * car.m1)


# -- corners: every law drives each damper from its own corner's measurements ----------------
def _per_corner(name: str, value, m: int, check=check_nonnegative) -> tuple[float, ...]:
    """``value`` (a number, or one per corner) as one float per corner, each checked."""
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise InputError(f"{name}: numbers, got {type(value).__name__}") from None
    if arr.ndim != 1 or arr.size not in (1, m):
        raise InputError(f"{name}: one value or one per corner ({m}), got shape {arr.shape}")
    return tuple(check(name, float(x)) for x in np.broadcast_to(arr, (m,)))


def _set_per_corner(law, name: str, check=check_nonnegative) -> None:
    """Check the field ``name`` of ``law`` (:func:`_per_corner`) and keep it as one number when
    every corner has the same (as the quarter car's laws always did), else one per corner."""
    values = _per_corner(name, getattr(law, name), law.n_corners, check)
    object.__setattr__(law, name, values[0] if len(set(values)) == 1 else values)


def _spread(value, m: int) -> np.ndarray:
    """A field kept by :func:`_set_per_corner` as one value per corner."""
    return np.broadcast_to(np.asarray(value, dtype=float), (m,))


def _plain(value) -> float | list[float]:
    """A field kept by :func:`_set_per_corner` as JSON: the number, or the list per corner."""
    return value if isinstance(value, float) else list(value)


@dataclass(frozen=True, eq=False)
class CorneredLaw(Controller):
    """Common part of the per-corner laws: the corners they are wired to (default: the quarter
    car's), the check that they drive that car, and per-corner record names."""

    wiring: CornerWiring = field(default=QUARTER_WIRING, kw_only=True)
    """Which measurements each corner reads (:func:`~semiactive.control.corners.corner_wiring`
    of the car the law is built for)."""
    record_bases: ClassVar[tuple[str, ...]] = ()
    record_base_units: ClassVar[tuple[str, ...]] = ()

    @property
    def n_corners(self) -> int:
        """Number of dampers driven."""
        return self.wiring.n_corners

    @property
    def record_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """The recorded signals, per corner (``f_c_front``, ...; the bare names on the quarter
        car)."""
        return self.wiring.signal_names(self.record_bases)

    @property
    def record_units(self) -> tuple[str, ...]:  # type: ignore[override]
        return tuple(u for u in self.record_base_units for _ in range(self.n_corners))

    def check_vehicle(self, vehicle) -> None:
        self.wiring.check(self.name, vehicle)


# -- two-state laws ----------------------------------------------------------------------------
def two_state_layout(m: int, wiring_size: int) -> Layout:
    """Parameters of the two-state kernels for ``m`` corners: the 'on' voltage [V], the
    switching frequency ``alpha`` [rad/s] per corner (``sh-add`` only; 0 for the others) and the
    corners' wiring (:meth:`~semiactive.control.corners.CornerWiring.as_array`)."""
    return Layout(v_on=1, alpha=m, wiring=wiring_size)


_T_VON, _T_ALPHA = 0, 1  # the offsets of two_state_layout's fields (alpha: m of them)


@njit(inline="always", error_model="numpy")
def _on_when_dissipative(meas, p, v, rec, channel):
    """At each corner ``v_on`` when ``channel`` (a velocity or an acceleration of the body
    point) times the rod velocity is positive, else 0; records ``on``."""
    m = v.shape[0]
    w = _T_ALPHA + m
    for j in range(m):
        on = corner_signal(meas, p, w, j, channel) * corner_signal(meas, p, w, j, C_XD) > 0.0
        v[j] = p[_T_VON] if on else 0.0
        rec[j] = 1.0 if on else 0.0


@controller_kernel
def _skyhook_onoff_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`two_state_layout`. Records ``on`` (1 = v_on) per corner."""
    _on_when_dissipative(meas, p, v, rec, C_X2D)


@controller_kernel
def _add_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`two_state_layout`. Records ``on`` per corner."""
    _on_when_dissipative(meas, p, v, rec, C_A2)


@controller_kernel
def _sh_add_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`two_state_layout`. Records ``on`` and ``add`` (1 = the ADD rule was used)
    per corner."""
    m = v.shape[0]
    w = _T_ALPHA + m
    for j in range(m):
        a2 = corner_signal(meas, p, w, j, C_A2)
        v2 = corner_signal(meas, p, w, j, C_X2D)
        xd = corner_signal(meas, p, w, j, C_XD)
        alpha = p[_T_ALPHA + j]
        use_add = a2 * a2 - alpha * alpha * v2 * v2 > 0.0
        on = (a2 * xd > 0.0) if use_add else (v2 * xd > 0.0)
        v[j] = p[_T_VON] if on else 0.0
        rec[j] = 1.0 if on else 0.0
        rec[m + j] = 1.0 if use_add else 0.0


@dataclass(frozen=True)
class _TwoState(CorneredLaw):
    """Common part of the two-state laws: ``v_on`` or 0 on each damper."""

    v_on: float = 5.0
    """The voltage of the 'on' state [V] (default: the damper's ``v_max``)."""
    record_bases: ClassVar[tuple[str, ...]] = ("on",)
    record_base_units: ClassVar[tuple[str, ...]] = ("",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "v_on", check_nonnegative("v_on", self.v_on))

    @classmethod
    def from_setup(cls, setup):
        return cls(v_on=float(setup.options.get("v_on", setup.damper.v_max)),
                   wiring=corner_wiring(setup.vehicle))  # fmt: skip

    def _alpha(self) -> np.ndarray:
        return np.zeros(self.n_corners)

    def params(self) -> np.ndarray:
        lay = two_state_layout(self.n_corners, self.wiring.size)
        return lay.pack(v_on=self.v_on, alpha=self._alpha(), wiring=self.wiring.as_array())

    def to_config(self) -> dict:
        return {"controller": self.name, "v_on": self.v_on}


@dataclass(frozen=True)
class SkyhookOnOff(_TwoState):
    """Two-state skyhook: ``v_on`` when ``x2' (x2' - x1') > 0``, else 0 (exactly this law), at
    each corner from its own body point and rod velocity."""

    name = "skyhook-onoff"
    kernel = staticmethod(_skyhook_onoff_kernel)


@dataclass(frozen=True)
class ADD(_TwoState):
    """Acceleration-driven damping: ``v_on`` when ``x2'' (x2' - x1') > 0``, else 0, with
    ``x2''`` the accelerometer on the body at the corner, read at ``t_k``."""

    name = "add"
    kernel = staticmethod(_add_kernel)


@dataclass(frozen=True)
class SHADD(_TwoState):
    """Mixed SH-ADD: the skyhook rule where ``x2''^2 <= alpha^2 x2'^2`` (slow motion), the ADD
    rule elsewhere. For a sinusoid of angular frequency ``w``, ``|x2''| = w |x2'|``: the switch
    sits at ``w = alpha``, which should be where skyhook and ADD perform alike.

    Parameters
    ----------
    v_on : float
        [V].
    alpha : float or tuple of float
        Switching frequency [rad/s], one for every corner or one per corner. Default ``2 pi
        f_x`` with ``f_x`` the frequency where the two-state skyhook and ADD cross in body
        acceleration on the nonlinear car with its damper
        (:func:`semiactive.studies.frequency.shadd_crossing`; of the crossings, the one that
        minimises the Wk-weighted band integral of the switched response). For the default
        car and the identified damper ``f_x`` = :data:`SHADD_CROSSING_HZ` (measured, and
        re-measured by the tests); for any other car or damper the study measures it (about 50
        short runs; on a half or full car on each corner's quarter car,
        :meth:`~semiactive.models.vehicles.Vehicle.corner_cars`) and passes it in.
    """

    alpha: float | tuple[float, ...] = 2.0 * math.pi * SHADD_CROSSING_HZ
    name = "sh-add"
    kernel = staticmethod(_sh_add_kernel)
    record_bases = ("on", "add")
    record_base_units = ("", "")

    def __post_init__(self) -> None:
        super().__post_init__()
        _set_per_corner(self, "alpha", check_positive)

    @classmethod
    def from_setup(cls, setup):
        """``alpha`` from the options, else the measured default of the package's car and
        damper; any other car or damper needs its crossing measured first
        (:func:`semiactive.studies.frequency.build_controller` does that)."""
        alpha = setup.options.get("alpha")
        if alpha is None:
            if not cls.default_crossing_applies(setup):
                raise InputError("sh-add: on this car or damper the crossing frequency f_x must "
                                 "be measured (semiactive.studies.frequency.shadd_crossing) and "
                                 "passed as the option alpha = 2 pi f_x [rad/s]")  # fmt: skip
            alpha = 2.0 * math.pi * SHADD_CROSSING_HZ
        return cls(v_on=float(setup.options.get("v_on", setup.damper.v_max)), alpha=alpha,
                   wiring=corner_wiring(setup.vehicle))  # fmt: skip

    @staticmethod
    def default_crossing_applies(setup) -> bool:
        """Whether :data:`SHADD_CROSSING_HZ` (measured on the package's quarter car and
        identified damper) is the crossing of ``setup``'s car and damper."""
        from semiactive.models.dampers import default_damper

        return setup.vehicle == QuarterCar() and setup.damper == default_damper()

    def _alpha(self) -> np.ndarray:
        return _spread(self.alpha, self.n_corners)

    def to_config(self) -> dict:
        return {"controller": self.name, "v_on": self.v_on, "alpha": _plain(self.alpha)}


# -- force laws: a wanted force, the inverse model (34) and the observer (17) -------------------
def hook_layout(m: int, wiring_size: int) -> Layout:
    """Parameters of the skyhook / groundhook / hybrid kernel for ``m`` corners: the damper
    model ``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]`` of the inverse model and the
    observer, ``v_max`` [V], the blend ``alpha`` (1 = skyhook, 0 = groundhook), ``c_sky`` and
    ``c_gnd`` [N s/m] per corner, the corners' wiring."""
    return Layout(damper=LUGRE_ARRAY.size, v_max=1, alpha=1, c_sky=m, c_gnd=m,
                  wiring=wiring_size)  # fmt: skip


HOOK_PARAMS = hook_layout(1, QUARTER_WIRING.size)
""":func:`hook_layout` of the quarter car."""
_HP = {n: HOOK_PARAMS.offset(n) for n in HOOK_PARAMS.sizes}
_H_DAMPER, _H_VMAX, _H_ALPHA, _H_SKY = _HP["damper"], _HP["v_max"], _HP["alpha"], _HP["c_sky"]


@controller_kernel
def _hook_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`hook_layout`; s = [z^ per corner]. Records ``f_c`` and ``z_hat`` per
    corner."""
    m = v.shape[0]
    w = _H_SKY + 2 * m
    for j in range(m):
        xd = corner_signal(meas, p, w, j, C_XD)
        v2 = corner_signal(meas, p, w, j, C_X2D)
        v1 = corner_signal(meas, p, w, j, C_X1D)
        sky = p[_H_SKY + j] * v2 if v2 * xd > 0.0 else 0.0  # body force -c_sky x2', dissipative
        gnd = -p[_H_SKY + m + j] * v1 if -v1 * xd > 0.0 else 0.0  # wheel force -c_gnd x1'
        alpha = p[_H_ALPHA]
        fc = alpha * sky + (1.0 - alpha) * gnd
        zh = s[j]
        v[j], s[j] = track_force(fc, zh, xd, p, _H_DAMPER, p[_H_VMAX], dt)  # (34), observer (17)
        rec[j] = fc
        rec[m + j] = zh


@dataclass(frozen=True, eq=False)
class HookController(CorneredLaw):
    """Continuous skyhook, groundhook or their hybrid: the wanted damper force
    ``f_c = alpha c_sky x2' [x2' x' > 0] - (1 - alpha) c_gnd x1' [-x1' x' > 0]`` (each hook's
    force only where the damper can produce it), turned into a voltage by the inverse model (34)
    with the observer ``z^`` (17) and clipped to ``[0, v_max]``; at each corner from its own
    body point, wheel and rod velocity.

    Parameters
    ----------
    damper : ModifiedLuGre
        The model of the inverse and the observer.
    wiring : CornerWiring
        The corners (default: the quarter car's).
    alpha : float
        1 = skyhook, 0 = groundhook, in between = hybrid (default 0.5 for ``hybrid``).
    c_sky, c_gnd : float or tuple of float
        [N s/m], one for every corner or one per corner; defaults :func:`critical_gains` of
        each corner's quarter car (:meth:`~semiactive.models.vehicles.Vehicle.corner_cars`).
    name : str
    """

    damper: LuGreLike
    alpha: float = 1.0
    c_sky: float | tuple[float, ...] = 3000.0
    c_gnd: float | tuple[float, ...] = 3000.0
    name: str = "skyhook"
    record_bases = ("f_c", "z_hat")
    record_base_units = ("N", "m")
    kernel = staticmethod(_hook_kernel)

    def __post_init__(self) -> None:
        alpha = self.alpha
        if not isinstance(alpha, int | float) or isinstance(alpha, bool) or not 0.0 <= alpha <= 1.0:
            raise InputError(f"alpha must be a number in [0, 1], got {alpha!r}"[:120])
        object.__setattr__(self, "alpha", float(alpha))
        for n in ("c_sky", "c_gnd"):
            _set_per_corner(self, n)

    @classmethod
    def from_setup(cls, setup):
        gains = [critical_gains(car) for car in setup.vehicle.corner_cars()]
        c_sky, c_gnd = tuple(g[0] for g in gains), tuple(g[1] for g in gains)
        # by name: skyhook 1, groundhook 0, hybrid 0.5; as module:Class, the class default (1)
        alpha = {"skyhook": 1.0, "groundhook": 0.0, "hybrid": 0.5}.get(setup.name, cls.alpha)
        o = setup.options
        return cls(setup.damper, alpha=o.get("alpha", alpha),
                   c_sky=o.get("c_sky", c_sky), c_gnd=o.get("c_gnd", c_gnd),
                   name=setup.name if ":" not in setup.name else cls.name,
                   wiring=corner_wiring(setup.vehicle))  # fmt: skip

    def params(self) -> np.ndarray:
        m = self.n_corners
        return hook_layout(m, self.wiring.size).pack(
            damper=self.damper.as_array(), v_max=self.damper.v_max, alpha=self.alpha,
            c_sky=_spread(self.c_sky, m), c_gnd=_spread(self.c_gnd, m),
            wiring=self.wiring.as_array())  # fmt: skip

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_corners)

    def to_config(self) -> dict:
        return {"controller": self.name, "alpha": self.alpha, "c_sky": _plain(self.c_sky),
                "c_gnd": _plain(self.c_gnd)}  # fmt: skip


# -- modal skyhook: sky-hook forces on the body's heave, pitch and roll ------------------------
MODAL_NAMES = ("heave", "pitch", "roll")
"""The body's modal coordinates, in the order of a vehicle's body coordinates (the quarter car
has heave alone)."""


def modal_layout(m: int, nb: int, wiring_size: int) -> Layout:
    """Parameters of the modal-skyhook kernel for ``m`` dampers and ``nb`` body coordinates:
    the damper model and ``v_max`` of the inverse (34), ``nb``, where each body coordinate's
    velocity is in the measurements, the sky-hook gain of each [N s/m or N m s/rad], the
    distribution ``P`` (``m x nb``, the least-squares inverse of the dampers' action on the
    body) and the corners' wiring."""
    return Layout(damper=LUGRE_ARRAY.size, v_max=1, nb=1, body=nb, c=nb, P=m * nb,
                  wiring=wiring_size)  # fmt: skip


_MO = modal_layout(0, 0, 0)
_M_DAMPER, _M_VMAX, _M_NB, _M_BODY = (_MO.offset(n) for n in ("damper", "v_max", "nb", "body"))


@controller_kernel
def _modal_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`modal_layout`; s = [z^ per damper]. Records ``f_c`` and ``z_hat`` per
    damper."""
    m, nb = v.shape[0], int(p[_M_NB])
    co = _M_BODY + nb
    po = co + nb
    w = po + m * nb
    for j in range(m):
        fc = 0.0
        for b in range(nb):  # f = P C q_body'   (the body then feels -H_body f = -C q_body')
            fc += p[po + j * nb + b] * (p[co + b] * meas[int(p[_M_BODY + b])])
        xd = corner_signal(meas, p, w, j, C_XD)
        fc = fc if fc * xd > 0.0 else 0.0  # each damper clipped to the dissipative set
        zh = s[j]
        v[j], s[j] = track_force(fc, zh, xd, p, _M_DAMPER, p[_M_VMAX], dt)  # (34), observer
        rec[j] = fc
        rec[m + j] = zh


def least_squares_share(h_body: np.ndarray) -> np.ndarray:
    """``P = H^T (H H^T)^-1`` (dampers x body coordinates) for ``H`` = ``h_body`` (body
    coordinates x dampers, of full row rank): the smallest damper forces ``f = P F`` with ``H f
    = F`` (the pseudo-inverse; on the quarter car exactly 1)."""
    h = np.asarray(h_body, dtype=float)
    if np.linalg.matrix_rank(h) < h.shape[0]:
        raise InputError("modal-skyhook: the dampers cannot move every body coordinate")
    return np.linalg.solve(h @ h.T, h).T


def modal_gains(vehicle, zeta: float = HOOK_ZETA) -> tuple[float, ...]:
    """Default sky-hook gains of :class:`ModalSkyhook` [N s/m, N m s/rad, N m s/rad]: each body
    coordinate ``b`` gets ``2 zeta sqrt(K_b M_b)``, with ``M_b`` its mass or inertia and ``K_b =
    (H_body diag(k) H_body^T)_bb`` the stiffness the suspension springs ``k`` (of
    :meth:`~semiactive.models.vehicles.Vehicle.corner_cars`) give it; on the quarter car this
    is :func:`critical_gains`' ``c_sky``."""
    M, _, _, H, _ = vehicle.matrices()
    body = list(vehicle.body_coordinates)
    hb = H[body, :]
    k = np.array([car.k2 for car in vehicle.corner_cars()])
    kb = hb @ np.diag(k) @ hb.T
    return tuple(2.0 * zeta * math.sqrt(kb[i, i] * M[b, b]) for i, b in enumerate(body))


@dataclass(frozen=True, eq=False)
class ModalSkyhook(CorneredLaw):
    """Modal skyhook: the body forces ``-c_b q_b'`` on heave, pitch and roll (each body
    coordinate's own velocity), shared out to the dampers by least squares (``f = P C
    q_body'``, ``P`` the pseudo-inverse of ``H_body``, the dampers' action on the body:
    exact on the quarter and the half car, the smallest forces that give it on the full car),
    each damper's share kept where it can produce it (``f_j x'_j > 0``) and turned into a
    voltage by the inverse model (34) with its observer ``z^`` (17), clipped to ``[0, v_max]``.
    On the quarter car it is ``skyhook``.

    Parameters
    ----------
    damper : ModifiedLuGre
    gains : tuple of float
        ``c_b`` per body coordinate (heave [N s/m], pitch and roll [N m s/rad]); default
        :func:`modal_gains` (options ``c_heave``, ``c_pitch``, ``c_roll`` override one each).
    distribution : ndarray
        ``P`` (dampers x body coordinates).
    body : tuple of int
        Where each body coordinate's velocity sits in the measurement vector.
    """

    damper: LuGreLike
    gains: tuple[float, ...] = (3000.0,)
    distribution: np.ndarray = field(default_factory=lambda: np.ones((1, 1)))
    body: tuple[int, ...] = (QUARTER_MEAS.offset("x2_dot"),)
    name = "modal-skyhook"
    record_bases = ("f_c", "z_hat")
    record_base_units = ("N", "m")
    kernel = staticmethod(_modal_kernel)

    def __post_init__(self) -> None:
        nb = len(self.body)
        gains = tuple(check_nonnegative("modal gain", float(g)) for g in self.gains)
        P = np.asarray(self.distribution, dtype=float)
        if len(gains) != nb or P.shape != (self.n_corners, nb):
            raise InputError(f"modal-skyhook: {nb} body coordinates need {nb} gains and a "
                             f"{self.n_corners} x {nb} distribution, got {len(gains)} and "
                             f"{P.shape}")  # fmt: skip
        object.__setattr__(self, "gains", gains)
        object.__setattr__(self, "distribution", P)

    @classmethod
    def from_setup(cls, setup):
        vehicle = setup.vehicle
        _, _, _, H, _ = vehicle.matrices()
        body = list(vehicle.body_coordinates)
        gains = list(modal_gains(vehicle))
        modes = MODAL_NAMES[: len(body)]
        for other in MODAL_NAMES[len(body) :]:
            if f"c_{other}" in setup.options:
                raise InputError(f"modal-skyhook: the {vehicle.name} car has no {other} (its "
                                 f"body moves in {', '.join(modes)})")  # fmt: skip
        for i, mode in enumerate(modes):
            gains[i] = float(setup.options.get(f"c_{mode}", gains[i]))
        q_dot = vehicle.measurement_layout().offset("q_dot")
        return cls(setup.damper, gains=tuple(gains), distribution=least_squares_share(H[body, :]),
                   body=tuple(q_dot + b for b in body), wiring=corner_wiring(vehicle))  # fmt: skip

    def params(self) -> np.ndarray:
        nb = len(self.body)
        return modal_layout(self.n_corners, nb, self.wiring.size).pack(
            damper=self.damper.as_array(), v_max=self.damper.v_max, nb=nb,
            body=np.array(self.body, dtype=float), c=self.gains, P=self.distribution,
            wiring=self.wiring.as_array())  # fmt: skip

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_corners)

    def to_config(self) -> dict:
        return {"controller": self.name,
                **{f"c_{n}": g for n, g in zip(MODAL_NAMES, self.gains, strict=False)}}  # fmt: skip


# -- clipped optimal (LQR) ---------------------------------------------------------------------
def lqr_layout(m: int, n: int, r: int, wiring_size: int) -> Layout:
    """Parameters of the clipped-LQR kernel for ``m`` dampers, ``n`` coordinates and ``r``
    road inputs: the damper model, ``v_max`` [V], ``n``, ``r``, the gain ``K`` (``m x 2n``) on
    ``xi = [q - S d, q']`` (damper ``j``'s LQR force is ``-(K xi)_j`` [N]), the static shift
    ``S`` (``n x r``) and the corners' wiring. The kernel reads ``q``, ``q'`` and ``d`` where
    :meth:`~semiactive.models.vehicles.Vehicle.measurement_layout` puts them (first)."""
    return Layout(damper=LUGRE_ARRAY.size, v_max=1, n=1, r=1, K=m * 2 * n, S=n * r,
                  wiring=wiring_size)  # fmt: skip


_LO = lqr_layout(0, 0, 0, 0)
_L_DAMPER, _L_VMAX, _L_N, _L_K = (_LO.offset(n) for n in ("damper", "v_max", "n", "K"))
_L_R = _LO.offset("r")


@controller_kernel
def _lqr_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`lqr_layout`; s = [z^ per damper]. Records the LQR force ``f_lqr``, the wanted
    (dissipative) force ``f_c`` and ``z_hat`` per damper."""
    m, n, r = v.shape[0], int(p[_L_N]), int(p[_L_R])
    ss = _L_K + m * 2 * n
    w = ss + n * r
    for j in range(m):
        kj = _L_K + j * 2 * n
        acc = 0.0
        for i in range(n):
            xi = meas[i]  # q_i - (S d)_i
            for q in range(r):
                xi -= p[ss + i * r + q] * meas[2 * n + q]
            acc += p[kj + i] * xi
        for i in range(n):
            acc += p[kj + n + i] * meas[n + i]
        # the force on the body of the LQR design is -H f (f: the damper's, extension positive)
        f_lqr = -acc
        xd = corner_signal(meas, p, w, j, C_XD)
        fc = f_lqr if f_lqr * xd > 0.0 else 0.0  # clipped to the dissipative set
        zh = s[j]
        v[j], s[j] = track_force(fc, zh, xd, p, _L_DAMPER, p[_L_VMAX], dt)  # (34), observer
        rec[j] = f_lqr
        rec[m + j] = fc
        rec[2 * m + j] = zh


def static_shift(vehicle) -> np.ndarray:
    """``S = -K^-1 L`` (``n x r``): where the road inputs ``d`` hold the car at rest, ``q = S
    d``. On the quarter car ``S = [1, 1]^T`` (the road lifts the car rigidly)."""
    _, _, K, _, L = vehicle.matrices()
    return np.linalg.solve(K, -L)


def lqr_design(car, weights=None) -> LQRDesign:
    """The LQR (:class:`LQRDesign`) with the gain ``K`` (``m x 2n``; damper ``j``'s force
    ``f_j = -(K xi)_j``, ``xi = [q - S d, q']``, :func:`static_shift`) of the whole linear
    vehicle (the dampers' passive parts excluded: the LQR force is the whole damper force)
    minimising ``int sum_j (w_acc a_j)^2 +
    (w_susp H_j^T xi)^2 + (w_tyre xi_wheel,j)^2 + (w_force f_j)^2 dt`` over the corners ``j``
    (``a_j`` the body point's acceleration above damper ``j``), with the road velocity as white
    noise. The stroke and tyre terms are measured from where the road holds the car at rest
    (``H_j^T xi = x_j - H_j^T S d``, ``xi_wheel = x_wheel - (S d)_wheel``), since ``d`` is not a
    state: on the quarter and the half car these are the stroke and the tyre deflection
    themselves (``H^T S = 0``, ``(S d)_wheel = d_wheel``); on the full car a road that warps it
    (a static stroke up to 0.21 of the road) is not penalised. On the quarter car ``xi = [x1 -
    d, x2 - d, x1', x2']``, and the criterion is ``(w_acc x2'')^2 + (w_susp (x2 - x1))^2 +
    (w_tyre (x1 - d))^2 + (w_force f)^2``.

    The weights are those of the H-infinity baseline (:class:`semiactive.control.hinf.HinfWeights`:
    one over the acceptable size of each signal, Bryson's rule), so both designs share one
    criterion.
    """
    import control

    from semiactive.control.hinf import HinfWeights

    w = weights or HinfWeights()
    _, _, _, H, _ = car.matrices()
    n, m = car.n_dof, car.n_dampers
    plant = car.state_space()  # states [q, q'], inputs [d, f]
    A = np.asarray(plant.A)
    B = np.asarray(plant.B)[:, [plant.input_index[car.damper_signal("f", j)] for j in range(m)]]
    body = list(car.body_coordinates)
    wiring = corner_wiring(car)
    acc = [sum(H[b, j] * A[n + b] for b in body if H[b, j] != 0.0) for j in range(m)]
    acc_f = [sum(H[b, j] * B[n + b] for b in body if H[b, j] != 0.0) for j in range(m)]
    susp = [np.concatenate([H[:, j], np.zeros(n)]) for j in range(m)]
    tyre = [np.eye(2 * n)[int(wiring.index[j, C_X1, 0])] for j in range(m)]
    Cz = np.vstack([w.acc * np.vstack(acc), w.susp * np.vstack(susp), w.tyre * np.vstack(tyre)])
    Dz = np.vstack([w.acc * np.vstack(acc_f), np.zeros((2 * m, m))])
    Q = Cz.T @ Cz
    N = Cz.T @ Dz
    R = Dz.T @ Dz + w.force**2 * np.eye(m)
    gain, riccati, _ = control.lqr(A, B, Q, R, N)
    return LQRDesign(np.asarray(gain, dtype=float), np.asarray(riccati, dtype=float), A, B, Q,
                     N, R)  # fmt: skip


@dataclass(frozen=True)
class LQRDesign:
    """The LQR of :func:`lqr_design` on ``xi = [q - S d, q']``, ``xi' = A xi + B f - [S; 0]
    d'``: the gain ``K`` (``m x 2n``, ``f = -K xi``), the Riccati solution ``P`` (``2n x 2n``),
    ``A`` (``2n x 2n``), ``B`` (``2n x m``, per newton of each damper's force) and the
    weights of its criterion ``int xi^T Q xi + 2 xi^T N f + f^T R f dt``."""

    K: np.ndarray
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    N: np.ndarray
    R: np.ndarray


def lqr_gain(car, weights=None) -> np.ndarray:
    """The gain ``K`` of :func:`lqr_design` (returned flat, 4 values, for the quarter car)."""
    K = lqr_design(car, weights).K
    return K.reshape(4) if K.shape == (1, 4) else K


@dataclass(frozen=True, eq=False)
class LQRClipped(CorneredLaw):
    """Clipped optimal control: the LQR force of the whole linear vehicle (:func:`lqr_gain`),
    kept at each damper where it can produce it (``f_j x'_j > 0``) and 0 elsewhere, turned into
    a voltage by the inverse model (34) with that damper's observer ``z^``.

    Parameters
    ----------
    K : array_like
        Gain (``dampers x 2n``) on ``xi = [q - S d, q']``; on the quarter car 4 values on
        ``[x1 - d, x2 - d, x1', x2']`` [N/m, N/m, N s/m, N s/m].
    damper : ModifiedLuGre
    shift : array_like, optional
        ``S`` (``n x road inputs``, :func:`static_shift`); default ones (a car the road lifts
        rigidly, as the quarter car).
    """

    K: np.ndarray
    damper: LuGreLike
    shift: np.ndarray | None = None
    name = "lqr-clipped"
    record_bases = ("f_lqr", "f_c", "z_hat")
    record_base_units = ("N", "N", "m")
    kernel = staticmethod(_lqr_kernel)

    def _gain(self) -> np.ndarray:
        K = np.asarray(self.K, dtype=float)
        m = self.n_corners
        if K.size % (2 * m):
            raise InputError(f"lqr-clipped: K needs 2n values per damper, got {K.shape}")
        return K.reshape(m, -1)

    def _shift(self) -> np.ndarray:
        w = self.wiring
        if self.shift is None:
            if w.vehicle != "quarter":
                raise InputError(f"lqr-clipped on the {w.vehicle} car needs its static shift "
                                 "(shift=laws.static_shift(car))")  # fmt: skip
            return np.ones((w.n_dof, w.n_roads))
        S = np.asarray(self.shift, dtype=float)
        if S.shape != (w.n_dof, w.n_roads):
            raise InputError(f"lqr-clipped: the static shift of the {w.vehicle} car is "
                             f"{w.n_dof} x {w.n_roads}, got {S.shape}")  # fmt: skip
        return S

    @classmethod
    def from_setup(cls, setup):
        car = setup.vehicle
        return cls(lqr_gain(car, setup.options.get("weights")), setup.damper,
                   shift=static_shift(car), wiring=corner_wiring(car))  # fmt: skip

    def params(self) -> np.ndarray:
        K, S = self._gain(), self._shift()
        n, r = S.shape
        if K.shape != (self.n_corners, 2 * n):
            raise InputError(f"lqr-clipped: the {self.wiring.vehicle} car needs K of "
                             f"{self.n_corners} x {2 * n} (dampers x 2 coordinates), got "
                             f"{np.asarray(self.K).shape}")  # fmt: skip
        return lqr_layout(self.n_corners, n, r, self.wiring.size).pack(
            damper=self.damper.as_array(), v_max=self.damper.v_max, n=n, r=r, K=K, S=S,
            wiring=self.wiring.as_array())  # fmt: skip

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_corners)

    def to_config(self) -> dict:
        cfg = {"controller": self.name, "K": np.asarray(self.K, dtype=float).tolist()}
        if self.shift is not None:
            cfg["shift"] = np.asarray(self.shift, dtype=float).tolist()
        return cfg
