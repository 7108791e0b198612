"""The paper's H-infinity baseline: the quarter-car generalized plant and its verified design.

The paper's H-infinity baseline (its section 4, "Numerical simulations") needs a linear
controller designed on the linear quarter car (1) with the damper force as the control input;
the inverse damper model (34) then turns its wanted force ``f_c`` into a voltage. The paper gives
no weights, so this module documents its own generalized plant (:func:`quarter_car_hinf_plant`)
and designs on it with the verified synthesis of :mod:`semiactive.control.robust`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from semiactive.control.robust import (
    HinfResult,
    HinfSynthesisError,
    hinf_fixed_gamma,
    hinf_synthesis,
)
from semiactive.core.errors import InputError, check_positive
from semiactive.models.vehicles import QuarterCar

__all__ = [
    "HinfWeights",
    "DEFAULT_WEIGHTS",
    "QuarterCarHinf",
    "ROAD_GQ",
    "ROAD_SPEED",
    "ROAD_N0",
    "quarter_car_hinf_plant",
    "design_quarter_car_hinf",
    "hinf_controller",
]

ROAD_GQ = 16e-6
"""Road roughness coefficient ``Gq`` of (29) [m^3] (the paper's value)."""
ROAD_SPEED = 20.0
"""Vehicle speed ``u`` of (29) [m/s] (the paper's value)."""
ROAD_N0 = 0.1
"""Reference spatial frequency ``n0`` of (29) [cycle/m] (the paper's value)."""


# --------------------------------------------------------------------------------------------
# quarter car
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HinfWeights:
    """Constant weights of the quarter-car generalized plant (:func:`quarter_car_hinf_plant`).

    Each performance output is a physical signal divided by the size we accept for it, so a
    closed-loop gain of 1 from the normalised road noise ``w`` of (29) means "every signal at
    its acceptable size". All weights must be > 0 (``force > 0`` makes ``D12`` full column
    rank, the noise scales make ``D21`` full row rank).

    How the defaults were chosen (the paper gives no weights): start from acceptable sizes
    (body 5 mm, suspension 20 mm, tyre 5 mm, force 1000 N, acceleration 2 m/s^2), then tune on
    the ideal (active, unclipped) linear loop driven by the random road (29), comparing the
    RMS responses with the passive car (``c = 300 N s/m`` plus a 1500 N s/m linear damper)
    and checking the force on the paper's test road (27). Body displacement (J1) is the
    paper's first aim, then body acceleration (J4) and rattle space (J2). Tightening the
    acceleration size from 2 to 1.5 m/s^2 buys ~8 % RMS acceleration for ~2 % of rattle space
    and ~5 % of tyre deflection; a tighter body size (2.5 mm) reduces J1 further (x 0.15) but
    makes rattle space worse than passive (x 1.03). With the design back-off of
    :func:`design_quarter_car_hinf` (1.5) the defaults give, relative to that passive car,
    RMS body displacement x 0.25, acceleration x 0.90, suspension deflection x 0.98, tyre
    deflection x 1.09, an RMS force of ~165 N on road (29) and a peak force of ~530 N on
    the 2 cm bump of (27) -- within the MR damper's range.

    Attributes
    ----------
    acc : float
        Body-acceleration weight [1/(m/s^2)] on ``x2''`` (default 1/(1.5 m/s^2)).
    body : float
        Body-displacement weight [1/m] on ``x2`` (default 1/(5 mm)).
    susp : float
        Suspension-deflection (rattle space) weight [1/m] on ``x2 - x1`` (default 1/(20 mm)).
    tyre : float
        Tyre-deflection weight [1/m] on ``x1 - d`` (default 1/(5 mm), road holding).
    force : float
        Control-force weight [1/N] on ``f`` (default 1/(1000 N), the MR damper's range).
    noise_pos : float
        Scale of the measurement noise on ``x1`` and ``x2`` [m] (default 0.1 mm).
    noise_vel : float
        Scale of the measurement noise on ``x1'`` and ``x2'`` [m/s] (default 1 mm/s).
    noise_road : float
        Scale of the measurement noise on ``d`` [m] (default 0.1 mm).
    """

    acc: float = 1.0 / 1.5
    body: float = 1.0 / 5e-3
    susp: float = 1.0 / 20e-3
    tyre: float = 1.0 / 5e-3
    force: float = 1.0 / 1000.0
    noise_pos: float = 1e-4
    noise_vel: float = 1e-3
    noise_road: float = 1e-4

    def __post_init__(self) -> None:
        for name in (
            "acc",
            "body",
            "susp",
            "tyre",
            "force",
            "noise_pos",
            "noise_vel",
            "noise_road",
        ):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))


