"""The bound: offline optimal control of the semi-active car with full knowledge of the road
(the "optimal predictive control" of Savaresi et al., 2010, against which skyhook and ADD are
measured), the reference for the best semi-active comfort. It is an empirical bound: IPOPT
finds a local optimum of a discretised problem (a 2 ms hold, receding windows), so it is a
feasible voltage history that is checked, road by road, to lie below every causal controller
compared with it, not a proof that none can do better.

The problem, over a road ``d(t)`` known in advance on ``[0, T]`` (every wheel's, the rear
ones ``wheelbase / speed`` later):

.. math::

    \\min_{0 \\le v_j(t) \\le v_{max}} \\; J = \\frac{1}{T} \\int_0^T \\Big( a(t)^2
        + \\sum_b \\big(k_b \\, \\alpha_b(t)\\big)^2
        + \\frac{\\rho}{n_w} \\sum_w \\big(g \\, \\tfrac{k_t (x_w - d_w)}{W_w}\\big)^2
        + \\mu \\, x_s(t)^2 \\Big) dt

subject to the vehicle (1) and one modified LuGre damper (2)-(3) per corner, where ``a`` is
the vertical acceleration at the seat (:func:`~semiactive.analysis.metrics.seat_row`; the
quarter car's body ``x2''``), Wk-weighted (ISO 2631-1,
:func:`~semiactive.analysis.metrics.iso2631_wk`) when ``wk=True``; ``alpha_b`` the body's
pitch and roll accelerations, We-weighted, times their axis factors ``k_b`` (0.40 and 0.63
m/rad, :func:`scored_rotations`; the quarter car has none; ``rotations=False`` leaves them
out); ``rho`` weighs road holding (each wheel's dynamic tyre load over its static load ``W_w``,
times ``g`` so that every term is an acceleration) and ``mu`` [1/s^4] the seat's vertical
displacement ``x_s`` (the quarter car's body ``x2``, whose L2 norm is J1's numerator (30)):
with ``rho`` or ``mu`` the bound traces the front of comfort against road holding or body
displacement by weighted sums (:mod:`semiactive.studies.front`). With ``wk=True, rho=mu=0``
(the default)
``sqrt(J)`` is the ISO ``a_w`` of the quarter car's run and the point vibration total value
``a_v`` at the seat of a half or full car's, so the bound is directly the best comfort any
semi-active law can reach; with ``wk=False`` it is the literal ``integral of a^2``. Scored at
the seat alone, the half car's bound buys seat comfort with pitch: on 2 s of ISO C (seed 7)
its seat ``a_w`` is 26 % below passive's with 2.6 times passive's pitch ``a_w``; with the
rotations, 25 % below with 2.2 times (its ``a_v`` 22 % below).

Transcription (CasADi, IPOPT): a direct method by single shooting. The voltage is held over
control intervals of ``interval`` seconds (a whole number of engine steps, so the engine can
replay it); each interval is integrated by ``substeps`` steps of the engine's scheme (Strang
splitting: ``z`` half a step by the exact solution of (3) with the rod velocity held, the car
and the Wk filter a full step by classical RK4 with ``z`` frozen, ``z`` the other half step),
with the road sampled at the half steps as the engine does, so the model is stable for any
rod velocity. The state is :func:`bound_state_layout`: ``[q, q', z]`` (one ``z`` per damper)
and, with ``wk=True``, the eight states of the Wk filter driven by the seat's acceleration and
six of a We filter per scored rotation. The voltages (one per damper and interval) are the
only variables; the cost and its gradient (reverse-mode AD) come from the model run
forward, and IPOPT works with a limited-memory Hessian inside the box ``[0, v_max]``. With a C
compiler on the machine the cost and its gradient are generated as C and compiled
(:class:`WindowSolver`: 12 times faster to evaluate than in CasADi's virtual machine, the same
numbers), and each window length's NLP is built once, with the window's initial state and road
as parameters, and reused by every window, start and later bound of the same model. The car is
stable, so single shooting is well conditioned over windows of seconds; on 1 s of ISO C it
reached the optimum of multiple shooting (13 states per interval as variables, exact Hessian)
to 3e-5 of the cost, 30 times faster. ``|x'|`` in (3) is smoothed to ``sqrt(x'^2 + eps^2)``
(``eps`` = :data:`ABS_SMOOTHING`) so that the problem is smooth; the replay in the engine
(exact ``|x'|``) measures what that costs. Long roads are solved in receding windows: each
window of ``window`` seconds is optimised with ``preview`` seconds more road ahead, and only its
first ``window`` seconds are kept (the iterations grow faster than the window: 1 s of ISO C
took 170 iterations, 2 s 250, 4 s 740). IPOPT stops at ``tol`` or at its acceptable level
(:data:`ACCEPTABLE`): on ISO C (seeds 0, 1; 2.5 s) the acceptable stop is within 2e-6 of the
cost at ``tol`` (163 and 228 iterations against 238 and 352), on the bump within 1.3e-5 (394
against 455); any other end (the iteration limit, a failed evaluation) is a
:class:`~semiactive.core.errors.SimulationError` with outcome ``SOLVER_FAILED`` and IPOPT's status,
and a Ctrl-C inside IPOPT (which CasADi catches) a ``KeyboardInterrupt``.

Checks (in every :func:`semiactive.studies.benchmark.run_benchmark` solve, where a failed check
makes
the bound a failure rather than a result, and in the tests): the bound's cost is below every
causal controller's, and every constant voltage's, on the same road; its voltage history
replayed in the engine reproduces its cost within 0.5 % (measured: 0.15 % at most, on 1 s of
ISO B; 0.02 % or better on the benchmark's default roads); halving the interval and the step
changes the cost by less than 1 % (the tests).

Starts: every window is solved from each of several initial guesses (``starts``: by default
0 V and ``v_max / 2``; the benchmark gives 0 V and the best causal law's voltage on the same
road) and keeps the lowest objective; a start IPOPT does not solve is logged and not used. On
the benchmark's ISO C seeds 0-2 and the bump the two starts end within 2e-4 of each other's
objective. The last window looks no further than the run: road beyond it is never scored, and
optimising for it cost up to 1.1 % of ``a_w`` (ISO C seed 2, 2 s).
"""

from __future__ import annotations

