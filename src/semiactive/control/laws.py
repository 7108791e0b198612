"""The standard semi-active control laws, each a controller kernel in the one registry.

Sign conventions (those of the quarter car (1)): ``x1`` wheel, ``x2`` body, rod velocity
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
* ``lqr-clipped``: the LQR force of the linear quarter car where dissipative, else 0; ``v``
  from (34) with ``z^`` (Tseng and Hedrick, Vehicle System Dynamics 23, 1994). Sensors:
  ``x1, x2, x1', x2', d`` and the rod velocity.

Default gains come from documented criteria, not from tuning on a road (see each class).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from semiactive.control.controllers import (
    M_A2,
    M_D,
    M_X1,
    M_X1D,
    M_X2,
    M_X2D,
    M_XD,
    Controller,
    LuGreLike,
    controller_kernel,
    require_quarter_car,
)
from semiactive.core.errors import InputError, check_nonnegative, check_positive
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import LUGRE_ARRAY, track_force
from semiactive.models.vehicles import QuarterCar

__all__ = [
    "ADD",
    "HOOK_PARAMS",
    "HookController",
    "LQR_PARAMS",
    "LQRClipped",
    "SHADD",
    "SHADD_CROSSING_HZ",
    "SkyhookOnOff",
    "critical_gains",
    "lqr_gain",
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


# -- two-state laws ----------------------------------------------------------------------------
TWO_STATE_PARAMS = Layout(v_on=1, alpha=1)
"""Parameters of the two-state kernels: the 'on' voltage [V] and (``sh-add`` only) the switching
frequency ``alpha`` [rad/s]; the other two-state laws pass ``v_on`` alone."""
_T_VON, _T_ALPHA = TWO_STATE_PARAMS.offset("v_on"), TWO_STATE_PARAMS.offset("alpha")


@controller_kernel
def _skyhook_onoff_kernel(k, t, dt, meas, p, s, v, rec):
    """p = [v_on]. Records ``on`` (1 = v_on)."""
    on = meas[M_X2D] * meas[M_XD] > 0.0
    v[0] = p[_T_VON] if on else 0.0
    rec[0] = 1.0 if on else 0.0


@controller_kernel
def _add_kernel(k, t, dt, meas, p, s, v, rec):
    """p = [v_on]. Records ``on``."""
    on = meas[M_A2] * meas[M_XD] > 0.0
    v[0] = p[_T_VON] if on else 0.0
    rec[0] = 1.0 if on else 0.0


@controller_kernel
def _sh_add_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :data:`TWO_STATE_PARAMS`. Records ``on`` and ``add`` (1 = the ADD rule was used)."""
    a2, v2, xd = meas[M_A2], meas[M_X2D], meas[M_XD]
    alpha = p[_T_ALPHA]
    use_add = a2 * a2 - alpha * alpha * v2 * v2 > 0.0
    on = (a2 * xd > 0.0) if use_add else (v2 * xd > 0.0)
    v[0] = p[_T_VON] if on else 0.0
    rec[0] = 1.0 if on else 0.0
    rec[1] = 1.0 if use_add else 0.0


@dataclass(frozen=True)
class _TwoState(Controller):
    """Common part of the two-state laws: ``v_max`` or 0."""

    v_on: float = 5.0
    """The voltage of the 'on' state [V] (default: the damper's ``v_max``)."""
    record_names: ClassVar[tuple[str, ...]] = ("on",)
    record_units: ClassVar[tuple[str, ...]] = ("",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "v_on", check_nonnegative("v_on", self.v_on))

    @classmethod
    def from_setup(cls, setup):
        return cls(v_on=float(setup.options.get("v_on", setup.damper.v_max)))

    def params(self) -> np.ndarray:
        return np.array([self.v_on])

    def check_vehicle(self, vehicle) -> None:
        require_quarter_car(self, vehicle)

    def to_config(self) -> dict:
        return {"controller": self.name, "v_on": self.v_on}


@dataclass(frozen=True)
class SkyhookOnOff(_TwoState):
    """Two-state skyhook: ``v_on`` when ``x2' (x2' - x1') > 0``, else 0 (exactly this law)."""

    name = "skyhook-onoff"
    kernel = staticmethod(_skyhook_onoff_kernel)


