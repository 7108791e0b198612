"""The one simulation engine: any linear vehicle (1), any damper model, any controller.

Scheme (fixed step ``h``, Strang splitting of the fast damper states)
--------------------------------------------------------------------
A damper's internal state can be fast (LuGre's ``z`` relaxes at ``a0 |x'|``, thousands per
second), far faster than the car's modes. Each step therefore splits the system:

1. every damper's internal state (and its coil's effective voltage) is advanced half a step by
   its own ``update`` with the rod velocity held (for LuGre the *exact* solution of (3), which
   keeps ``|z| <= 1/a0``; for the coil the exact first-order response to the held command);
2. the vehicle's coordinates and velocities are advanced a full step by classical RK4 of
   ``M q'' = -C q' - K q - H f - L d`` (1) from the vehicle's own matrices, with the damper
   states frozen and each damper's force re-evaluated at every stage from the stage's stroke
   and rod velocity (``x = H^T q``, ``x' = H^T q'``); the road is sampled at ``t, t + h/2, t + h``;
3. the damper states are advanced the second half step with the new rod velocities.

Strang splitting of two accurately solved parts is second-order accurate (the tests measure
the observed order). The controller is sampled at every step (its voltages held over the step,
zero-order hold) and sees the measurements of :meth:`Vehicle.measurement_layout`, including the
force a load cell reads at ``t_k`` while the previous voltage still acts. At sample ``k`` the
engine records the state, the road, the body accelerations from (1), the damper states, forces
and voltages, and accumulates the indices J1-J6 of every requested time window from every step
(so they are exact whatever the recording interval).

A run ends with an :class:`Outcome`: ``SUCCESS``, or a failure with its reason and time (a
non-finite state or command, a state beyond the vehicle's documented bounds, or a step beyond
the scheme's stable range, which is checked before the run from the stiffest mode of the
vehicle with every damper at its pre-sliding stiffness). :func:`simulate` raises
:class:`SimulationError` for every failure.

Memory stays bounded: the run is integrated in chunks of :data:`CHUNK_STEPS` steps (the road
is sampled one chunk at a time) and at most ``max_samples`` samples are recorded (by default
every step, thinned with a note when the run is longer).

The compiled loop (:mod:`semiactive.sim.loop`) is specialised by numba once per vehicle size,
combination of damper models and controller kernel, with the damper and controller kernels
inlined into it (see :mod:`semiactive.models.dampers` and :mod:`semiactive.control.controllers`),
and cached on disk across processes, one cache index per combination
(:mod:`semiactive.sim.dispatch`). The step check is :mod:`semiactive.sim.stability`, the result
:mod:`semiactive.sim.results`; this module is the driver, :func:`simulate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from semiactive.control.controllers import Controller, Passive, kernel_token
from semiactive.control.registry import check_controller
from semiactive.core.errors import (
    InputError,
    Outcome,
    SimulationError,
    check_nonnegative,
    check_positive,
    check_seed,
)
from semiactive.core.jit import cacheable
from semiactive.models.damper_formulas import MAX_DAMPER_STATE
from semiactive.models.dampers import vehicle_dampers
from semiactive.models.envelope import warn_outside_envelope
from semiactive.models.roads import road_inputs_at, vehicle_roads
from semiactive.models.vehicles import QuarterCar, Vehicle
from semiactive.sim.dispatch import compiled_chunk, seed_noise
from semiactive.sim.failures import ST_OUTCOME, STATUS, describe_failure
from semiactive.sim.loop import ACC, CHECK_EVERY, TRAPEZOID, ChunkArgs, Dims
from semiactive.sim.results import SimulationResult, segments, window_indices
from semiactive.sim.stability import check_step, largest_stable_step, step_is_stable
from semiactive.sim.timegrid import MAX_RECORD_SAMPLES, MAX_STEPS, control_steps, time_grid

__all__ = [
    "CHECK_EVERY",
    "CHUNK_STEPS",
    "MAX_RECORD_SAMPLES",
    "MAX_STEPS",
    "Outcome",
    "SimulationError",
    "SimulationResult",
    "check_step",
    "largest_stable_step",
    "step_is_stable",
    "simulate",
]

CHUNK_STEPS = 65_536
"""Steps integrated per call of the compiled loop (the road is sampled per chunk)."""

_NS = MAX_DAMPER_STATE


def _noise_vector(vehicle, sensor_noise) -> np.ndarray:
    """The standard deviation per measurement slot of :meth:`Vehicle.measurement_names`."""
    names = list(vehicle.measurement_names())
    out = np.zeros(len(names))
    for name, std in (sensor_noise or {}).items():
        if name not in names:
            raise InputError(f"sensor_noise: {name!r} is not a measurement of this vehicle "
                             f"({', '.join(names)})")  # fmt: skip
        out[names.index(name)] = check_nonnegative(f"sensor_noise[{name!r}]", std)
    return out


def _window_steps(windows: dict, n: int, h: float) -> np.ndarray:
    """Inclusive step ranges ``[k0, k1]`` of the windows (``t0 <= k h <= t1``)."""
    out = np.zeros((len(windows), 2), dtype=np.int64)
    for w, (name, (t0, t1)) in enumerate(windows.items()):
        k0 = max(0, math.ceil(t0 / h) - 1)
        while k0 * h < t0:
            k0 += 1
        k1 = min(n, math.floor(t1 / h) + 1)
        while k1 * h > t1:
            k1 -= 1
        if k1 - k0 < 1:
            raise InputError(f"window {name!r} [{t0}, {t1}] s holds fewer than 2 samples")
        out[w] = (k0, k1)
    return out


def simulate(
    road,
    controller: Controller | None = None,
    *,
    duration: float,
    dt: float = 1e-4,
    vehicle: Vehicle | None = None,
    damper=None,
    x0=None,
    windows: dict[str, tuple[float, float]] | None = None,
    record_dt: float | None = None,
    max_samples: int = MAX_RECORD_SAMPLES,
    tracks: str = "independent",
    progress=None,
    sensor_noise: dict[str, float] | None = None,
    noise_seed: int = 0,
    control_dt: float | None = None,
    delay: float = 0.0,
) -> SimulationResult:
    """Simulate a vehicle with MR dampers and a controller on a road.

    Parameters
    ----------
    road : Road or sequence of Road
        Any object with ``profile(t) -> d`` [m] (see :mod:`semiactive.models.roads`); a sequence
        gives
        one road per track of the vehicle.
    controller : Controller, optional
        Default :class:`~semiactive.control.controllers.Passive` (``v = 0``).
    duration : float
        Simulated time [s], > 0 (keyword-only, no default: it always matters).
    dt : float
        Fixed step [s], > 0. The default 1e-4 s is what the convergence tests validate.
    vehicle : Vehicle, optional
        Default :class:`~semiactive.models.vehicles.QuarterCar` ().
    damper : DamperModel or sequence of DamperModel, optional
        One model for every damper, or one per damper of the vehicle; default
        :func:`~semiactive.models.dampers.default_damper`.
    x0 : array_like, shape (2 n,), optional
        Initial ``[q, q']``; default rest at equilibrium.
    windows : dict, optional
        Extra time windows ``{name: (t0, t1)}`` [s] whose J1-J6 are accumulated from every
        step; the whole run (``"all"``) and the road's stages always are.
    record_dt : float, optional
        Recording interval [s], a whole multiple of ``dt``; default every step, thinned (with
        a note) to at most ``max_samples`` samples.
    max_samples : int
        Largest number of recorded samples.
    tracks : {"independent", "identical"}
        For a vehicle on two tracks given one road: independent realizations of a random road
        (:func:`~semiactive.models.roads.track_realization`) or the same road on both.
    progress : callable, optional
        ``progress(steps_done, steps_total)`` after every chunk of steps.
    sensor_noise : dict, optional
        Standard deviation of white Gaussian noise on each measurement the controller reads,
        by name of :meth:`~semiactive.models.vehicles.Vehicle.measurement_names` (e.g. ``{"x2_ddot":
        0.05, "f_meas": 10.0}``, SI units; a name left out is exact). The recorded signals
        and the indices stay the true ones.
    noise_seed : int
        Seed of that noise (the same seed, the same noise).
    control_dt : float, optional
        The controller's period [s], a whole multiple of ``dt`` (default ``dt``: it decides at
        every step). It reads the measurements and decides at ``t = 0, control_dt, ...``; its
        kernel is called with the decision's index and ``control_dt`` as its step, so a
        controller that integrates a state (an observer, a filter, an adaptation law) must be
        built for that period (``make_controller(..., dt=control_dt)``). The command is held
        until the next one (zero-order hold).
    delay : float
        Time [s] from a decision to its command reaching the damper, a whole multiple of
        ``dt``, shorter than the run (default 0: at once). Until the first command arrives,
        the damper is at 0 V.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        Bad input (values, a vehicle the controller cannot drive, a road with non-finite
        values, too many steps or samples).
    SimulationError
        The run failed (``dt`` beyond the stable range, divergence, a NaN command): what,
        when and what to try.

    Examples
    --------
    >>> from semiactive import simulate, roads
    >>> res = simulate(roads.BumpRoad(), duration=2.0, dt=1e-4)
    >>> res.t.shape, res.units["x2_ddot"]
    ((20001,), 'm/s^2')
    """
    duration, dt = check_positive("duration", duration), check_positive("dt", dt)
    vehicle = QuarterCar() if vehicle is None else vehicle
    if not isinstance(vehicle, Vehicle):
        raise InputError(f"vehicle must be a Vehicle, got {type(vehicle).__name__}")
    dampers = vehicle_dampers(vehicle, damper)
    controller = Passive() if controller is None else controller
    check_controller(controller)
    controller.check_vehicle(vehicle)
    token = kernel_token(controller.kernel)
    n, stride, notes = time_grid(duration, dt, record_dt, max_samples)
    n_ctrl, n_delay = control_steps(dt, control_dt, delay, n * dt)
    noise = _noise_vector(vehicle, sensor_noise)
    noise_seed = check_seed("noise_seed", noise_seed)
    roads = vehicle_roads(road, vehicle, tracks)
    check_step(vehicle, dampers, dt)
    all_windows = _all_windows(roads[0], n * dt, windows)
    win = _window_steps(all_windows, n, dt)
    rec = _Record.of(vehicle, dampers, controller, n // stride + 1)
    args = _chunk_args(vehicle, dampers, controller, token, dt, x0, win, rec, stride, noise,
                       n_ctrl, n_delay)  # fmt: skip
    cache = cacheable(type(token)) and all(d.kernel.cacheable for d in dampers)
    rows = 0
    run = None
    for k_start in range(0, n, CHUNK_STEPS):
        n_adv = min(CHUNK_STEPS, n - k_start)
        args = args._replace(
            k_start=k_start,
            n_adv=n_adv,
            final=k_start + n_adv == n,
            road=_road_chunk(vehicle, roads, k_start, n_adv, dt),
            row0=rows,
        )
        if run is None:
            run = compiled_chunk(args, cache)
            if np.any(noise > 0):
                seed_noise(noise_seed)
        rows += run(*args)
        if progress is not None:
            progress(k_start + n_adv, n)
        if args.status[ST_OUTCOME] != Outcome.SUCCESS.value:
            break
    result = rec.result(rows, all_windows, vehicle=vehicle, dampers=dampers,
                        controller=controller, roads=roads, dt=dt, record_dt=stride * dt,
                        control_dt=float(f"{n_ctrl * dt:.12g}"),
                        delay=float(f"{n_delay * dt:.12g}"), notes=notes)  # fmt: skip
    if args.status[ST_OUTCOME] != Outcome.SUCCESS:
        outcome, t_fail, message = describe_failure(vehicle, args.status, dt)
        raise SimulationError(outcome, message, t=t_fail, result=result)
    sums = window_indices(win, args.bounds, args.seg, args.specials, args.spec, dt)
    result.indices = dict(zip(all_windows, sums, strict=True))
    _check_envelopes(result)
    return result


def _check_envelopes(result: SimulationResult) -> None:
    """Warn once when the run drove a damper outside the range it was fitted on
    (:func:`~semiactive.models.envelope.warn_outside_envelope`)."""
    envelopes = {d.envelope for d in result.dampers if d.envelope is not None}
    if not envelopes or result.t.size < 2:
        return
    motions = result.damper_motions()
    for env in envelopes:
        warn_outside_envelope(env, [m for m, d in zip(motions, result.dampers, strict=True)
                                    if d.envelope == env], "simulate", stacklevel=3)  # fmt: skip


def _all_windows(road, t_end: float, windows) -> dict[str, tuple[float, float]]:
    """The windows whose indices a run accumulates: the whole run, the road's stages inside it,
    the user's."""
    all_windows = {"all": (0.0, t_end)}
    stages = road.stages() if hasattr(road, "stages") else {}
    all_windows.update({k: w for k, w in stages.items() if w[1] <= t_end + 1e-9})
    for name, (t0, t1) in (windows or {}).items():
        all_windows[str(name)] = (float(t0), float(t1))
    return all_windows


