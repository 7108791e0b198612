"""The paper's Lyapunov-based adaptive controller (4)-(26), and its named variants.

Notation of the paper's section 3 ("Adaptive control design"). Desired position 0 for both
masses, so the tracking error is ``e = xs`` (4) and the filtered error ``r = e' + alpha e``
(5). The plant obeys ``M r' = Y phi - H f`` (6)-(8) with the regressor

    Y = [[a1 x1',  0,      x2'-x1',  d-x1,  x2-x1],
         [0,       a2 x2', x1'-x2',  0,     x1-x2]],   phi = [m1, m2, c, k1, k2]

and the damper force in its theta-form ``f = th11 z + th12 v z - th13 |x'| z + th21 x' +
th22 v x'`` (``th1 = [sa, s0, s1 a0]``, ``th2 = [s1 + s2, sb]``). The controller keeps the
estimates ``phi^, th1^, th2^``, the observer ``z^`` (17) and the filters ``zeta1..3`` (24), and
solves (12)-(13) for the voltage.

**One input, two equations.** (13) is a 2-vector equation for one scalar ``v``; the paper's
proof treats the system as fully actuated. The *literal* controller solves it in the least
squares sense, ``v = H^T rhs / (H^T H beta)``, then clips to ``[0, v_max]``; ``|beta| <
beta_min`` is replaced by ``sign(beta) beta_min`` (the guard). The Lyapunov argument (19)-(26)
does not hold for it.

Variants (same kernel, switches in the parameter vector):

``adaptive-body`` (objective on the actuated direction)
    Drive only the body's filtered error ``r = x2' + a2 x2`` to zero, treating the measured
    wheel motion as a known input. The body row ``m2 r' = Y_2 phi - f`` has one input and one
    equation, so the paper's derivation (10)-(26) holds exactly with ``H^T r -> r`` and
    ``Y -> Y_2`` (the 1-DOF analogue of the tests) — until the semi-active clip acts.
``adaptive-composite`` (+ composite adaptation with a force sensor, + projection)
    The estimates cannot converge from the paper's measurements alone: scaling every parameter
    (``M, C, K, k1`` in ``L``, and ``th1, th2``) by one factor leaves every trajectory unchanged
    (``a0`` is known), so only ratios are identifiable (the tests show it). One absolute
    reference fixes the scale; the least instrument that gives it is the damper's load cell
    (standard on MR-damper rigs and needed by clipped-optimal control). The composite law adds
    recursive-least-squares prediction-error terms to the Lyapunov gradient: the filtered
    wheel and body equations ``W phi = +-F f`` (first-order filter ``F = lf/(s + lf)``, so no
    acceleration is needed: ``F x'' = lf (x' - F x')``) and the damper equation
    ``f_meas = rho1(z^) th1 + rho2 th2``. Estimates are projected onto physical bounds
    (``[0.5, 2]`` times the initial estimate).
``adaptive-smooth`` (+ a voltage penalty in (13): chattering removed)
    ``adaptive-composite`` with (13) solved as the regularised least-squares problem
    ``min_v (beta v - num)^2 + delta^2 v^2``, i.e. ``v = num beta / (beta^2 + delta^2)``
    instead of ``num / beta`` with its guard. The penalty is the distance of the force from
    the un-energised (passive) damper's, ``f - f(0) = beta v``, in newtons per volt ``delta``.
    It is a smooth boundary layer where ``beta`` (the force's sensitivity to voltage) passes
    through zero, which is where the composite law jumps between 0 and ``v_max``; away from it
    (``|beta| >> delta``) the law is the paper's. What it changes in the Lyapunov argument: with
    the body objective, ``dV/dt = -K2 r2^2 - r2 e`` where ``e = beta (v - num/beta)`` is the
    force the law declines to ask for, ``|e| = |num| delta^2 / (beta^2 + delta^2)`` before the
    clip (``tests/test_adaptive.py`` checks this identity at random states). So ``V`` decreases
    wherever ``K2 |r2| > |e|``: ``r2`` is ultimately bounded, no longer driven to zero, and the
    bound vanishes as ``delta -> 0``.

Adaptation runs until ``adapt_until`` (the end of the adaptation stage, 11 s); the controllers
are then "tested using reached parameters" (frozen estimates; ``z^`` and the filters go on).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NotRequired, TypedDict

import numpy as np

from semiactive.control.controllers import (
    M_D,
    M_F,
    M_X1,
    M_X1D,
    M_X2,
    M_X2D,
    Controller,
    controller_kernel,
    require_quarter_car,
)
from semiactive.core.errors import InputError, check_positive
from semiactive.core.jit import njit_cached
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import z_relax
from semiactive.models.dampers import ModifiedLuGre
from semiactive.models.roads import PaperRoad
from semiactive.models.vehicles import QuarterCar

__all__ = [
    "AdaptiveGains",
    "AdaptiveController",
    "ESTIMATE_MEANINGS",
    "ESTIMATE_NAMES",
    "ESTIMATE_UNITS",
    "PARAMS",
    "STATE",
    "adaptive_law",
    "offset_models",
    "true_estimates",
]

ESTIMATE_NAMES = ("m1", "m2", "c", "k1", "k2", "theta11", "theta12", "theta13", "theta21",
                  "theta22")  # fmt: skip
"""The estimated parameters: phi = [m1, m2, c, k1, k2] (8), theta1 = [sigma_a, sigma_0,
sigma_1 a0], theta2 = [sigma_1 + sigma_2, sigma_b]."""
ESTIMATE_MEANINGS = ("wheel mass", "body mass", "suspension damping", "tyre stiffness",
                     "suspension stiffness", "sigma_a", "sigma_0", "sigma_1 a0",
                     "sigma_1 + sigma_2", "sigma_b")  # fmt: skip
"""What each of :data:`ESTIMATE_NAMES` is: the car's parameters and the damper's (2)-(3)."""
ESTIMATE_UNITS = ("kg", "kg", "N s/m", "N/m", "N/m", "N/m", "N/(m V)", "N s/m^2", "N s/m",
                  "N s/(m V)")  # fmt: skip
"""Units of :data:`ESTIMATE_NAMES`."""

PARAMS = Layout(alpha=2, K=2, gamma_phi=5, gamma_2=2, gamma_1=3, a0=1, v_max=1, beta_min=1,
                beta_layer=1,
                objective=1, composite=1, t_freeze=1, filter_rate=1, rls_p0=1, projection=1,
                lower=10, upper=10, scale=10)  # fmt: skip
"""The kernel's parameter vector: the gains of :class:`AdaptiveGains`, the known ``a0``, the
clip ``v_max``, the switches (1.0 = on: body objective, composite law, projection), the time
adaptation stops [s], and per estimate its projection bounds and normalising scale."""
STATE = Layout(estimates=10, z_hat=1, zeta=3, v_prev=1, filters=6, cov_car=25, cov_damper=25)
"""The kernel's state vector: the estimates (:data:`ESTIMATE_NAMES`), the observer ``z^``
(17), the filters ``zeta1..3`` (24), the previous voltage, the composite law's six first-order
filters and its two 5x5 covariances (row-major)."""

# offsets for the compiled kernel (numba freezes these module-level integers)
_A1, _K1 = PARAMS.offset("alpha"), PARAMS.offset("K")
_A2, _K2 = _A1 + 1, _K1 + 1
_GPHI, _G2, _G1 = PARAMS.offset("gamma_phi"), PARAMS.offset("gamma_2"), PARAMS.offset("gamma_1")
_A0, _VMAX, _BETA_MIN = PARAMS.offset("a0"), PARAMS.offset("v_max"), PARAMS.offset("beta_min")
_BLAYER = PARAMS.offset("beta_layer")
_OBJECTIVE, _COMPOSITE = PARAMS.offset("objective"), PARAMS.offset("composite")
_T_FREEZE, _LF = PARAMS.offset("t_freeze"), PARAMS.offset("filter_rate")
_P0 = PARAMS.offset("rls_p0")
_PROJECT, _LO, _HI = PARAMS.offset("projection"), PARAMS.offset("lower"), PARAMS.offset("upper")
_SCALE = PARAMS.offset("scale")
_PHI, _ZH, _ZETA = STATE.offset("estimates"), STATE.offset("z_hat"), STATE.offset("zeta")
_VPREV, _FILT = STATE.offset("v_prev"), STATE.offset("filters")
_PC, _PD = STATE.offset("cov_car"), STATE.offset("cov_damper")
_NEST = STATE.sizes["estimates"]
"""Estimates ``[m1, m2, c, k1, k2, th11, th12, th13, th21, th22]`` (the car's, then the damper's
theta-form)."""
_TH = _PHI + 5  # the damper's estimates after the car's five


def true_estimates(car: QuarterCar, damper: ModifiedLuGre) -> np.ndarray:
    """The true values of :data:`ESTIMATE_NAMES` for a car and a damper."""
    th1, th2 = damper.theta()
    return np.concatenate([car.as_array(), th1, th2])


def offset_models(car: QuarterCar, damper: ModifiedLuGre, car_offset: float = 0.15,
                  damper_offset: float = 0.10) -> tuple[QuarterCar, ModifiedLuGre]:  # fmt: skip
    """The models a controller starts from when it does not know the true ones: the car's
    parameters times ``1 + car_offset`` and the damper's ``sigma`` parameters times ``1 +
    damper_offset`` (``a0`` and ``v_max`` exact). The adaptive controllers start from these, and
    ``hinf-offset`` is designed on them."""
    fc, fd = 1.0 + car_offset, 1.0 + damper_offset
    car0 = QuarterCar(*(fc * car.as_array()))
    d: dict[str, Any] = damper.to_dict()
    damper0 = ModifiedLuGre(**{k: (fd * v if k.startswith("sigma") else v) for k, v in d.items()})
    return car0, damper0


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains of (5), (12) and (22) (SI units).

    Attributes
    ----------
    alpha : (float, float)
        ``alpha = diag(a1, a2)`` of (5) [1/s].
    K : (float, float)
        ``K = diag(K1, K2)`` of (12) [N s/m].
    gamma_phi : 5 floats
        ``Gamma_phi`` of (22), for ``m1, m2, c, k1, k2`` [units^2 / (N m/s) / s, i.e. phi-unit
        per (regressor x r) per second].
    gamma_2 : (float, float)
        ``Gamma_2`` for ``th21, th22``.
    gamma_1 : (float, float, float)
        ``g1, g2, g3`` for ``th11, th12, th13``.
    beta_min : float
        Guard of (13): ``|beta|`` below this [N/V] is replaced by ``sign(beta) beta_min``.
    beta_layer : float
        Smooth boundary layer ``delta`` [N/V] of the division by beta in (13): ``v = num beta /
        (beta^2 + delta^2)`` instead of ``num / beta`` with its guard; used by the variants
        with ``boundary_layer`` on (``adaptive-smooth``).
    filter_rate : float
        ``lf`` [rad/s] of the composite law's filter ``F = lf/(s + lf)``.
    rls_p0 : float
        Initial covariance of the composite law's recursive least squares, in the normalised
        coordinates ``estimate / initial estimate``.
    """

    alpha: tuple[float, float] = (10.0, 20.0)
    K: tuple[float, float] = (2000.0, 300.0)
    gamma_phi: tuple[float, ...] = (0.5, 4.0, 2.0e3, 5.0e6, 2.0e5)
    gamma_2: tuple[float, float] = (500.0, 100.0)
    gamma_1: tuple[float, float, float] = (5.0e8, 5.0e8, 1.0e8)
    beta_min: float = 150.0
    beta_layer: float = 200.0
    filter_rate: float = 20.0
    rls_p0: float = 1.0

    def __post_init__(self) -> None:
        for name, n in (("alpha", 2), ("K", 2), ("gamma_phi", 5), ("gamma_2", 2), ("gamma_1", 3)):
            vals = tuple(getattr(self, name))
            if len(vals) != n:
                raise InputError(f"gains.{name} needs {n} values, got {len(vals)}")
            object.__setattr__(self, name, tuple(check_positive(f"gains.{name}", v) for v in vals))
        for name in ("beta_min", "beta_layer", "filter_rate", "rls_p0"):
            object.__setattr__(self, name, check_positive(f"gains.{name}", getattr(self, name)))

    def scaled(self, factor: float) -> AdaptiveGains:
        """The same gains with the Lyapunov adaptation gains (22) multiplied by ``factor``."""
        from dataclasses import replace

        (g21, g22), (g11, g12, g13) = self.gamma_2, self.gamma_1
        return replace(
            self,
            gamma_phi=tuple(factor * g for g in self.gamma_phi),
            gamma_2=(factor * g21, factor * g22),
            gamma_1=(factor * g11, factor * g12, factor * g13),
        )

    def to_dict(self) -> dict:
        """The gains as lists/floats, for the experiment's configuration."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}


class _Variant(TypedDict):
    """The options of a named variant: :class:`AdaptiveController`'s parameters of that name."""

    objective: str
    composite: bool
    projection: bool
    boundary_layer: NotRequired[bool]