import contextlib
import io
import math
import signal
import sys
import threading
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from semiactive.analysis.metrics import (
    DRIVER_SEAT,
    ROTATION_FACTORS,
    WE,
    WK,
    SeatPoint,
    seat_acceleration,
    seat_displacement,
    seat_row,
    tyre_loads,
    we_weighted,
    wk_weighted,
)
from semiactive.control.controllers import Controller, controller_kernel
from semiactive.core.errors import (
    InputError,
    Outcome,
    SimulationError,
    check_nonnegative,
    check_positive,
)
from semiactive.core.layout import Layout
from semiactive.models.damper_formulas import lugre_force, z_relax_to
from semiactive.models.vehicles import GRAVITY

__all__ = [
    "ABS_SMOOTHING",
    "BoundResult",
    "VoltageSchedule",
    "WindowSolver",
    "bound_cost",
    "c_compiler",
    "jit_folder",
    "bound_horizon",
    "bound_state_layout",
    "check_replay_step",
    "optimal_preview",
    "optimal_preview_controller",
    "replay_error",
    "require_casadi",
    "voltage_per_interval",
    "scored_rotations",
    "we_state_space",
    "weighting_state_space",
    "wk_state_space",
]

ABS_SMOOTHING = 1e-3
"""``eps`` [m/s] of the smoothed ``|x'| = sqrt(x'^2 + eps^2)`` in the optimiser's model of (3)."""
MAX_ITERATIONS = 1500
"""IPOPT's iteration limit per start and window (a start that reaches it is not used; a window
whose every start reaches it is ``SOLVER_FAILED``). The largest count of a start that ended at a
solution on the benchmark's roads was 374; a start that runs to the limit costs its time and
gives nothing (the 2.5 V start on ISO C seed 0 ran to the former limit of 5000 in 20 of the
window's 28 s)."""
ACCEPTABLE = {"acceptable_tol": 1e-3, "acceptable_obj_change_tol": 1e-5, "acceptable_iter": 5}
"""IPOPT's "acceptable" stop: 5 iterations in a row with the NLP error below 1e-3 and the cost
changing by less than 1e-5 of itself. On rough roads many voltages sit at a bound and the
limited-memory Hessian then creeps towards ``tol`` for thousands of iterations: on 1.5 s of the
paper road the former stop (15 iterations, 1e-6) ended at 307 iterations (10 s) within 0.19 %
of the cost after 5000 iterations (162 s, still not at ``tol``). Against that former stop,
this one ends 1.3-2.5 times sooner per 2 s window of the benchmark's roads, with ``a_w`` at
most 0.042 % higher on ISO C seeds 0-2 and the bump and 0.056 % on seeds 3-4 (not used to
choose it); see ``benchmarks/bench_bound.py``."""
SECONDS_PER_ROAD_SECOND = 4.0
"""Typical wall time [s] of the bound per second of road on one core, with the default starts
and the model compiled to C: 3.6 s on 4.5 s of ISO C (seed 1, one start of one window running
into IPOPT's iteration limit) and 3.7 s on the bump, measured here; a rough road can take
several times more, and CasADi's virtual machine (no C compiler) three to eight times more
(``benchmarks/bench_bound.py``)."""
DEFAULT_WINDOW, DEFAULT_PREVIEW = 2.0, 0.5
"""[s] Each receding window of the bound keeps ``DEFAULT_WINDOW`` seconds of road and looks
``DEFAULT_PREVIEW`` seconds further ahead."""
DEFAULT_STARTS: dict[str, Any] = {"passive": 0.0, "half": "half"}
"""The bound's starts when none are given: 0 V (passive) and ``v_max / 2`` (``"half"``). The
benchmark adds the best causal law's voltage. Neither alone is always best: on 0.8 s of the
bump IPOPT's acceptable stop from 0 V ends at 0.7235 m/s^2, above passive's own 0.7195, and
from 2.5 V at 0.7161."""
ZERO_OBJECTIVE = "Zero_Objective"
"""The status of a window whose objective is 0 whatever the voltages (no road input over it and
the car at rest): its start is kept, IPOPT is not run."""
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", ZERO_OBJECTIVE, "Start_Kept")
"""IPOPT's statuses that are a solution (any other ends the bound with ``SOLVER_FAILED``), and
:data:`ZERO_OBJECTIVE`."""
DEFAULT_INTERVAL = 2e-3
"""[s] The control interval of the bound: the voltage is held over it (20 engine steps of
1e-4 s)."""