@dataclass(frozen=True)
class ADD(_TwoState):
    """Acceleration-driven damping: ``v_on`` when ``x2'' (x2' - x1') > 0``, else 0, with
    ``x2''`` the body accelerometer's reading at ``t_k``."""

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
    alpha : float
        Switching frequency [rad/s]. Default ``2 pi f_x`` with ``f_x`` the frequency where the
        two-state skyhook and ADD cross in body acceleration on the nonlinear car with its
        damper (:func:`semiactive.studies.frequency.shadd_crossing`; of the crossings, the one that
        minimises the Wk-weighted band integral of the switched response). For the default
        car and the identified damper ``f_x`` = :data:`SHADD_CROSSING_HZ` (measured, and
        re-measured by the tests); for any other car or damper the study measures it (about 50
        short runs) and passes it in.
    """

    alpha: float = 2.0 * math.pi * SHADD_CROSSING_HZ
    name = "sh-add"
    kernel = staticmethod(_sh_add_kernel)
    record_names = ("on", "add")
    record_units = ("", "")

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "alpha", check_positive("alpha", self.alpha))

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
        return cls(v_on=float(setup.options.get("v_on", setup.damper.v_max)), alpha=alpha)

    @staticmethod
    def default_crossing_applies(setup) -> bool:
        """Whether :data:`SHADD_CROSSING_HZ` (measured on the package's quarter car and
        identified damper) is the crossing of ``setup``'s car and damper."""
        from semiactive.models.dampers import default_damper

        return setup.vehicle == QuarterCar() and setup.damper == default_damper()

    def params(self) -> np.ndarray:
        return TWO_STATE_PARAMS.pack(v_on=self.v_on, alpha=self.alpha)

    def to_config(self) -> dict:
        return {"controller": self.name, "v_on": self.v_on, "alpha": self.alpha}


# -- force laws: a wanted force, the inverse model (34) and the observer (17) -------------------
HOOK_PARAMS = Layout(damper=LUGRE_ARRAY.size, v_max=1, alpha=1, c_sky=1, c_gnd=1)
"""Parameters of the skyhook / groundhook / hybrid kernel: the damper model ``[sigma_a,
sigma_0, sigma_1, sigma_2, sigma_b, a0]`` of the inverse model and the observer, ``v_max`` [V],
the blend ``alpha`` (1 = skyhook, 0 = groundhook), ``c_sky`` and ``c_gnd`` [N s/m]."""
_HP = {n: HOOK_PARAMS.offset(n) for n in HOOK_PARAMS.sizes}
_H_DAMPER, _H_VMAX, _H_ALPHA = _HP["damper"], _HP["v_max"], _HP["alpha"]
_H_SKY, _H_GND = _HP["c_sky"], _HP["c_gnd"]


@controller_kernel
def _hook_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :data:`HOOK_PARAMS`; s = [z^]. Records the wanted force ``f_c`` and ``z_hat``."""
    xd, v2, v1 = meas[M_XD], meas[M_X2D], meas[M_X1D]
    sky = p[_H_SKY] * v2 if v2 * xd > 0.0 else 0.0  # body force -c_sky x2', where dissipative
    gnd = -p[_H_GND] * v1 if -v1 * xd > 0.0 else 0.0  # wheel force -c_gnd x1', where dissipative
    alpha = p[_H_ALPHA]
    fc = alpha * sky + (1.0 - alpha) * gnd
    zh = s[0]
    v[0], s[0] = track_force(fc, zh, xd, p, _H_DAMPER, p[_H_VMAX], dt)  # (34), observer (17)
    rec[0] = fc
    rec[1] = zh


@dataclass(frozen=True, eq=False)
class HookController(Controller):
    """Continuous skyhook, groundhook or their hybrid: the wanted damper force
    ``f_c = alpha c_sky x2' [x2' x' > 0] - (1 - alpha) c_gnd x1' [-x1' x' > 0]`` (each hook's
    force only where the damper can produce it), turned into a voltage by the inverse model (34)
    with the observer ``z^`` (17) and clipped to ``[0, v_max]``.

    Parameters
    ----------
    damper : ModifiedLuGre
        The model of the inverse and the observer.
    alpha : float
        1 = skyhook, 0 = groundhook, in between = hybrid (default 0.5 for ``hybrid``).
    c_sky, c_gnd : float
        [N s/m]; defaults :func:`critical_gains` of the car.
    name : str
    """

    damper: LuGreLike
    alpha: float = 1.0
    c_sky: float = 3000.0
    c_gnd: float = 3000.0
    name: str = "skyhook"
    record_names = ("f_c", "z_hat")
    record_units = ("N", "m")
    kernel = staticmethod(_hook_kernel)

    def __post_init__(self) -> None:
        if not 0.0 <= float(self.alpha) <= 1.0:
            raise InputError(f"alpha must be in [0, 1], got {self.alpha!r}")
        for n in ("c_sky", "c_gnd"):
            object.__setattr__(self, n, check_nonnegative(n, getattr(self, n)))

    @classmethod
    def from_setup(cls, setup):
        c_sky, c_gnd = critical_gains(setup.vehicle)
        # by name: skyhook 1, groundhook 0, hybrid 0.5; as module:Class, the class default (1)
        alpha = {"skyhook": 1.0, "groundhook": 0.0, "hybrid": 0.5}.get(setup.name, cls.alpha)
        o = setup.options
        return cls(setup.damper, alpha=float(o.get("alpha", alpha)),
                   c_sky=float(o.get("c_sky", c_sky)), c_gnd=float(o.get("c_gnd", c_gnd)),
                   name=setup.name if ":" not in setup.name else cls.name)  # fmt: skip

    def params(self) -> np.ndarray:
        return HOOK_PARAMS.pack(damper=self.damper.as_array(), v_max=self.damper.v_max,
                                alpha=self.alpha, c_sky=self.c_sky, c_gnd=self.c_gnd)  # fmt: skip

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)

    def check_vehicle(self, vehicle) -> None:
        require_quarter_car(self, vehicle)

    def to_config(self) -> dict:
        return {"controller": self.name, "alpha": self.alpha, "c_sky": self.c_sky,
                "c_gnd": self.c_gnd}  # fmt: skip


# -- clipped optimal (LQR) ---------------------------------------------------------------------
LQR_PARAMS = Layout(damper=LUGRE_ARRAY.size, v_max=1, K=4)
"""Parameters of the clipped-LQR kernel: the damper model, ``v_max`` [V], and the gain ``K``
on ``[x1 - d, x2 - d, x1', x2']`` (the active force is ``-K xi`` [N])."""
_L_DAMPER, _L_VMAX, _L_K = (LQR_PARAMS.offset(n) for n in ("damper", "v_max", "K"))


@controller_kernel
def _lqr_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :data:`LQR_PARAMS`; s = [z^]. Records the LQR force ``f_lqr``, the wanted
    (dissipative) force ``f_c`` and ``z_hat``."""
    d = meas[M_D]
    xi0, xi1, xi2, xi3 = meas[M_X1] - d, meas[M_X2] - d, meas[M_X1D], meas[M_X2D]
    kk = _L_K
    # the force on the body of the LQR design is -f (f: the damper's force, extension positive)
    f_lqr = -(p[kk] * xi0 + p[kk + 1] * xi1 + p[kk + 2] * xi2 + p[kk + 3] * xi3)
    xd = meas[M_XD]
    fc = f_lqr if f_lqr * xd > 0.0 else 0.0  # clipped to the dissipative set
    zh = s[0]
    v[0], s[0] = track_force(fc, zh, xd, p, _L_DAMPER, p[_L_VMAX], dt)  # (34), observer (17)
    rec[0] = f_lqr
    rec[1] = fc
    rec[2] = zh