VARIANTS: dict[str, _Variant] = {
    "adaptive": {"objective": "both", "composite": False, "projection": False},
    "adaptive-body": {"objective": "body", "composite": False, "projection": False},
    "adaptive-composite": {"objective": "body", "composite": True, "projection": True},
    "adaptive-smooth": {
        "objective": "body",
        "composite": True,
        "projection": True,
        "boundary_layer": True,
    },
}
TRACKING_SCALE = {"adaptive-composite": 0.1, "adaptive-smooth": 0.1}
"""Factor on the Lyapunov gains (22) per variant: in the composite law the prediction-error
(RLS) terms identify and the tracking term, which pulls the estimates wherever it makes ``r``
smaller, is kept ten times weaker."""
"""The named controllers: the literal one and its variants (see the module docstring)."""


@dataclass(frozen=True)
class AdaptiveController(Controller):
    """Adaptive controller of (4)-(26) running inside the engine.

    Parameters
    ----------
    car_estimate : QuarterCar
        Initial estimate ``phi^(0)``.
    damper_estimate : ModifiedLuGre
        Initial estimate of the damper; its ``a0`` is taken as known (as in the paper's section
        3) and ``v_max`` is the clip.
    gains : AdaptiveGains
    objective : {"both", "body"}
        ``"both"``: the paper's ``r = [r1, r2]`` and least-squares (13); ``"body"``: the
        actuated direction only (see the module docstring).
    composite : bool
        Add the force-sensor prediction-error (RLS) terms to the adaptation.
    projection : bool
        Clip each estimate to ``[0.5, 2]`` times its initial value after every update.
    boundary_layer : bool
        Solve (13) with the voltage penalty ``gains.beta_layer`` (``adaptive-smooth``).
    adapt_until : float
        Time [s] after which the estimates are frozen (default: the end of the paper's
        adaptation stage, :attr:`PaperRoad.T_ADAPT_END`).
    name : str
    """

    car_estimate: QuarterCar
    damper_estimate: ModifiedLuGre
    gains: AdaptiveGains = field(default_factory=AdaptiveGains)
    objective: str = "both"
    composite: bool = False
    projection: bool = False
    boundary_layer: bool = False
    adapt_until: float = PaperRoad.T_ADAPT_END
    name: str = "adaptive"

    record_names = ESTIMATE_NAMES + ("z_hat", "beta", "v_cmd")
    record_units = ESTIMATE_UNITS + ("m", "N/V", "V")
    # kernel: set below the class (the kernel is defined after it)

    def __post_init__(self) -> None:
        if self.objective not in ("both", "body"):
            raise InputError(f"objective must be 'both' or 'body', got {self.objective!r}")

    @classmethod
    def variant(cls, name: str, car: QuarterCar, damper: ModifiedLuGre, *, car_offset=0.15,
                damper_offset=0.10, gains: AdaptiveGains | None = None,
                adapt_until: float = PaperRoad.T_ADAPT_END) -> AdaptiveController:  # fmt: skip
        """A named controller (:data:`VARIANTS`) whose initial estimates are the true car's
        parameters times ``1 + car_offset`` and the damper's times ``1 + damper_offset``
        (``a0`` and ``v_max`` exact)."""
        if name not in VARIANTS:
            raise InputError(f"unknown adaptive variant {name!r} (choose {', '.join(VARIANTS)})")
        car0, damper0 = offset_models(car, damper, car_offset, damper_offset)
        gains = (gains or AdaptiveGains()).scaled(TRACKING_SCALE.get(name, 1.0))
        return cls(car0, damper0, gains, adapt_until=adapt_until, name=name,
                   **VARIANTS[name])  # fmt: skip

    @classmethod
    def from_setup(cls, setup) -> AdaptiveController:
        """The variant ``setup.name`` for the true car ``setup.vehicle`` and damper
        ``setup.damper``, starting ``car_offset`` / ``damper_offset`` off (options; default
        0.15 / 0.10), with the options ``gains`` and ``adapt_until`` [s]."""
        opts = setup.options
        return cls.variant(setup.name, setup.vehicle, setup.damper,
                           car_offset=opts.get("car_offset", 0.15),
                           damper_offset=opts.get("damper_offset", 0.10),
                           gains=opts.get("gains"),
                           adapt_until=opts.get("adapt_until", PaperRoad.T_ADAPT_END))  # fmt: skip

    def initial_estimates(self) -> np.ndarray:
        """``[phi^(0), th1^(0), th2^(0)]`` in the order of :data:`ESTIMATE_NAMES`."""
        return true_estimates(self.car_estimate, self.damper_estimate)

    def params(self) -> np.ndarray:
        g = self.gains
        est0 = self.initial_estimates()
        return PARAMS.pack(
            alpha=g.alpha, K=g.K, gamma_phi=g.gamma_phi, gamma_2=g.gamma_2, gamma_1=g.gamma_1,
            a0=self.damper_estimate.a0, v_max=self.damper_estimate.v_max,
            beta_min=g.beta_min, beta_layer=g.beta_layer if self.boundary_layer else 0.0,
            objective=float(self.objective == "body"),
            composite=float(self.composite), t_freeze=self.adapt_until,
            filter_rate=g.filter_rate, rls_p0=g.rls_p0, projection=float(self.projection),
            lower=0.5 * est0, upper=2.0 * est0, scale=est0,
        )  # fmt: skip

    def initial_state(self) -> np.ndarray:
        cov = (self.gains.rls_p0 * np.eye(5)).ravel()
        return STATE.pack(estimates=self.initial_estimates(), z_hat=0.0, zeta=np.zeros(3),
                          v_prev=0.0, filters=np.zeros(6), cov_car=cov, cov_damper=cov)  # fmt: skip

    def check_vehicle(self, vehicle) -> None:
        require_quarter_car(self, vehicle)

    def to_config(self) -> dict:
        return {
            "controller": self.name,
            "objective": self.objective,
            "composite": self.composite,
            "projection": self.projection,
            "boundary_layer": self.boundary_layer,
            "adapt_until": self.adapt_until,
            "gains": self.gains.to_dict(),
            "initial_estimates": dict(
                zip(ESTIMATE_NAMES, self.initial_estimates().tolist(), strict=True)
            ),  # fmt: skip
        }