DEFAULT_WEIGHTS = HinfWeights()
"""The default :class:`HinfWeights` (frozen, so safe as a default argument)."""


def _road_filter() -> tuple[float, float]:
    """``(w0, b)`` of the road (29): ``d' = -w0 d + b w``, ``w0 = 2 pi u n0`` [rad/s],
    ``b = sqrt(Gq u)`` [m/sqrt(s)]."""
    return 2.0 * math.pi * ROAD_SPEED * ROAD_N0, math.sqrt(ROAD_GQ * ROAD_SPEED)


PLANT_INPUTS = ("w", "n_x1", "n_x2", "n_x1_dot", "n_x2_dot", "n_d", "f")
"""Inputs of :func:`quarter_car_hinf_plant`: the road noise, five measurement noises, the force."""
PLANT_OUTPUTS = ("z_acc", "z_body", "z_susp", "z_tyre", "z_force",
                 "y_x1", "y_x2", "y_x1_dot", "y_x2_dot", "y_d")  # fmt: skip
"""Outputs of :func:`quarter_car_hinf_plant`: five performance outputs, five measurements."""
PLANT_STATES = ("x1", "x2", "x1_dot", "x2_dot", "d")
"""States of :func:`quarter_car_hinf_plant` [m, m, m/s, m/s, m]."""


def quarter_car_hinf_plant(car: QuarterCar, weights: HinfWeights = DEFAULT_WEIGHTS):
    """Generalized plant for the quarter-car H-infinity design (the paper's baseline, (34)).

    States ``x = [x1, x2, x1', x2', d]`` [m, m, m/s, m/s, m]. The car is (1),
    ``M xs'' = -C xs' - K xs - H f - L d`` with ``H = [-1, 1]^T``, ``L = [-k1, 0]^T``; the road
    ``d`` is the paper's own roughness model (29) used as disturbance shaping filter

    .. math::

        \\dot d = -\\omega_0 d + \\sqrt{G_q u}\\, w, \\qquad \\omega_0 = 2\\pi u n_0,

    with ``Gq = 16e-6 m^3``, ``u = 20 m/s``, ``n0 = 0.1 cycle/m`` (so ``w0 = 12.6 rad/s``).
    *Why this filter*: it weights the disturbance with the road spectrum the controller will
    see, and it is stable; a pure integrator road (``d' = w``) would add a mode at ``s = 0``
    that the force cannot move, so ``(A, B2)`` would not be stabilisable and the synthesis
    assumptions would fail.

    Inputs ``[w, n1..n5, f]``:

    * ``w`` — the unit-intensity white noise of (29) (for the H-infinity problem: any
      signal of unit energy), so ``d`` has the paper's road spectrum;
    * ``n1..n5`` — normalised measurement noises, ``y = [x1, x2, x1', x2', d] + N n`` with
      ``N = diag(noise_pos, noise_pos, noise_vel, noise_vel, noise_road)``. The paper takes all
      five signals as known; the small noise makes ``D21 = [0, N]`` full row rank (a requirement
      of the Glover-Doyle formulas) and keeps the gains finite;
    * ``f`` — the damper force [N] (the control, last input), sign as in (1) (``f > 0`` resists
      extension).

    Outputs ``[z1..z5, y1..y5]``:

    * ``z1 = acc x2''`` (comfort, J4), ``z2 = body x2`` (J1), ``z3 = susp (x2 - x1)``
      (rattle space, J2), ``z4 = tyre (x1 - d)`` (road holding), ``z5 = force f`` (actuator
      size, and ``D12`` full column rank);
    * ``y = [x1, x2, x1', x2', d] + N n`` (the last five outputs, the measurements).

    ``D11 = 0`` and ``D22 = 0``. With the default car (``c = 300 N s/m``) the open loop is
    stable, so ``A - j omega I`` is invertible and the rank conditions (A3), (A4) of SLICOT
    hold (the force row ``W_f f`` never vanishes; all states are measured).

    Parameters
    ----------
    car : QuarterCar
        Quarter-car parameters.
    weights : HinfWeights, optional
        Weights (default :data:`DEFAULT_WEIGHTS` ``= HinfWeights()``).

    Returns
    -------
    control.StateSpace
        5 states, 7 inputs (``nmeas = 5`` noise + road, then ``ncon = 1``), 10 outputs.
    """
    import control

    if not isinstance(car, QuarterCar):
        raise InputError(f"car must be a QuarterCar, got {type(car).__name__}")
    if not isinstance(weights, HinfWeights):
        raise InputError(f"weights must be HinfWeights, got {type(weights).__name__}")
    M, Cm, Km, Hm, Lm = car.matrices()
    Minv = np.linalg.inv(M)
    w0, b_road = _road_filter()

    A = np.zeros((5, 5))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -Minv @ Km
    A[2:4, 2:4] = -Minv @ Cm
    A[2:4, 4:5] = -Minv @ Lm
    A[4, 4] = -w0
    Bw = np.zeros((5, 1))
    Bw[4, 0] = b_road
    Bf = np.zeros((5, 1))
    Bf[2:4, :] = -Minv @ Hm

    W = weights
    N = np.diag([W.noise_pos, W.noise_pos, W.noise_vel, W.noise_vel, W.noise_road])
    C1 = np.vstack(
        [
            W.acc * A[3, :],
            W.body * np.array([0.0, 1.0, 0.0, 0.0, 0.0]),
            W.susp * np.array([-1.0, 1.0, 0.0, 0.0, 0.0]),
            W.tyre * np.array([1.0, 0.0, 0.0, 0.0, -1.0]),
            np.zeros(5),
        ]
    )
    D12 = np.array([[W.acc * Bf[3, 0]], [0.0], [0.0], [0.0], [W.force]])
    C2 = np.eye(5)
    B = np.hstack([Bw, np.zeros((5, 5)), Bf])
    C = np.vstack([C1, C2])
    D = np.zeros((10, 7))
    D[0:5, 6:7] = D12
    D[5:10, 1:6] = N
    return control.StateSpace(A, B, C, D, inputs=list(PLANT_INPUTS), outputs=list(PLANT_OUTPUTS),
                              states=list(PLANT_STATES))  # fmt: skip