StateSpace = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""``(A, B, C, D)`` of a single-input, single-output linear filter."""


def weighting_state_space(par: Mapping[str, float]) -> StateSpace:
    """A state-space realisation ``(A, B, C, D)`` of the ISO 8041 analog weighting with the
    parameters ``par`` (:data:`~semiactive.analysis.metrics.WK`, :data:`~semiactive.analysis.
    metrics.WE`): the product of its second-order sections (band limits, acceleration-velocity
    transition, upward step where ``f5`` is finite), two states each."""
    from scipy.signal import tf2ss

    w = {k: 2.0 * math.pi * v for k, v in par.items() if k.startswith("f")}
    r2 = math.sqrt(2.0)
    sections = [  # (numerator, denominator) in s, highest power first
        ([1.0, 0.0, 0.0], [1.0, r2 * w["f1"], w["f1"] ** 2]),
        ([w["f2"] ** 2], [1.0, r2 * w["f2"], w["f2"] ** 2]),
        ([w["f4"] ** 2 / w["f3"], w["f4"] ** 2], [1.0, w["f4"] / par["Q4"], w["f4"] ** 2]),
    ]
    if math.isfinite(par["f5"]):
        sections.append(([1.0, w["f5"] / par["Q5"], w["f5"] ** 2],
                         [1.0, w["f6"] / par["Q6"], w["f6"] ** 2]))  # fmt: skip
    # cascade: x' = A x + B u, y = C x + D u, section by section
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.ones((1, 1))
    for num, den in sections:
        a, b, c, d = tf2ss(num, den)
        n0, n1 = A.shape[0], a.shape[0]
        A_new = np.zeros((n0 + n1, n0 + n1))
        A_new[:n0, :n0] = A
        A_new[n0:, :n0] = b @ C
        A_new[n0:, n0:] = a
        B = np.vstack([B, b @ D])
        C = np.hstack([d @ C, c])
        D = d @ D
        A = A_new
    return A, B, C, D


def wk_state_space() -> StateSpace:
    """A state-space realisation ``(A, B, C, D)`` of the ISO 2631-1 Wk weighting (eight states,
    the product of the four second-order sections of
    :func:`~semiactive.analysis.metrics.iso2631_wk`)."""
    return weighting_state_space(WK)


def we_state_space() -> StateSpace:
    """A state-space realisation ``(A, B, C, D)`` of the ISO 2631-1 We weighting (six states:
    :func:`~semiactive.analysis.metrics.iso2631_we`)."""
    return weighting_state_space(WE)


def scored_rotations(car, rotations: bool = True) -> tuple[tuple[int, float], ...]:
    """The body's rotations the bound scores besides the seat's vertical acceleration:
    ``(coordinate, axis factor [m/rad])`` of each of ``car``'s pitch and roll
    (:data:`~semiactive.analysis.metrics.ROTATION_FACTORS`); none with ``rotations=False``."""
    if not rotations:
        return ()
    return tuple((b, ROTATION_FACTORS[car.coordinates[b]]) for b in car.body_coordinates[1:])


@dataclass(frozen=True)
class BoundResult:
    """The optimal voltage history and what it costs.

    Attributes
    ----------
    v : ndarray, shape (intervals, dampers)
        Voltage [V] of each damper held over each control interval.
    interval : float
        Control interval [s].
    cost : float
        ``sqrt(J)`` [m/s^2] predicted by the optimiser's model (``a_w`` with ``wk=True, rho=0``).
    wk, rho : bool, float
        The objective (see the module docstring; and :attr:`mu`).
    solve_seconds : float
        Wall time of the solves [s].
    iterations : int
        IPOPT iterations, summed over the windows.
    windows : int
        Number of receding windows.
    statuses : tuple of str
        IPOPT's status of each window (one of :data:`SOLVED`), of its best start.
    starts : tuple of str
        The names of the starts every window was solved from.
    window_log : tuple of dict
        Per window: ``t0`` [s], and per start its ``start_objective`` (of the start as given),
        ``objective`` (IPOPT's; None where IPOPT failed), ``status`` (IPOPT's, or why it
        failed) and ``iterations``; ``best``: the candidate kept (a start's name, or
        ``"NAME (as given)"`` where a start itself was best).
    """

    v: np.ndarray
    interval: float
    cost: float
    wk: bool
    rho: float
    solve_seconds: float
    iterations: int
    windows: int
    statuses: tuple[str, ...] = ()
    starts: tuple[str, ...] = ()
    window_log: tuple[dict, ...] = ()
    dampers: tuple[str, ...] = ("",)
    """The names of the dampers (the columns of ``v``)."""
    rotations: bool = True
    """Whether the body's pitch and roll were scored (:func:`scored_rotations`)."""
    fixed: tuple[str, ...] = ()
    """The dampers whose voltages were given, not optimised."""
    mu: float = 0.0
    """The body-displacement weight [1/s^4] of the objective (see the module docstring)."""

    def controller(self) -> VoltageSchedule:
        """The controller that replays this voltage history in the engine."""
        return VoltageSchedule(tuple(float(x) for x in np.ravel(self.v)), self.interval,
                               self.dampers)  # fmt: skip


def bound_cost(result, *, wk: bool = True, rho: float = 0.0, t0: float = 0.0,
               t1: float = math.inf, seat: SeatPoint = DRIVER_SEAT,
               rotations: bool = True, mu: float = 0.0) -> float:  # fmt: skip
    """``sqrt(J)`` [m/s^2] of an engine run (the objective of the module docstring) over ``t0 <=
    t <= t1``, so that any controller is scored exactly as the bound is: the acceleration at
    ``seat`` (the quarter car's ``x2''``), Wk-weighted with ``wk``, with ``rotations`` the
    body's pitch and roll accelerations We-weighted times their axis factors, each weighted
    from rest at the start of the record; plus ``rho`` times the mean over the wheels of ``(g
    tyre load / static load)^2``, and ``mu`` [1/s^4] times the seat's displacement squared."""
    rho, mu = check_nonnegative("rho", rho), check_nonnegative("mu", mu)
    car = result.vehicle
    sig = result.signals
    dt = float(result.record_dt)
    a = seat_acceleration(car, sig, seat)
    density = (wk_weighted(a, dt) if wk else a) ** 2
    for b, factor in scored_rotations(car, rotations):
        alpha = sig[f"{car.coordinates[b]}_ddot"]
        density = density + (factor * (we_weighted(alpha, dt) if wk else alpha)) ** 2
    t = np.asarray(result.t)
    m = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    load = np.mean([(GRAVITY * x[m]) ** 2 for x in tyre_loads(car, sig)], axis=0)
    place = seat_displacement(car, sig, seat)[m] ** 2 if mu else 0.0
    return math.sqrt(float(np.mean(density[m] + rho * load + mu * place)))


def replay_error(replayed: float, model: float) -> float:
    """How far a bound's cost replayed in the engine is from the optimiser's own, ``replayed /
    model - 1``: 0 where both are 0 (no road input), inf where only the model's is, NaN where
    either is not finite (so that no tolerance passes it)."""
    if not (math.isfinite(replayed) and math.isfinite(model)):
        return math.nan
    if model > 0:
        return replayed / model - 1.0
    return 0.0 if replayed == 0 else math.inf


# -- the replay controller --------------------------------------------------------------------
@controller_kernel
def _schedule_kernel(k, t, dt, meas, p, s, v, rec):
    """p = [interval, v_0 of every damper, v_1 of every damper, ...]: the voltages of the
    interval that holds ``t_k``; the last ones are held after the end. Records ``v_plan`` per
    damper."""
    m = v.shape[0]
    n = (p.shape[0] - 1) // m
    i = int(math.floor(k * dt / p[0] + 1e-9))
    if i > n - 1:
        i = n - 1
    for j in range(m):
        v[j] = p[1 + i * m + j]
        rec[j] = v[j]