# -- compiled kernel --------------------------------------------------------------------------
@njit_cached(inline="always")
def _filters_update(dt, meas, p, s):
    """First-order filters ``F = lf/(s + lf)`` of x1', x2', x1, x2, d and f_meas (exact ZOH)."""
    ef = np.exp(-p[_LF] * dt)
    for i in range(6):
        s[_FILT + i] = ef * s[_FILT + i] + (1.0 - ef) * meas[(M_X1D, M_X2D, M_X1, M_X2, M_D,
                                                                M_F)[i]]  # fmt: skip


@njit_cached(inline="always")
def _rls_row(s, pofs, base, w0, w1, w2, w3, w4, target, p):
    """One recursive-least-squares update of 5 estimates ``s[base:base+5]`` from the row
    ``w . est = target``, in coordinates normalised by the initial estimates (scales in p)."""
    q0 = w0 * p[_SCALE + base]
    q1 = w1 * p[_SCALE + base + 1]
    q2 = w2 * p[_SCALE + base + 2]
    q3 = w3 * p[_SCALE + base + 3]
    q4 = w4 * p[_SCALE + base + 4]
    err = (w0 * s[base] + w1 * s[base + 1] + w2 * s[base + 2] + w3 * s[base + 3]
           + w4 * s[base + 4] - target)  # fmt: skip
    pw0 = s[pofs] * q0 + s[pofs + 1] * q1 + s[pofs + 2] * q2 + s[pofs + 3] * q3 + s[pofs + 4] * q4
    pw1 = (s[pofs + 5] * q0 + s[pofs + 6] * q1 + s[pofs + 7] * q2 + s[pofs + 8] * q3
           + s[pofs + 9] * q4)  # fmt: skip
    pw2 = (s[pofs + 10] * q0 + s[pofs + 11] * q1 + s[pofs + 12] * q2 + s[pofs + 13] * q3
           + s[pofs + 14] * q4)  # fmt: skip
    pw3 = (s[pofs + 15] * q0 + s[pofs + 16] * q1 + s[pofs + 17] * q2 + s[pofs + 18] * q3
           + s[pofs + 19] * q4)  # fmt: skip
    pw4 = (s[pofs + 20] * q0 + s[pofs + 21] * q1 + s[pofs + 22] * q2 + s[pofs + 23] * q3
           + s[pofs + 24] * q4)  # fmt: skip
    den = 1.0 + q0 * pw0 + q1 * pw1 + q2 * pw2 + q3 * pw3 + q4 * pw4
    pw = (pw0, pw1, pw2, pw3, pw4)
    for i in range(5):
        s[base + i] -= p[_SCALE + base + i] * pw[i] / den * err
        for j in range(5):
            s[pofs + 5 * i + j] -= pw[i] * pw[j] / den