@dataclass
class _Record:
    """What a run records: the signals' names and units, the damper-state slots recorded
    (``rec_mask``), the controller's records, and the arrays the loop writes them to."""

    names: list[str]
    units: list[str]
    rec_mask: np.ndarray
    rec_names: tuple[str, ...]
    rec_units: tuple[str, ...]
    has_coil: bool
    out: np.ndarray
    crec: np.ndarray

    @classmethod
    def of(cls, vehicle: Vehicle, dampers: tuple, controller, n_rec: int) -> _Record:
        m, body = len(dampers), vehicle.body_coordinates
        rec_mask = np.zeros(_NS * m)
        state_names, state_units = [], []
        for j, d in enumerate(dampers):
            for i, (sn, su) in enumerate(zip(d.kernel.state_names, d.kernel.state_units,
                                             strict=True)):  # fmt: skip
                rec_mask[_NS * j + i] = 1.0
                state_names.append(vehicle.damper_signal(sn, j))
                state_units.append(su)
        names = [ri.name for ri in vehicle.road_inputs()] + list(vehicle.coordinates)
        names += [f"{c}_dot" for c in vehicle.coordinates]
        names += [f"{vehicle.coordinates[b]}_ddot" for b in body] + state_names
        has_coil = any(d.coil_tau > 0 for d in dampers)
        for base in ("f", "v", "v_eff") if has_coil else ("f", "v"):
            names += [vehicle.damper_signal(base, j) for j in range(m)]
        cu = vehicle.coordinate_units
        units = ["m"] * len(vehicle.road_inputs()) + list(cu) + [f"{u}/s" for u in cu]
        units += [f"{cu[b]}/s^2" for b in body]
        units += state_units + ["N"] * m + ["V"] * m + ["V"] * (m if has_coil else 0)
        rec_names = tuple(controller.record_names)
        rec_units = tuple(getattr(controller, "record_units", ("",) * len(rec_names)))
        clash = sorted(set(rec_names) & {"t", *names})
        if clash:
            raise InputError(f"controller {controller.name!r}: record_names {clash} are names "
                             "of the run's own signals; name them differently")  # fmt: skip
        out, crec = np.empty((n_rec, 1 + len(names))), np.zeros((n_rec, len(rec_names)))
        return cls(names, units, rec_mask, rec_names, rec_units, has_coil, out, crec)

    def result(self, rows: int, windows: dict, **parts) -> SimulationResult:
        """The :class:`SimulationResult` of the first ``rows`` recorded rows (indices to come)."""
        return SimulationResult(
            t=self.out[:rows, 0],
            signals={name: self.out[:rows, 1 + i] for i, name in enumerate(self.names)},
            units=dict(zip(self.names, self.units, strict=True))
            | dict(zip(self.rec_names, self.rec_units, strict=True)),
            indices={},
            windows=windows,
            record={nm: self.crec[:rows, i] for i, nm in enumerate(self.rec_names)},
            **parts,
        )