@dataclass(frozen=True)
class VoltageSchedule(Controller):
    """A voltage history known in advance, held over intervals of ``interval`` seconds (the
    replay of :func:`optimal_preview`; any open-loop test too).

    Parameters
    ----------
    values : tuple of float
        Voltages [V], one per interval and damper (interval by interval: every damper's
        voltage of the first interval, then of the second, ...); the last ones are held after
        the end.
    interval : float
        Interval [s]; a whole number of engine steps for an exact replay.
    dampers : tuple of str
        The names of the dampers driven (:attr:`~semiactive.models.vehicles.Vehicle.
        damper_names`; default the quarter car's single damper).
    """

    values: tuple[float, ...]
    interval: float
    dampers: tuple[str, ...] = ("",)
    name = "optimal-preview"
    kernel = staticmethod(_schedule_kernel)

    @property
    def record_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """``v_plan`` per damper (``v_plan_front``, ...; ``v_plan`` on the quarter car)."""
        return tuple(f"v_plan_{d}" if d else "v_plan" for d in self.dampers)

    @property
    def record_units(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("V",) * len(self.dampers)

    def __post_init__(self) -> None:
        check_positive("interval", self.interval)
        object.__setattr__(self, "dampers", tuple(self.dampers))
        vals = np.asarray(self.values, dtype=float)
        m = len(self.dampers)
        if (vals.ndim != 1 or vals.size == 0 or m == 0 or vals.size % m
                or not np.all(np.isfinite(vals)) or np.any(vals < 0)):  # fmt: skip
            raise InputError(f"a voltage schedule needs finite voltages >= 0 [V], a whole "
                             f"number per damper ({m} dampers)")  # fmt: skip

    def params(self) -> np.ndarray:
        return np.concatenate([[self.interval], np.asarray(self.values, dtype=float)])

    def check_vehicle(self, vehicle) -> None:
        if tuple(vehicle.damper_names) != self.dampers:
            raise InputError(f"this voltage schedule drives the dampers {self.dampers} and "
                             f"cannot drive the {vehicle.name} car's "
                             f"{tuple(vehicle.damper_names)}")  # fmt: skip

    def to_config(self) -> dict:
        return {"controller": self.name, "interval": self.interval,
                "n_values": len(self.values), "dampers": list(self.dampers)}  # fmt: skip


# -- the optimiser ----------------------------------------------------------------------------
def require_casadi():
    """The ``casadi`` module, or :class:`InputError` saying how to install it."""
    try:
        import casadi
    except ImportError:
        raise InputError(
            "the bound optimal-preview needs CasADi: pip install "
            "'semiactive[optimal]' (or leave optimal-preview out)"
        ) from None
    return casadi


def _interval_function(ca, car, dampers, h: float, substeps: int, wk: bool, rho: float,
                       seat: SeatPoint, rotations: bool, mu: float = 0.0):  # fmt: skip
    """CasADi function ``(x, v, d_half) -> (x_next, integral of the cost)`` of one control
    interval of ``car`` with its LuGre ``dampers``: ``substeps`` steps of ``h`` of the engine's
    split scheme; ``x`` as :func:`bound_state_layout`, ``v`` one voltage per damper,
    ``d_half`` every road input at the ``2 substeps + 1`` half steps (input by input)."""
    M, Cm, K, H, L = car.matrices()
    n, m, r = car.n_dof, car.n_dampers, L.shape[1]
    Minv = np.linalg.inv(M)
    A_q, A_u = ca.DM(-Minv @ K), ca.DM(-Minv @ Cm)
    B_f, B_d = ca.DM(-Minv @ H), ca.DM(-Minv @ L)
    Ht = ca.DM(H.T)
    row = ca.DM(seat_row(car, seat)).T
    road_names = [ri.name for ri in car.road_inputs()]
    A_w, B_w, C_w, D_w = (ca.DM(x) for x in wk_state_space())
    A_e, B_e, C_e, D_e = (ca.DM(x) for x in we_state_space())
    rots = scored_rotations(car, rotations)
    layout = bound_state_layout(car, wk, rotations)
    ne = A_e.shape[0]
    x = ca.SX.sym("x", layout.size)
    v = ca.SX.sym("v", m)
    dh = ca.SX.sym("d", r * (2 * substeps + 1))
    road = ca.reshape(dh, 2 * substeps + 1, r)  # column i: road input i at the half steps

    def absolute(xd):
        return ca.sqrt(xd * xd + ABS_SMOOTHING**2)

    def parts(y, z, d):
        """Rates of the car (and the Wk filter) with ``z`` frozen, and the cost density."""
        q, u = y[0:n], y[n : 2 * n]
        xd = ca.mtimes(Ht, u)
        f = ca.vertcat(*[lugre_force(p, z[j], xd[j], absolute(xd[j]), v[j])  # (2), (3)
                         for j, p in enumerate(dampers)])  # fmt: skip
        acc = ca.mtimes(A_u, u) + ca.mtimes(A_q, q) + ca.mtimes(B_f, f) + ca.mtimes(B_d, d)  # (1)
        a_seat = ca.mtimes(row, acc)
        rate = [u, acc]
        if wk:  # the weighting filters' states follow q, q' (z is not in y)
            xw = y[2 * n : 2 * n + A_w.shape[0]]
            rate.append(ca.mtimes(A_w, xw) + B_w * a_seat)
            a_out = ca.mtimes(C_w, xw) + D_w * a_seat
            density = a_out * a_out
            for i, (b, factor) in enumerate(rots):  # k We(rotation'')
                o = 2 * n + A_w.shape[0] + i * ne
                xe = y[o : o + ne]
                rate.append(ca.mtimes(A_e, xe) + B_e * acc[b])
                density = density + (factor * (ca.mtimes(C_e, xe) + D_e * acc[b])) ** 2
        else:
            density = a_seat * a_seat + sum((f * acc[b]) ** 2 for b, f in rots)
        # each wheel's dynamic tyre load over its static one, times g (an acceleration)
        now = {**dict(zip(car.coordinates, ca.vertsplit(q), strict=True)),
               **dict(zip(road_names, ca.vertsplit(d), strict=True))}  # fmt: skip
        loads = tyre_loads(car, now)
        load = sum((GRAVITY * x) ** 2 for x in loads) / len(loads)
        if mu:  # the seat's displacement, the row of its acceleration times q
            density = density + mu * ca.mtimes(row, q) ** 2
        return ca.vertcat(*rate), density + rho * load

    def relax(z, y):
        """The exact solution of (3) over half a step with each rod velocity of ``y`` held (the
        engine's ``z_relax``, with the smoothed ``|x'|``)."""
        xd = ca.mtimes(Ht, y[n : 2 * n])
        out = []
        for j, p in enumerate(dampers):
            ax = absolute(xd[j])
            out.append(z_relax_to(z[j], xd[j] / (p.a0 * ax), ca.exp(-p.a0 * ax * 0.5 * h)))
        return ca.vertcat(*out)

    # the engine's step: z half a step, the car by RK4 with z frozen, z the other half
    zs = layout.slice("z")
    y = ca.vertcat(x[: 2 * n], x[zs.stop :])
    z = x[zs]
    cost = 0.0
    for i in range(substeps):
        d0, dm, d1 = road[2 * i, :].T, road[2 * i + 1, :].T, road[2 * i + 2, :].T
        z = relax(z, y)
        k1, c1 = parts(y, z, d0)
        k2, c2 = parts(y + 0.5 * h * k1, z, dm)
        k3, c3 = parts(y + 0.5 * h * k2, z, dm)
        k4, c4 = parts(y + h * k3, z, d1)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        cost = cost + h / 6.0 * (c1 + 2 * c2 + 2 * c3 + c4)  # Simpson on the RK4 stages
        z = relax(z, y)
    y = ca.vertcat(y[: 2 * n], z, y[2 * n :])
    return ca.Function("interval", [x, v, dh], [y, cost]), layout.size


def bound_state_layout(car, wk: bool = True, rotations: bool = True) -> Layout:
    """The state of the bound's model of ``car``: ``q``, ``q'``, one LuGre ``z`` per damper
    and, with ``wk``, the eight states of the Wk filter (:func:`wk_state_space`) of the seat's
    acceleration, then six of a We filter (:func:`we_state_space`) per scored rotation
    (:func:`scored_rotations`: pitch, then roll)."""
    nw = wk_state_space()[0].shape[0] if wk else 0
    ne = we_state_space()[0].shape[0] if wk else 0
    return Layout(q=car.n_dof, q_dot=car.n_dof, z=car.n_dampers, wk=nw,
                  we=ne * len(scored_rotations(car, rotations)))  # fmt: skip


@contextlib.contextmanager
def _interrupt_watch():
    """Note a Ctrl-C that arrives inside a solve: CasADi catches the ``KeyboardInterrupt`` and
    ends the solve with ``NonIpopt_Exception_Thrown``, so the caller re-raises it (yields the
    list the handler appends to). Outside the main thread (where no signal arrives) a no-op."""
    seen: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum, frame):
        if previous == signal.SIG_IGN:
            return
        seen.append(signum)
        if callable(previous):
            previous(signum, frame)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)