@njit_cached()
def _composite_update(dt, meas, p, s, zh, v_prev, xd, axd):
    """Prediction-error (RLS) terms of the composite law, from the damper's load cell."""
    lf = p[_LF]
    fx1d, fx2d, fx1, fx2, fd, ff = (s[_FILT], s[_FILT + 1], s[_FILT + 2], s[_FILT + 3],
                                    s[_FILT + 4], s[_FILT + 5])  # fmt: skip
    x1d, x2d = meas[M_X1D], meas[M_X2D]
    # filtered wheel row: m1 F x1'' - c F(x2'-x1') - k1 F(d-x1) - k2 F(x2-x1) = F f
    _rls_row(s, _PC, 0, lf * (x1d - fx1d), 0.0, -(fx2d - fx1d), -(fd - fx1), -(fx2 - fx1), ff, p)
    # filtered body row: m2 F x2'' - c F(x1'-x2') - k2 F(x1-x2) = -F f
    _rls_row(s, _PC, 0, 0.0, lf * (x2d - fx2d), -(fx1d - fx2d), 0.0, -(fx1 - fx2), -ff, p)
    # damper row (2)-(3): f = th11 z + th12 v z - th13 |x'| z + th21 x' + th22 v x'
    _rls_row(s, _PD, 5, zh, v_prev * zh, -axd * zh, xd, v_prev * xd, meas[M_F], p)
    _filters_update(dt, meas, p, s)


