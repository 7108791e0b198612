"""The bound: offline optimal control of the semi-active quarter car with full knowledge of the
road (the "optimal predictive control" of Savaresi et al., 2010, against which skyhook and ADD
are measured), the reference for the best semi-active comfort. It is an empirical bound: IPOPT
finds a local optimum of a discretised problem (a 2 ms hold, receding windows), so it is a
feasible voltage history that is checked, road by road, to lie below every causal controller
compared with it, not a proof that none can do better.

The problem, over a road ``d(t)`` known in advance on ``[0, T]``:

.. math::

    \\min_{0 \\le v(t) \\le v_{max}} \\; J = \\frac{1}{T} \\int_0^T \\Big( a(t)^2
        + \\rho \\, \\big(g \\, \\tfrac{k_1 (x_1 - d)}{(m_1 + m_2) g}\\big)^2 \\Big) dt

subject to the quarter car (1) and the modified LuGre damper (2)-(3), where ``a`` is the body
acceleration ``x2''``, Wk-weighted (ISO 2631-1, :func:`~semiactive.analysis.metrics.iso2631_wk`)
when
``wk=True``; ``rho`` weighs road holding (the dynamic tyre load over the static load, times
``g`` so that both terms are accelerations). With ``wk=True, rho=0`` (the default)
``sqrt(J)`` is the ISO ``a_w`` of the run, so the bound is directly the best ``a_w`` any
semi-active law can reach; with ``wk=False`` it is the literal ``integral of x2''^2``.

Transcription (CasADi, IPOPT): a direct method by single shooting. The voltage is held over
control intervals of ``interval`` seconds (a whole number of engine steps, so the engine can
replay it); each interval is integrated by ``substeps`` steps of the engine's scheme (Strang
splitting: ``z`` half a step by the exact solution of (3) with the rod velocity held, the car
and the Wk filter a full step by classical RK4 with ``z`` frozen, ``z`` the other half step),
with the road sampled at the half steps as the engine does, so the model is stable for any
rod velocity. The state is ``[x1, x2, x1', x2',
z]`` and, with ``wk=True``, the eight states of the Wk filter driven by ``x2''``. The voltages
are the only variables; the cost and its gradient (reverse-mode AD) come from the model run
forward, and IPOPT works with a limited-memory Hessian inside the box ``[0, v_max]``. The car is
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
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from semiactive.control.controllers import Controller, controller_kernel, require_quarter_car
from semiactive.core.errors import (
    InputError,
    Outcome,
    SimulationError,
    check_nonnegative,
    check_positive,
)
from semiactive.models.damper_formulas import lugre_force, z_relax_to

__all__ = [
    "ABS_SMOOTHING",
    "BoundResult",
    "VoltageSchedule",
    "bound_cost",
    "bound_horizon",
    "check_replay_step",
    "optimal_preview",
    "optimal_preview_controller",
    "require_casadi",
    "voltage_per_interval",
    "wk_state_space",
]

ABS_SMOOTHING = 1e-3
"""``eps`` [m/s] of the smoothed ``|x'| = sqrt(x'^2 + eps^2)`` in the optimiser's model of (3)."""
MAX_ITERATIONS = 5000
"""IPOPT's iteration limit per window (a window that reaches it is ``SOLVER_FAILED``)."""
ACCEPTABLE = {"acceptable_tol": 1e-3, "acceptable_obj_change_tol": 1e-6, "acceptable_iter": 15}
"""IPOPT's "acceptable" stop: 15 iterations in a row with the NLP error below 1e-3 and the
cost changing by less than 1e-6 of itself. On rough roads many voltages sit at a bound and the
limited-memory Hessian then creeps towards ``tol`` for thousands of iterations: on 1.5 s of the
paper road it stops at 307 iterations (10 s) within 0.19 % of the cost after 5000 iterations
(162 s, still not at ``tol``); see the module docstring for the other roads."""
SECONDS_PER_ROAD_SECOND = 15.0
"""Typical wall time [s] of the bound per second of road on one core: 8-13 s on ISO C (2.5 s
windows, seeds 0 and 1), 17-22 s on ISO C and the paper road while other jobs shared the two
cores of the machine it was measured on; a bump or a rough road can take several times more."""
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