class WindowSolver:
    """IPOPT on the windows of a bound, one NLP per window length: built once for ``N``
    intervals, with the window's initial state and road as its parameters, and reused for every
    window of that length, every start and every later bound of the same model in this process
    (the last :data:`SOLVERS_KEPT` are kept).

    With a C compiler (:func:`c_compiler`) CasADi generates C code of the cost and its gradient
    and compiles it (``-O2``, about 1 s per window length): 3.1 ms per cost and gradient of a
    2.5 s window of the quarter car against 37 ms in CasADi's virtual machine, the same numbers
    to the last bit here (no ``-march``, so no fused multiply-adds). The code is written to
    :func:`jit_folder`, and the solver built with that folder as the working directory for that
    second, since CasADi writes its C source there (so not from several threads at once). A
    compilation that fails is a warning, and that bound runs the virtual machine."""

    def __init__(self, ca, F, m: int, ipopt_options: dict, compile: bool) -> None:
        import hashlib

        self.ca, self.F, self.m, self.opts = ca, F, m, dict(ipopt_options)
        self.compiler = c_compiler() if compile else None
        self.model = hashlib.sha256(F.serialize().encode()).hexdigest()

    def solver(self, N: int, interrupted=()):
        """The NLP of ``N`` intervals: variables the voltages ``V`` (``m x N``), parameters
        ``[x0; vec(D)]`` (the initial state and the road, column ``k`` interval ``k``'s).
        ``interrupted``: the Ctrl-Cs seen while it was built (:func:`_interrupt_watch`), which
        make a failed build a ``KeyboardInterrupt``."""
        key = (self.model, self.m, repr(sorted(self.opts.items())), self.compiler, N)
        if key not in _SOLVERS:
            try:
                built = self._build(N)
            except (RuntimeError, OSError) as exc:
                if interrupted:
                    raise KeyboardInterrupt from None
                if self.compiler is None:
                    raise
                warnings.warn(f"optimal-preview: compiling the bound's model with "
                              f"{self.compiler} failed ({str(exc).splitlines()[-1][:160]}); "
                              "this bound runs CasADi's virtual machine, about 10 times "
                              "slower", RuntimeWarning, stacklevel=2)  # fmt: skip
                self.compiler = None
                return self.solver(N, interrupted)
            if len(_SOLVERS) >= SOLVERS_KEPT:
                del _SOLVERS[next(iter(_SOLVERS))]
            _SOLVERS[key] = built
        return _SOLVERS[key]

    def _build(self, N: int):
        ca = self.ca
        nx, nd = self.F.size1_in(0), self.F.size1_in(2)
        V = ca.MX.sym("V", self.m, N)
        P = ca.MX.sym("P", nx + nd * N)
        _, J = self.F.mapaccum(N)(P[:nx], V, ca.reshape(P[nx:], nd, N))
        opts: dict[str, Any] = {"print_time": False, "ipopt": self.opts}
        nlp = {"x": ca.vec(V), "p": P, "f": ca.sum2(J)}
        if self.compiler is None:
            return ca.nlpsol("bound", "ipopt", nlp, opts)
        folder = jit_folder()
        jit = {"compiler": self.compiler, "flags": ["-O2"], "directory": folder,
               "verbose": False, "cleanup": False}  # fmt: skip
        opts.update(jit=True, compiler="shell", jit_temp_suffix=True, jit_cleanup=False,
                    jit_options=jit)  # fmt: skip
        # CasADi writes the generated C source into the working directory (and a copy into
        # ``folder``): build the solver there, so that nothing is left where the user works
        with contextlib.chdir(folder):
            return ca.nlpsol("bound", "ipopt", nlp, opts)


SOLVERS_KEPT = 16
"""Window solvers kept per process (:class:`WindowSolver`)."""
_SOLVERS: dict[tuple, Any] = {}
JIT_KEEP_SECONDS = 86_400.0
"""Compiled bound models older than this are removed from :func:`jit_folder` by the next
process that compiles one (a loaded model no longer needs its file)."""


def jit_folder() -> str:
    """The folder of this user's compiled bound models, ``semiactive-bound-USER`` in the
    system's temporary folder, shared by the user's processes (every file name is unique), with
    the files older than :data:`JIT_KEEP_SECONDS` removed the first time a process uses it; so
    it holds what the user's bounds of the last day compiled (about 0.4 MB each)."""
    import getpass
    import tempfile
    from pathlib import Path

    folder = Path(tempfile.gettempdir()) / f"semiactive-bound-{getpass.getuser()}"
    if not _JIT_SWEPT:
        folder.mkdir(mode=0o700, exist_ok=True)
        for old in folder.iterdir():
            with contextlib.suppress(OSError):
                if time.time() - old.stat().st_mtime > JIT_KEEP_SECONDS:
                    old.unlink()
        _JIT_SWEPT.append(True)
    return str(folder)


_JIT_SWEPT: list = []