@njit_cached()
def adaptive_law(meas, p, s, clip):
    """Control law (10)-(13) and the right-hand sides of the adaptation laws (22) and filters
    (24) at one instant (no integration: the kernel and the Lyapunov tests share this).

    Returns
    -------
    v, v_cmd, beta, htr : float
        Applied (clipped if ``clip``) and commanded voltage, guarded beta, ``H^T r`` (``r2`` for
        the body objective).
    dest : tuple of 10 floats
        ``d/dt [phi^, th11^, th12^, th13^, th21^, th22^]`` by (22) with the applied ``v``.
    u1, u2, u3 : float
        Inputs of the filters (24): ``zeta_i' = -a0 |x'| zeta_i + u_i``.
    """
    x1, x2, x1d, x2d, d = meas[M_X1], meas[M_X2], meas[M_X1D], meas[M_X2D], meas[M_D]
    a1, a2 = p[_A1], p[_A2]
    body = p[_OBJECTIVE] > 0.5
    xd = x2d - x1d
    axd = abs(xd)
    m1, m2, c, k1, k2 = s[_PHI], s[_PHI + 1], s[_PHI + 2], s[_PHI + 3], s[_PHI + 4]
    th11, th12, th13, th21, th22 = s[_TH], s[_TH + 1], s[_TH + 2], s[_TH + 3], s[_TH + 4]
    zh = s[_ZH]
    z1, z2, z3 = s[_ZETA], s[_ZETA + 1], s[_ZETA + 2]
    # filtered errors (5) and the regressor rows (7)
    r1 = x1d + a1 * x1
    r2 = x2d + a2 * x2
    y1 = (a1 * x1d, 0.0, x2d - x1d, d - x1, x2 - x1)
    y2 = (0.0, a2 * x2d, x1d - x2d, 0.0, x1 - x2)
    yphi1 = y1[0] * m1 + y1[2] * c + y1[3] * k1 + y1[4] * k2
    yphi2 = y2[1] * m2 + y2[2] * c + y2[4] * k2
    chi = -th11 * zh + th13 * axd * zh - th21 * xd  # (10)
    comp = -th11 * z1 + th13 * axd * z3  # the zeta terms of (12)
    beta = th12 * zh + th22 * xd + th12 * z2  # (13)
    delta = p[_BLAYER]
    if delta > 0.0:  # smooth boundary layer: 1/beta -> beta / (beta^2 + delta^2)
        inv = beta / (beta * beta + delta * delta)
    else:
        if abs(beta) < p[_BETA_MIN]:  # guard
            beta = p[_BETA_MIN] if beta >= 0.0 else -p[_BETA_MIN]
        inv = 1.0 / beta
    if body:  # body row only: one input, one equation (H -> 1, r -> r2)
        htr = r2
        v_cmd = (p[_K2] * r2 + chi + yphi2 + comp) * inv
    else:  # (13) in the least-squares sense, H = [-1, 1]: v = H^T rhs / (H^T H beta)
        htr = r2 - r1
        rhs1 = p[_K1] * r1 - chi + yphi1 - comp
        rhs2 = p[_K2] * r2 + chi + yphi2 + comp
        v_cmd = (rhs2 - rhs1) * inv / 2.0
    v = v_cmd
    if clip:
        if not v > 0.0:
            v = 0.0
        elif v > p[_VMAX]:
            v = p[_VMAX]
    # adaptation laws (22), with the v actually applied
    if body:
        dphi = (0.0, p[_GPHI + 1] * y2[1] * r2, p[_GPHI + 2] * y2[2] * r2, 0.0,
                p[_GPHI + 4] * y2[4] * r2)  # fmt: skip
    else:
        dphi = (p[_GPHI] * y1[0] * r1, p[_GPHI + 1] * y2[1] * r2,
                p[_GPHI + 2] * (y1[2] * r1 + y2[2] * r2), p[_GPHI + 3] * y1[3] * r1,
                p[_GPHI + 4] * (y1[4] * r1 + y2[4] * r2))  # fmt: skip
    dest = (
        dphi[0], dphi[1], dphi[2], dphi[3], dphi[4],
        -p[_G1] * (zh + z1) * htr,
        -p[_G1 + 1] * v * (zh + z2) * htr,
        p[_G1 + 2] * axd * (zh + z3) * htr,
        -p[_G2] * xd * htr,
        -p[_G2 + 1] * v * xd * htr,
    )  # fmt: skip
    return v, v_cmd, beta, htr, dest, -htr, -v * htr, axd * htr