@dataclass(frozen=True)
class QuarterCarHinf:
    """Quarter-car H-infinity controller (output of :func:`design_quarter_car_hinf`).

    Attributes
    ----------
    controller : control.StateSpace
        Continuous controller from the measurements ``y = [x1, x2, x1', x2', d]``
        [m, m, m/s, m/s, m] to the wanted damper force ``f_c`` [N] (sign of (1): ``f > 0``
        resists extension). 5 inputs, 1 output.
    gamma : float
        Verified achieved closed-loop H-infinity norm of the weighted plant with
        ``controller`` (``= result.gamma``).
    result : HinfResult
        Synthesis result of ``controller`` (``method = "sb10fd"`` for the backed-off design,
        that of :func:`hinf_synthesis` when ``backoff = 1``).
    weights : HinfWeights
        The weights used.
    plant : control.StateSpace
        The generalized plant (:func:`quarter_car_hinf_plant`).
    optimal : HinfResult
        The (verified) optimal synthesis of :func:`hinf_synthesis`; ``optimal.gamma`` is the
        optimal gamma ``gamma_opt`` up to its tolerance.
    backoff : float
        The factor ``>= 1``: ``controller`` is the central controller for
        ``gamma = backoff * gamma_opt``.
    """

    controller: Any
    gamma: float
    result: HinfResult
    weights: HinfWeights
    plant: Any
    optimal: HinfResult
    backoff: float

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Discrete controller ``x[k+1] = Ad x[k] + Bd y[k]``, ``f_c[k] = Cd x[k] + Dd y[k]``.

        Uses :func:`control.c2d` with the bilinear (``'tustin'``) method,
        :math:`s \\leftarrow \\frac{2}{dt}\\frac{z - 1}{z + 1}`: it maps the open left
        half-plane onto the open unit disc, so a stable controller stays stable for any
        ``dt``; it keeps the controller's direct feedthrough (``Dd != 0``, unlike a zero-order
        hold with a delayed output); and its frequency warping,
        :math:`\\omega_d = \\frac{2}{dt}\\arctan(\\omega dt / 2)`, is below 0.04 % at 100 Hz
        for ``dt = 1e-4 s``.

        Parameters
        ----------
        dt : float
            Sampling period [s], > 0.

        Returns
        -------
        Ad, Bd, Cd, Dd : ndarray
            Shapes ``(n, n), (n, 5), (1, n), (1, 5)``.
        """
        import control

        dt = check_positive("dt", dt)
        Kd = control.c2d(self.controller, dt, method="tustin")
        return (
            np.array(Kd.A, dtype=float),
            np.array(Kd.B, dtype=float),
            np.array(Kd.C, dtype=float),
            np.array(Kd.D, dtype=float),
        )


def design_quarter_car_hinf(
    car: QuarterCar, weights: HinfWeights = DEFAULT_WEIGHTS, *, backoff: float = 1.5
) -> QuarterCarHinf:
    """Design the quarter-car H-infinity controller on :func:`quarter_car_hinf_plant`.

    1. :func:`hinf_synthesis` ``(P, nmeas=5, ncon=1)`` gives the verified optimum
       ``gamma_opt`` (python-control's reported gamma is not trusted).
    2. The controller returned is the verified central controller of
       :func:`hinf_fixed_gamma` for ``gamma = backoff * gamma_opt``.

    *Why back off*: with constant weights the H-infinity optimum flattens every weighted
    channel up to the invariant-point level of the body acceleration at the wheel-hop
    frequency (``sqrt(k1/m1)``, ~11 Hz, which no suspension force can change), so the
    near-optimal controller spends force at all frequencies: with the default weights its
    RMS body acceleration on road (29) is ~2.3 times the passive car's, its RMS force ~500 N,
    and it has poles near -1e4 rad/s. The central controller at 1.5 ``gamma_opt`` keeps a
    guaranteed worst case within 50 % of the optimum (the achieved norm is checked) and is
    much closer to the H2 design: RMS acceleration x 0.9 of passive, force ~165 N RMS,
    fastest pole ~300 rad/s. ``backoff = 1`` returns the optimal controller itself.

    Parameters
    ----------
    car : QuarterCar
        Quarter-car parameters.
    weights : HinfWeights, optional
        Weights (default :data:`DEFAULT_WEIGHTS` ``= HinfWeights()``).
    backoff : float, keyword-only
        ``gamma / gamma_opt`` of the returned controller, ``>= 1`` (default 1.5).

    Returns
    -------
    QuarterCarHinf

    Raises
    ------
    InputError
        Bad ``car``, ``weights`` or ``backoff``.
    HinfSynthesisError
        No verified stabilising controller was found.

    Examples
    --------
    >>> from semiactive.models.vehicles import QuarterCar
    >>> design = design_quarter_car_hinf(QuarterCar())
    >>> design.controller.ninputs, design.controller.noutputs
    (5, 1)
    """
    backoff = check_positive("backoff", backoff)
    if backoff < 1.0:
        raise InputError(f"backoff must be >= 1, got {backoff!r}")
    P = quarter_car_hinf_plant(car, weights)
    opt = hinf_synthesis(P, 5, 1)
    res = opt if backoff == 1.0 else hinf_fixed_gamma(P, 5, 1, backoff * opt.gamma)
    if not math.isfinite(res.gamma):  # pragma: no cover - guaranteed by the synthesis
        raise HinfSynthesisError("the quarter-car design is not stable")
    return QuarterCarHinf(res.controller, res.gamma, res, weights, P, opt, backoff)


def hinf_controller(setup):
    """The paper's baseline as a controller (the registry's ``hinf``): the clipped H-infinity
    controller of :func:`design_quarter_car_hinf`, designed on ``setup.vehicle`` with the
    weights ``setup.options["weights"]`` (default :data:`DEFAULT_WEIGHTS`), discretized at
    ``setup.dt``, its force turned into a voltage by the inverse model (34) of
    ``setup.damper``.

    Parameters
    ----------
    setup : semiactive.control.registry.ControllerSetup

    Returns
    -------
    ForceTrackingController
        Named ``hinf``, with the design's verified ``gamma``.
    """
    from semiactive.control.controllers import ForceTrackingController

    design = design_quarter_car_hinf(setup.vehicle, setup.options.get("weights", DEFAULT_WEIGHTS))
    return ForceTrackingController(*design.discretize(setup.dt), setup.damper,
                                   gamma=float(design.gamma))  # fmt: skip


def hinf_offset_controller(setup):
    """``hinf-offset``: the same H-infinity design as :func:`hinf_controller`, but designed on
    the car and inverted with the damper that the adaptive controllers start from
    (:func:`semiactive.control.adaptive.offset_models`, options ``car_offset`` and
    ``damper_offset``,
    default 0.15 and 0.10): the baseline with the same wrong initial knowledge."""
    from dataclasses import replace

    from semiactive.control.adaptive import offset_models

    o = setup.options
    car0, damper0 = offset_models(setup.vehicle, setup.damper, o.get("car_offset", 0.15),
                                  o.get("damper_offset", 0.10))  # fmt: skip
    ctrl = hinf_controller(replace(setup, vehicle=car0, damper=damper0))
    return replace(ctrl, name="hinf-offset")