def c_compiler() -> str | None:
    """The C compiler CasADi can compile the bound's model with (``gcc``, ``cc`` or ``clang`` on
    the ``PATH``), or None."""
    import shutil

    for name in ("gcc", "cc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _solve_window(ca, nlp: WindowSolver, x0, d_half, box, v_guess, t0: float = 0.0,
                  interval: float = DEFAULT_INTERVAL):  # fmt: skip
    """One window by single shooting: the voltages of the intervals of ``d_half`` (shape (N,
    2 s + 1)) are the only variables, the cost is the model run forward from ``x0`` (its
    gradient by reverse-mode AD through the steps), the Hessian IPOPT's limited-memory
    approximation (``nlp``'s solver of N intervals). ``box`` is the voltages' ``(lower,
    upper)`` bounds and ``v_guess`` the start, each per interval and damper (shape (N, m);
    equal bounds fix a voltage). Returns the voltages (N, m), the iterations, IPOPT's status
    and the window's objective (the sum of the intervals' costs at the solution); a solve that
    ends without a solution is a :class:`SimulationError` (``SOLVER_FAILED``) naming the window
    (from ``t0`` [s], intervals of ``interval`` [s]) and IPOPT's status, a Ctrl-C a
    ``KeyboardInterrupt``."""
    N = d_half.shape[0]
    lo, hi = box
    m = lo.shape[1]
    if not np.any(d_half) and not np.any(x0):  # no road input and the car at rest: 0 for any v
        return np.clip(np.asarray(v_guess, dtype=float), lo, hi), 0, ZERO_OBJECTIVE, 0.0
    said = io.StringIO()  # CasADi's messages (through Python's streams)
    with _interrupt_watch() as interrupted:  # from the problem's construction on
        solver = nlp.solver(N, interrupted)
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            sol = solver(x0=np.asarray(v_guess, dtype=float).ravel(), lbx=lo.ravel(),
                         ubx=hi.ravel(), p=np.concatenate([x0, d_half.ravel()]))  # fmt: skip
    if interrupted:  # (CasADi's "KeyboardInterruptException" warning is not repeated)
        raise KeyboardInterrupt
    sys.stderr.write(said.getvalue())
    stats = solver.stats()
    status = str(stats["return_status"])
    if not stats["success"] or status not in SOLVED:
        t1 = t0 + N * interval
        raise SimulationError(
            Outcome.SOLVER_FAILED,
            f"optimal-preview: IPOPT stopped with {status} after {stats['iter_count']} "
            f"iterations on the window {t0:g}-{t1:g} s of the road",
            t=t0,
        )
    v = np.clip(np.asarray(sol["x"], dtype=float).reshape(N, m), lo, hi)  # (bound_push)
    return v, int(stats["iter_count"]), status, float(sol["f"])