@controller_kernel
def _adaptive_kernel(k, t, dt, meas, p, s, v_out, rec):
    v, v_cmd, beta, htr, dest, u1, u2, u3 = adaptive_law(meas, p, s, True)
    for i in range(_NEST):
        rec[i] = s[_PHI + i]
    rec[_NEST] = s[_ZH]
    rec[_NEST + 1] = beta
    rec[_NEST + 2] = v_cmd
    # -- integrate over [t, t + dt] with the applied v: exact for (17) and (24), whose rate
    #    a0 |x'| is fast; explicit Euler for the slow estimates
    xd = meas[M_X2D] - meas[M_X1D]
    lam = p[_A0] * abs(xd)
    decay = np.exp(-lam * dt)
    gain = (1.0 - decay) / lam if lam * dt > 1e-12 else dt  # exact for a held input
    zh_k = s[_ZH]
    v_prev = s[_VPREV]
    s[_ZH] = z_relax(zh_k, xd, p[_A0], decay)  # (17)
    s[_ZETA] = s[_ZETA] * decay + gain * u1  # (24)
    s[_ZETA + 1] = s[_ZETA + 1] * decay + gain * u2
    s[_ZETA + 2] = s[_ZETA + 2] * decay + gain * u3
    s[_VPREV] = v
    if t < p[_T_FREEZE]:
        for i in range(_NEST):
            s[_PHI + i] += dt * dest[i]
        if p[_COMPOSITE] > 0.5:
            _composite_update(dt, meas, p, s, zh_k, v_prev, xd, abs(xd))
        if p[_PROJECT] > 0.5:
            for i in range(_NEST):
                s[_PHI + i] = min(max(s[_PHI + i], p[_LO + i]), p[_HI + i])
    elif p[_COMPOSITE] > 0.5:
        _filters_update(dt, meas, p, s)
    v_out[0] = v


AdaptiveController.kernel = staticmethod(_adaptive_kernel)