def lqr_gain(car, weights=None) -> np.ndarray:
    """The LQR gain ``K`` (``f = -K xi``, ``xi = [x1 - d, x2 - d, x1', x2']``) of the linear
    quarter car (the damper's passive part excluded: the LQR force is the whole damper force)
    minimising ``int (w_acc x2'')^2 + (w_susp (x2 - x1))^2 + (w_tyre (x1 - d))^2 +
    (w_force f)^2 dt`` with the road velocity as white noise.

    The weights are those of the H-infinity baseline (:class:`semiactive.control.hinf.HinfWeights`:
    one over the acceptable size of each signal, Bryson's rule), so both designs share one
    criterion.
    """
    import control

    from semiactive.control.hinf import HinfWeights

    w = weights or HinfWeights()
    _, _, K, _, L = car.matrices()
    if not np.allclose(K @ np.ones(2) + L[:, 0], 0.0):
        raise InputError("lqr-clipped needs a car that the road moves rigidly (K 1 + L = 0)")
    plant = car.state_space()  # states [x1, x2, x1', x2'], inputs [d, f]
    A = np.asarray(plant.A)
    B = np.asarray(plant.B)[:, [plant.input_index["f"]]]
    # performance outputs z = Cz xi + Dz f: body acceleration, suspension and tyre deflection
    Cz = np.vstack([w.acc * A[3], w.susp * np.array([-1.0, 1.0, 0, 0]),
                    w.tyre * np.array([1.0, 0, 0, 0])])  # fmt: skip
    Dz = np.vstack([w.acc * B[3], [[0.0]], [[0.0]]])
    Q = Cz.T @ Cz
    N = Cz.T @ Dz
    R = Dz.T @ Dz + w.force**2
    gain, _, _ = control.lqr(A, B, Q, R, N)
    return np.asarray(gain, dtype=float).reshape(4)


@dataclass(frozen=True, eq=False)
class LQRClipped(Controller):
    """Clipped optimal control: the LQR force of the linear quarter car (:func:`lqr_gain`),
    kept where the damper can produce it (``f x' > 0``) and 0 elsewhere, turned into a voltage
    by the inverse model (34) with the observer ``z^``.

    Parameters
    ----------
    K : array_like
        Gain on ``[x1 - d, x2 - d, x1', x2']`` [N/m, N/m, N s/m, N s/m].
    damper : ModifiedLuGre
    """

    K: np.ndarray
    damper: LuGreLike
    name = "lqr-clipped"
    record_names = ("f_lqr", "f_c", "z_hat")
    record_units = ("N", "N", "m")
    kernel = staticmethod(_lqr_kernel)

    @classmethod
    def from_setup(cls, setup):
        return cls(lqr_gain(setup.vehicle, setup.options.get("weights")), setup.damper)

    def params(self) -> np.ndarray:
        return LQR_PARAMS.pack(damper=self.damper.as_array(), v_max=self.damper.v_max,
                               K=np.asarray(self.K, dtype=float).reshape(4))  # fmt: skip

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)

    def check_vehicle(self, vehicle) -> None:
        require_quarter_car(self, vehicle)

    def to_config(self) -> dict:
        return {"controller": self.name, "K": [float(x) for x in np.ravel(self.K)]}