def optimal_preview(road, duration: float, *, vehicle=None, damper=None, wk: bool = True,
                    rho: float = 0.0, mu: float = 0.0, interval: float = DEFAULT_INTERVAL,
                    substeps: int = 2,
                    window: float = DEFAULT_WINDOW, preview: float = DEFAULT_PREVIEW,
                    tol: float = 1e-6, starts: Mapping[str, Any] | None = None,
                    seat: SeatPoint = DRIVER_SEAT, rotations: bool = True,
                    tracks: str = "independent", fixed: Mapping[str, Any] | None = None,
                    progress=None, compile: bool = True) -> BoundResult:  # fmt: skip
    """The optimal voltage history on ``road`` over ``[0, duration]`` (see the module
    docstring), from rest.

    Parameters
    ----------
    road : Road or sequence of Road
        Known in advance (``profile(t)`` [m]); as :func:`~semiactive.sim.engine.simulate`
        takes it (with ``tracks``), every wheel's road is known.
    duration : float
        [s], > 0.
    vehicle, damper
        Any linear vehicle and its modified LuGre damper(s) without coil lag, one model or one
        per damper (defaults as :func:`~semiactive.sim.engine.simulate`).
    wk : bool
        Weight the seat's acceleration by ISO 2631-1 Wk.
    rho : float
        Road-holding weight, >= 0.
    mu : float
        Body-displacement weight [1/s^4], >= 0: the seat's displacement squared times ``mu``
        is added to the cost density (an acceleration squared).
    interval : float
        Control interval [s] (voltage held over it).
    substeps : int
        Steps per interval (default: a 1 ms step; halving it changes the cost by less than
        1 %, see the tests; the engine's stable limit with this damper is about 4 ms).
    window, preview : float
        Receding windows [s]: each optimises ``window + preview`` seconds and keeps ``window``;
        the last one looks no further than ``duration`` (what lies beyond is never scored).
    tol : float
        IPOPT's tolerance.
    starts : mapping of str to float or array, optional
        IPOPT's initial guesses, by name: a constant voltage [V], ``"half"`` (``v_max / 2``),
        a voltage per interval of the whole run (every damper the same) or per interval and
        damper (shape (intervals, dampers); e.g. a causal law's, averaged over each interval,
        :func:`voltage_per_interval`). Every window is solved from each and keeps the lowest
        objective; a start that IPOPT does not solve is reported in
        :attr:`BoundResult.window_log` and not used (default :data:`DEFAULT_STARTS`: 0 V,
        passive, and ``v_max / 2``).
    seat : SeatPoint
        Where the acceleration is scored on a half or full car (default the driver's seat;
        the quarter car has only its body).
    rotations : bool
        Score the body's pitch and roll too (see the module docstring): the objective is then
        the point vibration total value ``a_v`` at the seat. Without them the bound can buy
        seat comfort with pitch (on 2 s of ISO C, seed 7, the half car's seat ``a_w`` 26 %
        below passive's with 2.6 times its pitch ``a_w``).
    tracks : {"independent", "identical"}
        As :func:`~semiactive.sim.engine.simulate`, for a car on two tracks given one road.
    fixed : mapping of str to float or array, optional
        Dampers whose voltage is given, not optimised, by name
        (:attr:`~semiactive.models.vehicles.Vehicle.damper_names`): a voltage [V] or one per
        interval. E.g. the front dampers at a causal law's voltages, to bound what the rear
        dampers alone can add.
    progress : callable, optional
        ``progress(seconds_done, duration)`` after each window.
    compile : bool
        Compile the model's cost and gradient to C with the machine's C compiler
        (:class:`WindowSolver`; the same numbers, about 10 times faster); without a compiler
        the bound runs CasADi's virtual machine, with a warning. False: the virtual machine.

    Raises
    ------
    InputError
        Bad input, or CasADi missing.
    SimulationError
        IPOPT failed on a window (its return status).
    """
    from semiactive.models.dampers import ModifiedLuGre, vehicle_dampers
    from semiactive.models.roads import road_inputs_at, vehicle_roads
    from semiactive.models.vehicles import QuarterCar, Vehicle

    ca = require_casadi()
    car = QuarterCar() if vehicle is None else vehicle
    if not isinstance(car, Vehicle):
        raise InputError(f"optimal-preview: vehicle must be a Vehicle, got {car!r}"[:200])
    dampers = vehicle_dampers(car, damper)
    if not all(isinstance(d, ModifiedLuGre) and d.coil_tau == 0 for d in dampers):
        raise InputError("optimal-preview needs the modified LuGre damper without coil lag")
    duration = check_positive("duration", duration)
    interval = check_positive("interval", interval)
    rho = check_nonnegative("rho", rho)
    mu = check_nonnegative("mu", mu)
    window, preview = check_positive("window", window), check_nonnegative("preview", preview)
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps must be a whole number >= 1, got {substeps}")
    substeps = int(substeps)
    h = interval / substeps
    n_total = math.ceil(duration / interval - 1e-9)
    v_max = np.array([d.v_max for d in dampers])
    box = _voltage_box(car, fixed, n_total, v_max)
    guesses = {name: np.clip(g, *box) for name, g in
               _start_guesses(starts, n_total, v_max).items()}  # fmt: skip
    roads = vehicle_roads(road, car, tracks)
    # a Ctrl-C while CasADi runs C++ code (building the problem, simulating between windows)
    # is noted and re-raised: CasADi would otherwise swallow it and the run go on
    with _interrupt_watch() as interrupted:
        F, nx = _interval_function(ca, car, dampers, h, substeps, wk, rho, seat, rotations, mu)
        n_win = max(1, round(window / interval))
        n_prev = round(preview / interval)
        # every road input at every half step of the scored horizon (no preview past its
        # end), then per interval: its 2 substeps + 1 half steps, input by input
        half = 2 * substeps
        d_all = road_inputs_at(car, roads, np.arange(half * n_total + 1) * (0.5 * h))
        idx = np.arange(n_total)[:, None] * half + np.arange(half + 1)
        d_int = d_all[:, idx].transpose(1, 0, 2).reshape(n_total, -1)
        opts = {"tol": tol, "print_level": 0, "sb": "yes", "max_iter": MAX_ITERATIONS,
                "hessian_approximation": "limited-memory", **ACCEPTABLE}  # fmt: skip
        nlp = WindowSolver(ca, F, car.n_dampers, opts, compile)
        if compile and nlp.compiler is None:
            warnings.warn("optimal-preview: no C compiler (gcc, cc, clang) on the PATH, so the "
                          "bound's model runs in CasADi's virtual machine, about 10 times "
                          "slower; install gcc to compile it", RuntimeWarning,
                          stacklevel=2)  # fmt: skip
        x0 = np.zeros(nx)
        v_all = np.empty((n_total, car.n_dampers))
        statuses: list[str] = []
        log: list[dict] = []
        iters = 0
        n_windows = 0
        start = time.perf_counter()
        k = 0
        while k < n_total:
            n_keep = min(n_win, n_total - k)
            n_here = min(n_keep + n_prev, n_total - k)
            d_half = d_int[k : k + n_here]
            v, it, status, entry = _best_start(ca, F, nlp, x0, d_half, box, guesses, k,
                                               interval)  # fmt: skip
            statuses.append(status)
            log.append(entry)
            v_all[k : k + n_keep] = v[:n_keep]
            # the state at the end of the kept part, from the kept voltages (not the preview's)
            sim = F.mapaccum(n_keep)
            xk, _ = sim(ca.DM(x0), ca.DM(v[:n_keep]).T, ca.DM(d_half[:n_keep].T))
            x0 = np.asarray(xk)[:, -1].copy()
            iters += it
            n_windows += 1
            k += n_keep
            if progress is not None:
                progress(min(k * interval, duration), duration)
        # the cost of the whole history in the optimiser's model
        sim = F.mapaccum(n_total)
        _, J = sim(ca.DM(np.zeros(nx)), ca.DM(v_all).T, ca.DM(d_int.T))
        cost = math.sqrt(float(np.sum(np.asarray(J))) / (n_total * interval))
    if interrupted:
        raise KeyboardInterrupt
    return BoundResult(v_all, interval, cost, wk, rho, time.perf_counter() - start, iters,
                       n_windows, tuple(statuses), tuple(guesses), tuple(log),
                       tuple(car.damper_names), rotations, tuple(fixed or ()), mu)  # fmt: skip


def voltage_per_interval(t: np.ndarray, v: np.ndarray, duration: float,
                         interval: float = DEFAULT_INTERVAL) -> np.ndarray:  # fmt: skip
    """A voltage history (``v`` [V] acting from each time ``t`` [s] on, e.g. a run's record
    without its last sample; shape (samples,) or (samples, dampers)) averaged over each of the
    bound's intervals of ``[0, duration]`` (the last one cut at ``duration``): a start for
    :func:`optimal_preview`, shape (intervals,) or (intervals, dampers)."""
    n = math.ceil(duration / interval - 1e-9)
    which = np.minimum((np.asarray(t, dtype=float) / interval + 1e-9).astype(int), n - 1)
    counts = np.bincount(which, minlength=n)
    if np.any(counts == 0):
        raise InputError("voltage_per_interval: an interval holds no sample (record every step)")
    v = np.asarray(v, dtype=float)
    cols = v.reshape(v.shape[0], -1).T
    out = np.stack([np.bincount(which, weights=c, minlength=n) / counts for c in cols], axis=1)
    return out.reshape((n, *v.shape[1:]))