def wk_state_space() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A state-space realisation ``(A, B, C, D)`` of the ISO 2631-1 Wk weighting (eight states,
    the product of the four second-order sections of
    :func:`~semiactive.analysis.metrics.iso2631_wk`)."""
    from scipy.signal import tf2ss

    from semiactive.analysis.metrics import WK

    w = {k: 2.0 * math.pi * v for k, v in WK.items() if k.startswith("f")}
    r2 = math.sqrt(2.0)
    sections = [  # (numerator, denominator) in s, highest power first
        ([1.0, 0.0, 0.0], [1.0, r2 * w["f1"], w["f1"] ** 2]),
        ([w["f2"] ** 2], [1.0, r2 * w["f2"], w["f2"] ** 2]),
        ([w["f4"] ** 2 / w["f3"], w["f4"] ** 2], [1.0, w["f4"] / WK["Q4"], w["f4"] ** 2]),
        ([1.0, w["f5"] / WK["Q5"], w["f5"] ** 2], [1.0, w["f6"] / WK["Q6"], w["f6"] ** 2]),
    ]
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


@dataclass(frozen=True)
class BoundResult:
    """The optimal voltage history and what it costs.

    Attributes
    ----------
    v : ndarray
        Voltage [V] held over each control interval.
    interval : float
        Control interval [s].
    cost : float
        ``sqrt(J)`` [m/s^2] predicted by the optimiser's model (``a_w`` with ``wk=True, rho=0``).
    wk, rho : bool, float
        The objective (see the module docstring).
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

    def controller(self) -> VoltageSchedule:
        """The controller that replays this voltage history in the engine."""
        return VoltageSchedule(tuple(float(x) for x in self.v), self.interval)


def bound_cost(result, *, wk: bool = True, rho: float = 0.0, t0: float = 0.0,
               t1: float = math.inf) -> float:  # fmt: skip
    """``sqrt(J)`` [m/s^2] of an engine run (the objective of the module docstring) over ``t0 <=
    t <= t1``, so that any controller is scored exactly as the bound is. The Wk filter starts at
    rest at the start of the record."""
    from semiactive.analysis.metrics import wk_weighted

    car = result.vehicle
    sig = result.signals
    a = np.asarray(sig["x2_ddot"], dtype=float)
    if wk:
        a = wk_weighted(a, float(result.record_dt))
    t = np.asarray(result.t)
    m = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    load = car.k1 * (sig["x1"][m] - sig["d"][m]) / (car.m1 + car.m2)
    return math.sqrt(float(np.mean(a[m] ** 2 + rho * load**2)))


# -- the replay controller --------------------------------------------------------------------
@controller_kernel
def _schedule_kernel(k, t, dt, meas, p, s, v, rec):
    """p = [interval, v_0, v_1, ...]: the value of the interval that holds ``t_k``; the last
    value is held after the end. Records ``v_plan``."""
    n = p.shape[0] - 1
    i = int(math.floor(k * dt / p[0] + 1e-9))
    if i > n - 1:
        i = n - 1
    v[0] = p[1 + i]
    rec[0] = p[1 + i]


@dataclass(frozen=True)
class VoltageSchedule(Controller):
    """A voltage history known in advance, held over intervals of ``interval`` seconds (the
    replay of :func:`optimal_preview`; any open-loop test too).

    Parameters
    ----------
    values : tuple of float
        Voltages [V], one per interval; the last is held after the end.
    interval : float
        Interval [s]; a whole number of engine steps for an exact replay.
    """

    values: tuple[float, ...]
    interval: float
    name = "optimal-preview"
    kernel = staticmethod(_schedule_kernel)
    record_names = ("v_plan",)
    record_units = ("V",)

    def __post_init__(self) -> None:
        check_positive("interval", self.interval)
        vals = np.asarray(self.values, dtype=float)
        if vals.ndim != 1 or vals.size == 0 or not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise InputError("a voltage schedule needs finite voltages >= 0 [V]")

    def params(self) -> np.ndarray:
        return np.concatenate([[self.interval], np.asarray(self.values, dtype=float)])

    def check_vehicle(self, vehicle) -> None:
        require_quarter_car(self, vehicle)

    def to_config(self) -> dict:
        return {"controller": self.name, "interval": self.interval, "n_values": len(self.values)}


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