def _chunk_args(vehicle: Vehicle, dampers: tuple, controller, token, dt: float, x0,
                win: np.ndarray, rec: _Record, stride: int, noise: np.ndarray, n_ctrl: int,
                n_delay: int) -> ChunkArgs:  # fmt: skip
    """The loop's arguments for the first chunk (the road, the chunk's steps and the first row
    are set per chunk): the vehicle's matrices flattened (row-major), the initial state, the
    index accumulators, the sizes, the control loop's period and delay [steps] and its ring."""
    M, C, K, H, L = vehicle.matrices()
    Minv = np.linalg.inv(M)
    Aq, Au, Bf, Bd = (np.ascontiguousarray(-Minv @ X) for X in (K, C, H, L))
    nq, nr, m = vehicle.n_dof, Bd.shape[1], len(dampers)
    q_io, u_io = np.zeros(nq), np.zeros(nq)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (2 * nq,) or not np.all(np.isfinite(x0)):
            raise InputError(f"x0 must be {2 * nq} finite numbers [q, q']")
        q_io[:], u_io[:] = x0[:nq], x0[nq:]
    body = vehicle.body_coordinates
    bounds, specials = segments(win)
    eye_q, eye_r = np.eye(nq), np.eye(nr)
    z = (0.0,)
    dims = Dims(n=z * nq, r=z * nr, m=z * m, slots=z * (_NS * m), nn=z * (nq * nq),
                nr=z * (nq * nr), nm=z * (nq * m), meas=z * vehicle.measurement_layout().size,
                rec=z * len(rec.rec_names), coil=z * int(rec.has_coil),
                noise=z * int(bool(np.any(noise > 0))))  # fmt: skip
    return ChunkArgs(
        dims=dims, dampers=tuple(d.kernel_params() for d in dampers),
        k_start=0, n_adv=0, final=False, h=dt,
        Aq=Aq.ravel(), Au=Au.ravel(), Bf=np.ascontiguousarray(Bf).ravel(), Bd=Bd.ravel(),
        Ht=np.ascontiguousarray(H.T).ravel(),
        body=np.ascontiguousarray(eye_q[list(body)]),
        wheel=np.ascontiguousarray(eye_q[list(vehicle.wheel_coordinates)]),
        wheel_road=np.ascontiguousarray(eye_r[list(vehicle.wheel_inputs)]),
        vel_max=vehicle.velocity_bounds(), vmax=np.array([float(d.v_max) for d in dampers]),
        coil=np.array([math.exp(-0.5 * dt / d.coil_tau) if d.coil_tau > 0 else 0.0
                       for d in dampers]),
        ctrl=token, cp=np.ascontiguousarray(controller.params(), dtype=float),
        cs=np.array(controller.initial_state(), dtype=float),
        road=np.empty((nr, 0)), q_io=q_io, u_io=u_io,
        s_io=np.concatenate([d.initial_state() for d in dampers]).astype(float),
        veff_io=np.zeros(m), bounds=bounds, seg=np.zeros((bounds.size, ACC.size)),
        specials=specials, spec=np.zeros((specials.size, TRAPEZOID)),
        corner=vehicle.corner_loads(), cursor=np.zeros(2, dtype=np.int64), stride=stride,
        row0=0, rec_mask=rec.rec_mask, out=rec.out, crec=rec.crec,
        status=np.zeros(STATUS.size), noise=noise, n_ctrl=n_ctrl, n_delay=n_delay,
        hold=np.zeros((n_delay // n_ctrl + 2, m)),  # the ring of run_chunk, and the held row
        crow_io=np.zeros(len(rec.rec_names)),
    )  # fmt: skip


def _road_chunk(vehicle: Vehicle, roads: tuple, k_start: int, n_adv: int, dt: float):
    """The road inputs at the half steps of steps ``k_start .. k_start + n_adv``."""
    j = np.arange(2 * k_start, 2 * (k_start + n_adv) + 1, dtype=float) * (0.5 * dt)
    return road_inputs_at(vehicle, roads, j)