def _voltage_box(car, fixed: Mapping[str, Any] | None, n: int,
                 v_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The voltages' lower and upper bounds per interval and damper (shape (n, dampers)):
    ``[0, v_max]``, both equal to the given voltage for the ``fixed`` dampers; a damper that
    the car lacks or a voltage outside ``[0, v_max]`` is an :class:`InputError`."""
    lo, hi = np.zeros((n, v_max.shape[0])), np.tile(v_max, (n, 1))
    for name, value in (fixed or {}).items():
        if name not in car.damper_names:
            raise InputError(f"optimal-preview: fixed damper {name!r} is not one of the "
                             f"{car.name} car's {tuple(car.damper_names)}")  # fmt: skip
        j = car.damper_names.index(name)
        x = np.asarray(value, dtype=float)
        x = np.full(n, float(x)) if x.ndim == 0 else x
        if x.shape != (n,) or not np.all((x >= 0) & (x <= v_max[j])):
            raise InputError(f"optimal-preview: fixed damper {name!r} needs a voltage or {n} "
                             f"voltages in [0, {v_max[j]:g}] V, got shape {x.shape}")  # fmt: skip
        lo[:, j] = hi[:, j] = x
    return lo, hi


def _start_guesses(starts: Mapping[str, Any] | None, n: int,
                   v_max: np.ndarray) -> dict[str, np.ndarray]:  # fmt: skip
    """Each start as ``n`` voltages per damper (shape (n, dampers), each in ``[0, v_max]``), or
    :class:`InputError`: none given, a value that is neither a number, ``"half"``, ``n``
    finite numbers nor ``n`` per damper."""
    starts = DEFAULT_STARTS if starts is None else starts
    if not starts:
        raise InputError("optimal-preview: give at least one start")
    m = v_max.shape[0]
    out = {}
    for name, value in starts.items():
        if isinstance(value, str) and value != "half":
            raise InputError(f"optimal-preview: start {name!r} must be a voltage, 'half' or "
                             f"{n} voltages, got {value!r}")  # fmt: skip
        x = np.asarray(v_max / 2 if isinstance(value, str) else value, dtype=float)
        given = x.shape
        if x.ndim == 0 or x.shape == (m,) and isinstance(value, str):
            x = np.broadcast_to(x, (n, m))
        elif x.shape == (n,):
            x = np.repeat(x[:, None], m, axis=1)
        if x.shape != (n, m) or not np.all(np.isfinite(x)):
            raise InputError(f"optimal-preview: start {name!r} must be a voltage, {n} finite "
                             f"voltages (one per interval) or {n} x {m} (per interval and "
                             f"damper), got shape {given}")  # fmt: skip
        out[str(name)] = np.clip(x, 0.0, v_max)
    return out


def _best_start(ca, F, nlp: WindowSolver, x0, d_half, box, guesses: dict[str, np.ndarray],
                k: int, interval: float):  # fmt: skip
    """One window solved from every start (its intervals ``k ..`` of each guess): the best
    voltages, the iterations of every solve, the best one's status, and the window's log entry
    (each start's objective as given and after IPOPT, or its failure). The candidates are
    IPOPT's solutions and the starts themselves (feasible histories too: IPOPT's acceptable
    stop can end above its start, e.g. from 0 V on 0.8 s of the bump); a start IPOPT does not
    solve is not used as a solution; every one failing is a :class:`SimulationError`."""
    n = d_half.shape[0]
    here = (box[0][k : k + n], box[1][k : k + n])
    entry: dict = {"t0": k * interval, "objective": {}, "status": {}, "iterations": {},
                   "start_objective": {}}  # fmt: skip
    best = None
    iters, first_error = 0, None
    window = F.mapaccum(n)
    for name, guess in guesses.items():
        g = guess[k : k + n].copy()
        _, J0 = window(ca.DM(x0), ca.DM(g).T, ca.DM(d_half.T))
        f0 = float(np.sum(np.asarray(J0)))  # the start itself: a feasible history too
        entry["start_objective"][name] = f0
        if best is None or f0 < best[3]:
            best = (g, "Start_Kept", f"{name} (as given)", f0)
        try:
            v, it, status, f = _solve_window(ca, nlp, x0, d_half, here, g, k * interval,
                                             interval)  # fmt: skip
        except SimulationError as exc:
            entry["objective"][name], entry["status"][name] = None, str(exc)
            first_error = first_error or exc
            continue
        iters += it
        entry["objective"][name], entry["status"][name] = f, status
        entry["iterations"][name] = it
        if best is None or f < best[3]:
            best = (v, status, name, f)
    if not entry["iterations"]:  # IPOPT solved no start
        assert first_error is not None
        raise SimulationError(first_error.outcome, f"{first_error} from every start "
                              f"({', '.join(guesses)}); the bound has no result",
                              t=first_error.t)  # fmt: skip
    assert best is not None
    entry["best"] = best[2]
    return best[0], iters, best[1], entry


def bound_horizon(duration: float, window: float = DEFAULT_WINDOW,
                  preview: float = DEFAULT_PREVIEW,
                  starts: int = len(DEFAULT_STARTS)) -> float:  # fmt: skip
    """Seconds of road the windows of :func:`optimal_preview` solve over for ``duration`` [s]
    (each window ``window`` seconds kept plus ``preview`` seconds ahead, the last one none past
    the end), summed over its ``starts``: what its time grows with (4 s for 2 s and two
    starts; 9 s for 4 s)."""
    windows = max(1, math.ceil(duration / window - 1e-9))
    return starts * (duration + (windows - 1) * preview)


def check_replay_step(interval: float, dt: float) -> None:
    """Raise :class:`InputError` unless the control interval [s] is a whole number of engine
    steps ``dt`` [s] (else the engine would replay another voltage history than the one
    optimised)."""
    steps = interval / dt
    if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-6:
        raise InputError(f"optimal-preview holds its voltage over {interval:g} s, which is not a "
                         f"whole number of engine steps dt = {dt:g} s (choose dt = {interval:g} "
                         "s / N)")  # fmt: skip


def optimal_preview_controller(setup) -> Controller:
    """Registry builder of ``optimal-preview``: needs the options ``road`` and ``duration``
    [s] (it is offline: it knows the whole road), and takes ``wk``, ``rho``, ``mu``, ``interval``,
    ``substeps``, ``window``, ``preview``, ``starts``, ``seat``, ``rotations``, ``tracks``
    (as the run's), ``fixed``, ``progress`` (see :func:`optimal_preview`)."""
    opts = dict(setup.options)
    if opts.get("road") is None or opts.get("duration") is None:
        raise InputError("optimal-preview is an offline bound that knows the whole road: it is "
                         "built for a road and a duration (semiactive benchmark, or simulate "
                         "with --road and --duration)")  # fmt: skip
    keys = (
        "wk",
        "rho",
        "mu",
        "interval",
        "substeps",
        "window",
        "preview",
        "starts",
        "seat",
        "rotations",
        "tracks",
        "fixed",
        "progress",
    )
    check_replay_step(float(opts.get("interval", DEFAULT_INTERVAL)), setup.dt)
    bound = optimal_preview(
        opts["road"],
        opts["duration"],
        vehicle=setup.vehicle,
        damper=setup.damper,
        **{k: opts[k] for k in keys if k in opts},
    )
    return bound.controller()