def _interval_function(ca, car, damper, h: float, substeps: int, wk: bool, rho: float):
    """CasADi function ``(x, v, d_half) -> (x_next, integral of the cost)`` of one control
    interval: ``substeps`` steps of ``h`` of the engine's split scheme, ``d_half`` the road at
    the ``2 substeps + 1`` half steps."""
    M, Cm, K, H, L = car.matrices()
    Minv = np.linalg.inv(M)
    p = damper
    A_w, B_w, C_w, D_w = wk_state_space()
    nw = A_w.shape[0] if wk else 0
    nx = 5 + nw
    x = ca.SX.sym("x", nx)
    v = ca.SX.sym("v")
    dh = ca.SX.sym("d", 2 * substeps + 1)

    def absolute(xd):
        return ca.sqrt(xd * xd + ABS_SMOOTHING**2)

    def parts(y, z, d):
        """Rates of the car (and the Wk filter) with ``z`` frozen, and the cost density."""
        q = y[0:2]
        u = y[2:4]
        xd = u[1] - u[0]
        f = lugre_force(p, z, xd, absolute(xd), v)  # (2) with (3), the smoothed |x'|
        acc = ca.mtimes(ca.DM(-Minv @ Cm), u) + ca.mtimes(ca.DM(-Minv @ K), q)
        acc = acc + ca.DM(-Minv @ H)[:, 0] * f + ca.DM(-Minv @ L)[:, 0] * d  # (1)
        a2 = acc[1]
        rate = [u, acc]
        if wk:
            xw = y[4:]
            rate.append(ca.mtimes(ca.DM(A_w), xw) + ca.DM(B_w)[:, 0] * a2)
            a_out = ca.mtimes(ca.DM(C_w), xw)[0] + float(D_w[0, 0]) * a2
        else:
            a_out = a2
        load = car.k1 * (q[0] - d) / (car.m1 + car.m2)
        return ca.vertcat(*rate), a_out * a_out + rho * load * load

    def relax(z, y, tau):
        """The exact solution of (3) over ``tau`` with the rod velocity of ``y`` held (the
        engine's ``z_relax``, with the smoothed ``|x'|``)."""
        xd = y[3] - y[2]
        ax = absolute(xd)
        return z_relax_to(z, xd / (p.a0 * ax), ca.exp(-p.a0 * ax * tau))

    # the engine's step: z half a step, the car by RK4 with z frozen, z the other half
    y = ca.vertcat(x[0:4], x[5:])
    z = x[4]
    cost = 0.0
    for i in range(substeps):
        d0, dm, d1 = dh[2 * i], dh[2 * i + 1], dh[2 * i + 2]
        z = relax(z, y, 0.5 * h)
        k1, c1 = parts(y, z, d0)
        k2, c2 = parts(y + 0.5 * h * k1, z, dm)
        k3, c3 = parts(y + 0.5 * h * k2, z, dm)
        k4, c4 = parts(y + h * k3, z, d1)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        cost = cost + h / 6.0 * (c1 + 2 * c2 + 2 * c3 + c4)  # Simpson on the RK4 stages
        z = relax(z, y, 0.5 * h)
    y = ca.vertcat(y[0:4], z, y[4:])
    return ca.Function("interval", [x, v, dh], [y, cost]), nx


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


def _solve_window(ca, F, x0, d_half, v_max, v_guess, ipopt_options, t0: float = 0.0,
                  interval: float = DEFAULT_INTERVAL):  # fmt: skip
    """One window by single shooting: the voltages of the intervals of ``d_half`` (shape (N,
    2 s + 1)) are the only variables, the cost is the model run forward from ``x0`` (its
    gradient by reverse-mode AD through the steps), the Hessian IPOPT's limited-memory
    approximation. Returns the voltages, the iterations, IPOPT's status and the window's
    objective (the sum of the intervals' costs at the solution); a solve that ends
    without a solution is a :class:`SimulationError` (``SOLVER_FAILED``) naming the window
    (from ``t0`` [s], intervals of ``interval`` [s]) and IPOPT's status, a Ctrl-C a
    ``KeyboardInterrupt``."""
    N = d_half.shape[0]
    said = io.StringIO()  # CasADi's messages (through Python's streams)
    with _interrupt_watch() as interrupted:  # from the problem's construction on
        V = ca.MX.sym("V", 1, N)
        _, J = F.mapaccum(N)(ca.DM(x0), V, ca.DM(d_half.T))
        if ca.sum2(J).nnz() == 0:  # no road input and the car at rest: 0 for any voltage
            return np.clip(np.asarray(v_guess, dtype=float), 0.0, v_max), 0, ZERO_OBJECTIVE, 0.0
        solver = ca.nlpsol("bound", "ipopt", {"x": V.T, "f": ca.sum2(J)},
                           {"print_time": False, "ipopt": ipopt_options})  # fmt: skip
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            sol = solver(x0=v_guess, lbx=0.0, ubx=v_max)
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
    v = np.clip(np.asarray(sol["x"], dtype=float).ravel(), 0.0, v_max)  # (bound_push slack)
    return v, int(stats["iter_count"]), status, float(sol["f"])


def optimal_preview(road, duration: float, *, vehicle=None, damper=None, wk: bool = True,
                    rho: float = 0.0, interval: float = DEFAULT_INTERVAL, substeps: int = 2,
                    window: float = DEFAULT_WINDOW, preview: float = DEFAULT_PREVIEW,
                    tol: float = 1e-6, starts: Mapping[str, Any] | None = None,
                    progress=None) -> BoundResult:  # fmt: skip
    """The optimal voltage history on ``road`` over ``[0, duration]`` (see the module
    docstring), from rest.

    Parameters
    ----------
    road : Road
        Known in advance (``profile(t)`` [m]).
    duration : float
        [s], > 0.
    vehicle, damper
        The quarter car and its damper (defaults as :func:`~semiactive.sim.engine.simulate`).
    wk : bool
        Weight the body acceleration by ISO 2631-1 Wk.
    rho : float
        Road-holding weight, >= 0.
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
        IPOPT's initial guesses, by name: a constant voltage [V] or a voltage per interval of
        the whole run (e.g. a causal law's, averaged over each interval). Every window is
        solved from each and keeps the lowest objective; a start that IPOPT does not solve is
        reported in :attr:`BoundResult.window_log` and not used (default
        :data:`DEFAULT_STARTS`: 0 V, passive, and ``v_max / 2``).
    progress : callable, optional
        ``progress(seconds_done, duration)`` after each window.

    Raises
    ------
    InputError
        Bad input, or CasADi missing.
    SimulationError
        IPOPT failed on a window (its return status).
    """
    from semiactive.models.dampers import ModifiedLuGre, default_damper
    from semiactive.models.vehicles import QuarterCar

    ca = require_casadi()
    car = QuarterCar() if vehicle is None else vehicle
    if not isinstance(car, QuarterCar):
        raise InputError("optimal-preview is formulated for the quarter car")
    damper = default_damper() if damper is None else damper
    if not isinstance(damper, ModifiedLuGre) or damper.coil_tau > 0:
        raise InputError("optimal-preview needs the modified LuGre damper without coil lag")
    duration = check_positive("duration", duration)
    interval = check_positive("interval", interval)
    rho = check_nonnegative("rho", rho)
    window, preview = check_positive("window", window), check_nonnegative("preview", preview)
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps must be a whole number >= 1, got {substeps}")
    substeps = int(substeps)
    h = interval / substeps
    n_total = math.ceil(duration / interval - 1e-9)
    guesses = _start_guesses(starts, n_total, damper.v_max)
    # a Ctrl-C while CasADi runs C++ code (building the problem, simulating between windows)
    # is noted and re-raised: CasADi would otherwise swallow it and the run go on
    with _interrupt_watch() as interrupted:
        F, nx = _interval_function(ca, car, damper, h, substeps, wk, rho)
        n_win = max(1, round(window / interval))
        n_prev = round(preview / interval)
        # the road at every half step of the scored horizon (no preview past its end)
        t_half = np.arange(2 * substeps * n_total + 1) * (0.5 * h)
        d_all = np.asarray(road.profile(t_half), dtype=float)
        if not np.all(np.isfinite(d_all)):
            raise InputError("the road has non-finite values")
        opts = {"tol": tol, "print_level": 0, "sb": "yes", "max_iter": MAX_ITERATIONS,
                "hessian_approximation": "limited-memory", **ACCEPTABLE}  # fmt: skip
        x0 = np.zeros(nx)
        v_all = np.empty(n_total)
        statuses: list[str] = []
        log: list[dict] = []
        iters = 0
        n_windows = 0
        start = time.perf_counter()
        k = 0
        while k < n_total:
            n_keep = min(n_win, n_total - k)
            n_here = min(n_keep + n_prev, n_total - k)
            idx = (np.arange(n_here)[:, None] * 2 * substeps + np.arange(2 * substeps + 1)) + (
                2 * substeps * k
            )
            d_half = d_all[idx]
            v, it, status, entry = _best_start(ca, F, x0, d_half, damper.v_max, guesses, k,
                                               opts, interval)  # fmt: skip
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
        idx = np.arange(n_total)[:, None] * 2 * substeps + np.arange(2 * substeps + 1)
        sim = F.mapaccum(n_total)
        _, J = sim(ca.DM(np.zeros(nx)), ca.DM(v_all).T, ca.DM(d_all[idx].T))
        cost = math.sqrt(float(np.sum(np.asarray(J))) / (n_total * interval))
    if interrupted:
        raise KeyboardInterrupt
    return BoundResult(v_all, interval, cost, wk, rho, time.perf_counter() - start, iters,
                       n_windows, tuple(statuses), tuple(guesses), tuple(log))  # fmt: skip


def voltage_per_interval(t: np.ndarray, v: np.ndarray, duration: float,
                         interval: float = DEFAULT_INTERVAL) -> np.ndarray:  # fmt: skip
    """A voltage history (``v`` [V] acting from each time ``t`` [s] on, e.g. a run's record
    without its last sample) averaged over each of the bound's intervals of ``[0, duration]``
    (the last one cut at ``duration``): a start for :func:`optimal_preview`."""
    n = math.ceil(duration / interval - 1e-9)
    which = np.minimum((np.asarray(t, dtype=float) / interval + 1e-9).astype(int), n - 1)
    counts = np.bincount(which, minlength=n)
    if np.any(counts == 0):
        raise InputError("voltage_per_interval: an interval holds no sample (record every step)")
    return np.bincount(which, weights=np.asarray(v, dtype=float), minlength=n) / counts


def _start_guesses(starts: Mapping[str, Any] | None, n: int,
                   v_max: float) -> dict[str, np.ndarray]:  # fmt: skip
    """Each start as ``n`` voltages in ``[0, v_max]`` (one per interval), or
    :class:`InputError`: none given, a value that is neither a number nor ``n`` finite
    numbers."""
    starts = DEFAULT_STARTS if starts is None else starts
    if not starts:
        raise InputError("optimal-preview: give at least one start")
    out = {}
    for name, value in starts.items():
        if isinstance(value, str) and value != "half":
            raise InputError(f"optimal-preview: start {name!r} must be a voltage, 'half' or "
                             f"{n} voltages, got {value!r}")  # fmt: skip
        x = np.asarray(v_max / 2 if isinstance(value, str) else value, dtype=float)
        if x.ndim == 0:
            x = np.full(n, float(x))
        if x.shape != (n,) or not np.all(np.isfinite(x)):
            raise InputError(f"optimal-preview: start {name!r} must be a voltage or {n} "
                             f"voltages (one per interval), got shape {x.shape}")  # fmt: skip
        out[str(name)] = np.clip(x, 0.0, v_max)
    return out


def _best_start(ca, F, x0, d_half, v_max, guesses: dict[str, np.ndarray], k: int, opts,
                interval: float):  # fmt: skip
    """One window solved from every start (its intervals ``k ..`` of each guess): the best
    voltages, the iterations of every solve, the best one's status, and the window's log entry
    (each start's objective as given and after IPOPT, or its failure). The candidates are
    IPOPT's solutions and the starts themselves (feasible histories too: IPOPT's acceptable
    stop can end above its start, e.g. from 0 V on 0.8 s of the bump); a start IPOPT does not
    solve is not used as a solution; every one failing is a :class:`SimulationError`."""
    n = d_half.shape[0]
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
            v, it, status, f = _solve_window(ca, F, x0, d_half, v_max, g, opts, k * interval,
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
    [s] (it is offline: it knows the whole road), and takes ``wk``, ``rho``, ``interval``,
    ``substeps``, ``window``, ``preview``, ``starts``, ``progress`` (see
    :func:`optimal_preview`)."""
    opts = dict(setup.options)
    if opts.get("road") is None or opts.get("duration") is None:
        raise InputError("optimal-preview is an offline bound that knows the whole road: it is "
                         "built for a road and a duration (semiactive benchmark, or simulate "
                         "with --road and --duration)")  # fmt: skip
    keys = ("wk", "rho", "interval", "substeps", "window", "preview", "starts", "progress")
    check_replay_step(float(opts.get("interval", DEFAULT_INTERVAL)), setup.dt)
    bound = optimal_preview(
        opts["road"],
        opts["duration"],
        vehicle=setup.vehicle,
        damper=setup.damper,
        **{k: opts[k] for k in keys if k in opts},
    )
    return bound.controller()
