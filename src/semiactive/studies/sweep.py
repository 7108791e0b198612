"""Monte Carlo studies: thousands of vehicles, every controller, on Dask, resumable.

A study file (TOML) names the controllers, the road and the timeline, how many vehicles to
draw and from which distributions (any car or damper parameter ``simulate --param`` takes).
``controllers``, ``road``, ``duration`` and ``runs`` must be given (:data:`REQUIRED_KEYS`); the
other keys have the defaults shown::

    [sweep]
    controllers = ["passive", "skyhook-onoff", "hinf"]
    road = "paper"          # any road of simulate: paper, bump, sine, iso-A .. iso-H, FILE.csv
    duration = 22.0         # [s]
    dt = 1e-4               # [s], the integration step
    control_dt = 1e-4       # [s], the controllers' period, a whole multiple of dt [default: dt]
    delay = 0.0             # [s], from a decision to the damper, a whole multiple of dt
    step_check = true       # the first STEP_RUNS vehicles again at dt / 2, the same control_dt
    step_tolerance = 0.005  # an index changing by more (a fraction) is flagged
    runs = 500              # vehicles; every controller drives every vehicle
    seed = 0                # of the draws and of a random road
    road_seeds = 1          # road realisations: vehicle i drives seed + i % road_seeds
    chunk = 64              # runs per task (and per file written)
    voltage = 2.5           # [V], for "constant"
    damper = "params.toml"  # a damper parameter file, any model (semiactive identify --out),
                            # relative to this file [default: the package's identified damper]
    vehicle = "quarter"     # or "half", "full": the nominal car, whose parameters [vary] draws

    [vary]
    m2 = { uniform = [250.0, 450.0] }         # low, high
    sigma_0 = { normal = [5.49e5, 5.49e4] }   # mean, standard deviation

A parameter may also be given run by run, ``k2 = { values = [1.6e4, 2.0e4, ...] }`` with one
value per run (a design given in full, e.g. a grid over two parameters).

Vehicle ``i`` is the same for every controller, on the same road (paired comparisons: "the
probability of beating passive" compares each controller with passive on the same vehicles).
Each parameter has its own random stream (from ``seed`` and its name), so adding a parameter
leaves the others' draws unchanged. Every controller is *designed* for the nominal car and
damper (the defaults; ``damper``'s file, whose model's parameters ``[vary]`` then draws) and
drives the drawn one: a robustness study, not a redesign per vehicle.

Runs are grouped into chunks (one controller, ``chunk`` consecutive vehicles). A chunk of
every standard law, ``hinf`` and ``hinf-offset`` (:data:`BATCH_CONTROLLERS`; not the adaptive
controllers, not the bound, not the wheelbase preview) with lag-free LuGre dampers goes through
a batch engine (:mod:`semiactive.sim.batch` on the quarter car,
:mod:`semiactive.sim.vehicle_batch` on the half and the full car, one call per set of road
inputs of at least :data:`MIN_VEHICLE_BATCH` runs: varying ``a``, ``b`` or ``speed`` gives
each car its own rear inputs, and such runs go through :func:`semiactive.simulate`); any
other controller through :func:`semiactive.simulate`, run by run. Both
give the same indices (tested). Chunks run on an embedded Dask ``LocalCluster`` (one
single-threaded worker process per core), on an existing cluster
(``scheduler="tcp://HOST:PORT"``), or in this process (``scheduler="inline"``). The table
does not depend on which.

The step check (:mod:`semiactive.studies.step_error`): once every chunk is in, the first
:data:`STEP_RUNS` vehicles of every controller run again at ``dt / 2`` with the same control
period, and ``summary.md`` / ``summary.json`` flag (``†``) each index whose largest relative
change over those vehicles exceeds ``step_tolerance``.

Nothing is lost: each chunk is written to ``DIR/chunks/`` (atomically, one Parquet file) when
it completes; a killed sweep loses only the chunks in flight, and ``resume=True`` runs the
rest. A run that fails (invalid parameters, a step beyond the scheme's stable range, a
diverged run) is a row with its status and reason. When every chunk is in, the sweep writes
``results.parquet`` (one row per run), ``summary.csv`` / ``summary.md`` (mean, p5, p50, p95
per controller and index; the probability of beating passive), box plots and ``report.html``
(even when every run failed: the failures are the result); :class:`SweepReport` counts the
failed runs per controller and status.

The embedded cluster's worker processes do not take a terminal's Ctrl-C (SIGINT stays blocked
in them): this process gets it and shuts the cluster down, quietly; the chunks written stay.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.core.errors import InputError, Outcome, SimulationError
from semiactive.io.files import STUDY
from semiactive.studies.frequency import build_controller
from semiactive.studies.study import (
    DISTRIBUTIONS,
    REQUIRED_KEYS,
    STATUS_OK,
    Study,
)

__all__ = [
    "DISTRIBUTIONS",
    "check_scheduler",
    "check_sweep_requirements",
    "check_sweep_folder",
    "BATCH_CONTROLLERS",
    "REQUIRED_KEYS",
    "STATUS_WORDS",
    "Study",
    "SweepReport",
    "count_failures",
    "interrupted_sweep",
    "run_chunk",
    "run_sweep",
    "load_table",
    "step_check",
]

BATCH_CONTROLLERS = ("passive", "constant", "skyhook-onoff", "add", "sh-add", "skyhook",
                     "groundhook", "hybrid", "lqr-clipped", "hinf", "hinf-offset",
                     "modal-skyhook")  # fmt: skip
"""The registry's controllers the sweep gives to a batch engine, with lag-free LuGre dampers,
and only as the registry builds them: on the quarter car :mod:`semiactive.sim.batch`
(:func:`~semiactive.sim.batch.runs_in_batch` of the built controller must hold), on the half
and the full car :mod:`semiactive.sim.vehicle_batch` (every one but ``hinf`` and
``hinf-offset``, which are quarter-car laws; :func:`~semiactive.sim.vehicle_batch.
vehicle_runs_in_batch`). A builder of one's own, ``module:function``, goes through
:func:`semiactive.simulate`, since it may design its controller per road."""
STUDY_FILE = STUDY
"""The normalised study, written first: it marks the folder as this study's."""
CHUNK_DIR = "chunks"
STEP_RUNS = 8
"""Vehicles of every controller the step check repeats at ``dt / 2`` (the first ones)."""


# -- one chunk (runs on a worker) ---------------------------------------------------------------
_ROAD_CACHE: dict = {}
_ROADS_KEPT = 8
"""Road realisations a worker keeps sampled (3.5 MB each for 22 s at dt = 1e-4 s)."""


def _road_samples(study: Study, realisation: int) -> np.ndarray:
    """A road at every half step (cached per process: later chunks reuse it)."""
    key = (study.road, study.seed + realisation, study.duration, study.dt)
    if key not in _ROAD_CACHE:
        if len(_ROAD_CACHE) >= _ROADS_KEPT:
            _ROAD_CACHE.clear()
        n = round(study.duration / study.dt)
        _ROAD_CACHE[key] = study.make_road(realisation).profile(np.arange(2 * n + 1) * study.dt / 2)
    return _ROAD_CACHE[key]


def _plants(draws: dict[str, np.ndarray], lo: int, hi: int, car, base):
    """``[(car, damper) or InputError]`` for runs ``lo .. hi - 1`` of the study's ``draws``
    (the parameters drawn in place of the nominal ``car``'s and damper ``base``'s)."""
    from semiactive.models.parameters import with_plant_parameters

    out: list[tuple[Any, Any] | InputError] = []
    for i in range(lo, hi):
        try:
            out.append(with_plant_parameters(car, base, {k: v[i] for k, v in draws.items()},
                                             "[vary]"))  # fmt: skip
        except InputError as exc:
            out.append(exc)
    return out


def _remote_chunk(study_json: dict, controller: str, lo: int, hi: int):
    """:func:`run_chunk` in a Dask worker: its columns and the warnings it gave, for the
    client to give once (a worker's own would reach only its log, in Python's two-line
    form)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cols = run_chunk(study_json, controller, lo, hi)
    return cols, [w.message for w in caught]


class _Warnings:
    """The warnings of a sweep's remote chunks, given once in this process: of an
    :class:`~semiactive.core.errors.EnvelopeWarning`, the quantities not given yet; another
    once per text."""

    def __init__(self) -> None:
        self.seen: set[tuple[str, str]] = set()

    def give(self, said) -> None:
        from semiactive.core.errors import EnvelopeWarning
        from semiactive.models.envelope import envelope_warning

        for w in said:
            if isinstance(w, EnvelopeWarning) and w.phrases:
                new = {q: p for q, p in w.phrases.items() if ("envelope", q) not in self.seen}
                self.seen |= {("envelope", q) for q in new}
                if new:
                    warnings.warn(envelope_warning(w.what, w.source, new), stacklevel=2)
            elif (type(w).__name__, str(w)) not in self.seen:
                self.seen.add((type(w).__name__, str(w)))
                warnings.warn(w, stacklevel=2)


def run_chunk(study_json: dict, controller: str, lo: int, hi: int,
              parallel: bool = False) -> dict[str, list]:  # fmt: skip
    """Runs ``lo .. hi - 1`` of ``controller``: the chunk's columns (``run``, ``controller``,
    the varied parameters, ``status``, ``reason``, the indices), one entry per run.
    ``parallel``: the batch engine on every core (in a Dask task: one core, so that the
    worker's threads may run chunks side by side).

    ``status`` is ``"ok"`` or the failure (``invalid`` parameters, an :class:`Outcome` name
    in lower case) and ``reason`` says why in one line; a failed run's indices are NaN."""
    from semiactive.control.registry import ControllerSetup
    from semiactive.models.dampers import ModifiedLuGre
    from semiactive.sim.batch import run_batch, run_row, runs_in_batch
    from semiactive.sim.engine import simulate, step_is_stable
    from semiactive.sim.timegrid import control_steps
    from semiactive.sim.vehicle_batch import vehicle_runs_in_batch

    study = Study.from_json(study_json)
    windows = study.windows()
    nw = len(windows)
    status = [STATUS_OK] * (hi - lo)
    reason = [""] * (hi - lo)
    indices = np.full((hi - lo, nw, len(INDEX_NAMES)), np.nan)
    draws = study.draws()
    nominal_car, nominal_damper = study.nominal_car(), study.nominal_damper()
    plants = _plants(draws, lo, hi, nominal_car, nominal_damper)
    for r, p in enumerate(plants):
        if isinstance(p, InputError):
            status[r], reason[r] = "invalid", str(p)
        elif not step_is_stable(p[0], (p[1],), study.dt):
            status[r] = Outcome.STEP_TOO_LARGE.name.lower()
            reason[r] = (f"dt = {study.dt:g} s is beyond the scheme's stable range for this "
                         "vehicle and damper")  # fmt: skip
    todo = [r for r in range(hi - lo) if status[r] == STATUS_OK]
    realisation = np.arange(lo, hi) % study.road_seeds
    built: dict = {}

    def controller_for(k: int):  # a preview controller is built for its road
        if k not in built:
            options = {"voltage": study.voltage, "road": study.make_road(k),
                       "duration": study.duration}  # fmt: skip
            setup = ControllerSetup(controller, nominal_car, nominal_damper,
                                    study.control_period, options)  # fmt: skip
            built[k] = build_controller(setup)
        return built[k]

    law = controller_for(int(realisation[0]))  # a controller that cannot be built fails the chunk
    lugre = all(type(plants[r][1]) is ModifiedLuGre and plants[r][1].coil_tau == 0.0 for r in todo)
    # a registry law the batch engine runs (a builder of one's own may design per road) and a
    # damper model it knows
    batchable = controller in BATCH_CONTROLLERS and lugre and (
        runs_in_batch(law) if nominal_car.name == "quarter"
        else vehicle_runs_in_batch(law, nominal_car))  # fmt: skip
    n_ctrl, n_delay = control_steps(study.dt, study.control_dt, study.delay, study.duration)
    steps = {k: (round(a / study.dt), round(b / study.dt)) for k, (a, b) in windows.items()}
    groups, rest = [], list(todo)  # the batch engines' calls; the runs left for simulate
    if batchable and todo and nominal_car.name == "quarter":
        rows = np.array([run_row(plants[r][0], plants[r][1], law) for r in todo])
        used = sorted({int(realisation[r]) for r in todo})
        roads = np.array([_road_samples(study, k) for k in used])
        which = np.array([used.index(int(realisation[r])) for r in todo])
        res = run_batch(rows, roads, study.dt, steps, parallel=parallel, road_of_run=which,
                        n_ctrl=n_ctrl, n_delay=n_delay)  # fmt: skip
        groups, rest = [(list(todo), res)], []
    elif batchable and todo:
        groups, rest = _vehicle_groups(study, plants, todo, realisation, law, steps, parallel,
                                       n_ctrl, n_delay)  # fmt: skip
    for runs, res in groups:
        for q, r in enumerate(runs):
            indices[r] = res.indices[q]
            if res.outcome[q] != Outcome.SUCCESS:
                status[r] = Outcome(int(res.outcome[q])).name.lower()
                reason[r] = res.reason(q)
    if rest:
        half = study.duration / 2  # record next to nothing
        record_dt = half if _multiple(half, study.dt) else None
        for r in rest:
            car, damper = plants[r]
            k = int(realisation[r])
            try:
                out = simulate(study.make_road(k), controller_for(k), duration=study.duration,
                               dt=study.dt, vehicle=car, damper=damper, windows=windows,
                               record_dt=record_dt, max_samples=3,
                               control_dt=study.control_dt, delay=study.delay)  # fmt: skip
            except SimulationError as exc:
                status[r] = exc.outcome.name.lower()
                reason[r] = str(exc)
                continue
            for w, name in enumerate(windows):
                indices[r, w] = [out.indices[name][j] for j in INDEX_NAMES]
    cols: dict[str, list] = {"run": list(range(lo, hi)), "controller": [controller] * (hi - lo),
                             "road_seed": [study.seed + int(k) for k in realisation]}  # fmt: skip
    for name, values in draws.items():
        cols[name] = [float(x) for x in values[lo:hi]]
    cols["status"], cols["reason"] = status, reason
    flat = indices.reshape(hi - lo, -1)
    for c, col in enumerate(study.index_columns()):
        cols[col] = [float(x) for x in flat[:, c]]
    return cols


MIN_VEHICLE_BATCH = 8
"""Fewest runs of one set of road inputs that go through the vehicle batch engine together: a
block computes all 32 lanes, so a smaller group runs faster through :func:`semiactive.simulate`
(measured: one half-car run alone in a block at 3.9 runs/s against simulate's 16.9)."""


def _vehicle_groups(study: Study, plants, todo, realisation, law, steps, parallel, n_ctrl,
                    n_delay) -> tuple[list, list]:  # fmt: skip
    """The runs ``todo`` of a half- or full-car chunk through the vehicle batch engine, one call
    per set of road inputs (a road realisation and the rear inputs' delays, which the
    wheelbase and the speed set) of at least :data:`MIN_VEHICLE_BATCH` runs: ``([(runs,
    BatchResult), ...], the runs left for simulate)``."""
    from semiactive.models.roads import road_inputs_at, vehicle_roads
    from semiactive.sim.vehicle_batch import run_vehicle_batch, vehicle_run_row

    n = round(study.duration / study.dt)
    t = np.arange(2 * n + 1) * study.dt / 2
    sets: dict = {}
    for r in todo:
        car = plants[r][0]
        key = (int(realisation[r]), tuple(ri.delay for ri in car.road_inputs()))
        sets.setdefault(key, []).append(r)
    out, rest = [], []
    for (k, _), runs in sets.items():
        if len(runs) < min(MIN_VEHICLE_BATCH, len(todo)):
            rest += runs
            continue
        car = plants[runs[0]][0]
        samples = road_inputs_at(car, vehicle_roads(study.make_road(k), car), t)
        rows = np.array([vehicle_run_row(plants[r][0], plants[r][1], law) for r in runs])
        out.append((runs, run_vehicle_batch(car, rows, samples, study.dt, steps, parallel=parallel,
                                            n_ctrl=n_ctrl, n_delay=n_delay)))  # fmt: skip
    return out, sorted(rest)


def _multiple(x: float, dt: float) -> bool:
    k = round(x / dt)
    return k >= 1 and abs(k * dt - x) <= 1e-9 * max(1.0, x)


# -- the sweep (runs here) ----------------------------------------------------------------------
def _need(module: str) -> None:
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise InputError(f"semiactive sweep needs {module}: pip install 'semiactive[sweep]'")


def check_sweep_requirements(scheduler: str | None) -> None:
    """What a sweep on ``scheduler`` needs, before any work: pyarrow, Dask's ``distributed``
    (except ``"inline"``) and a scheduler of the right form, or :class:`InputError`."""
    _need("pyarrow")
    if scheduler != "inline":
        _need("distributed")
    check_scheduler(scheduler)


def _chunk_path(out: Path, index: int) -> Path:
    return out / CHUNK_DIR / f"chunk-{index:05d}.parquet"


def _write_chunk(path: Path, cols: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from semiactive.io.files import atomic_path

    with atomic_path(path) as tmp:
        pq.write_table(pa.table(cols), tmp)


def check_scheduler(scheduler: str | None) -> None:
    """:class:`InputError` unless ``scheduler`` is None, ``"inline"`` or a Dask address."""
    if scheduler not in (None, "inline") and not str(scheduler).startswith(
        ("tcp://", "tls://", "ucx://", "inproc://")
    ):
        raise InputError(f"--scheduler {scheduler}: give tcp://HOST:PORT, 'local' or 'inline'")


def check_sweep_folder(study: Study, out: str | Path, resume: bool = False) -> None:
    """:class:`InputError` unless ``out`` can hold ``study`` (a new or empty folder outside any
    result folder; or this study's when resuming): checked before any work."""
    _prepare(study, Path(out), resume, create=False)


def _prepare(study: Study, out: Path, resume: bool, create: bool) -> None:
    """Check that ``out`` can hold ``study`` (a new or empty folder; or this study's when
    resuming), and with ``create`` make it; never overwrite another study or files semiactive
    did not write."""
    from semiactive.io.files import check_not_inside_result, write_json_atomic

    marker = out / STUDY_FILE
    check_not_inside_result(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file; a directory is expected")
    if marker.exists():
        try:
            held = json.loads(marker.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"--out {out}: cannot read {STUDY_FILE} ({exc})") from None
        from semiactive.core.version import __version__

        if held.get("semiactive") != __version__:
            raise InputError(f"--out {out}: was written by semiactive {held.get('semiactive')}, "
                             f"this is {__version__}; finish it with that version or choose a "
                             "new folder")  # fmt: skip
        if held.get("study") != study.to_dict():
            raise InputError(f"--out {out}: holds a different study; choose a new folder "
                             "(nothing was changed)")  # fmt: skip
        if not resume:
            raise InputError(f"--out {out}: holds this study already; pass --resume to finish "
                             "it, or choose a new folder")  # fmt: skip
        return
    if out.is_dir() and any(p.name not in (".DS_Store",) for p in out.iterdir()):
        raise InputError(f"--out {out}: the folder holds files semiactive did not write; "
                         "choose a new folder or empty it")  # fmt: skip
    if resume:
        raise InputError(f"--resume: {out} holds no sweep to resume (no {STUDY_FILE})")
    if not create:
        return
    (out / CHUNK_DIR).mkdir(parents=True, exist_ok=True)
    from semiactive.core.version import __version__

    write_json_atomic(marker, {"study": study.to_dict(), "fingerprint": study.fingerprint(),
                               "semiactive": __version__})  # fmt: skip


@dataclass
class SweepReport:
    """How a sweep went.

    Attributes
    ----------
    chunks, resumed : int
        Chunks of the study; those found done on disk (``resume``).
    failed : dict of int -> str
        Chunks that failed (a task, not a run) and why; the final files wait for them.
    seconds : float
        Wall time [s].
    files : list of str
        The final files written (none while a chunk is missing).
    runs, runs_ok : int
        Runs in the table (vehicles x controllers) and those that succeeded (0 and 0 while
        a chunk is missing).
    failed_runs : dict of (controller, status) -> int
        Failed runs per controller (study order) and status (most frequent first).
    """

    chunks: int
    resumed: int
    failed: dict[int, str]
    seconds: float
    files: list[str]
    runs: int = 0
    runs_ok: int = 0
    failed_runs: dict[tuple[str, str], int] = field(default_factory=dict)

    def failures_line(self) -> str:
        """``"37 of 1000 runs failed: skyhook 30 (stroke bound), add 7 (5 nonfinite state, 2
        invalid parameters)"`` (``""`` when none failed)."""
        if not self.failed_runs:
            return ""
        by: dict[str, list[tuple[str, int]]] = {}
        for (c, s), k in self.failed_runs.items():
            by.setdefault(c, []).append((STATUS_WORDS.get(s, s.replace("_", " ")), k))
        parts = [f"{c} {sum(k for _, k in why)} (" + (
            why[0][0] if len(why) == 1 else ", ".join(f"{k} {w}" for w, k in why)) + ")"
            for c, why in by.items()]  # fmt: skip
        return f"{sum(self.failed_runs.values())} of {self.runs} runs failed: " + ", ".join(parts)


STATUS_WORDS = {"invalid": "invalid parameters"}
"""How a status reads in a sentence (the others: their words, ``stroke_bound`` -> ``stroke
bound``)."""


def count_failures(table, study: Study) -> tuple[int, dict[tuple[str, str], int]]:
    """The successful runs of a results table and the failed ones per ``(controller,
    status)``: controllers in study order, statuses most frequent first (then by name)."""
    status = table.column("status").to_pylist()
    counts: dict[tuple[str, str], int] = {}
    for c, s in zip(table.column("controller").to_pylist(), status, strict=True):
        if s != STATUS_OK:
            counts[(c, s)] = counts.get((c, s), 0) + 1
    order = {c: i for i, c in enumerate(study.controllers)}
    keys = sorted(counts, key=lambda k: (order.get(k[0], len(order)), -counts[k], k[1]))
    return status.count(STATUS_OK), {k: counts[k] for k in keys}


def _worker_plugin():
    """A Dask worker plugin: a numba cache on the worker's local disk (``NUMBA_CACHE_DIR``, unless
    the worker has one; a cache on a shared file system would be written by every worker at
    once) and one warm-up compile of the batch kernel when the worker joins. Defined here so
    that it travels by value and sets the cache before the worker imports semiactive."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class SemiactiveWorker(WorkerPlugin):
        name = "semiactive-setup"

        def setup(self, worker) -> None:
            import importlib

            if "NUMBA_CACHE_DIR" not in os.environ:
                os.environ["NUMBA_CACHE_DIR"] = os.path.join(
                    tempfile.gettempdir(), f"semiactive-numba-{os.getuid()}"
                )
                importlib.import_module("numba").config.reload_config()
            importlib.import_module("semiactive.sim.batch").warm_up()

    return SemiactiveWorker()


@contextlib.contextmanager
def _dask(scheduler: str | None, workers: int):
    """A Dask client: on an embedded LocalCluster (``scheduler=None``) or an existing cluster;
    closed on the way out, whatever the way (an interrupt included), without the log lines
    distributed writes about the tasks and workers it drops. The LocalCluster's event loop,
    nannies and worker processes are started with SIGINT blocked
    (:func:`~semiactive.core.interrupts.sigint_blocked`): a terminal's Ctrl-C reaches only this
    process, which closes them (a worker in the middle of a chunk is given 4 s, then killed:
    killing it at once makes the scheduler's broadcasts fail with log lines and tracebacks
    that no logger setting here catches)."""
    _need("distributed")
    from distributed import Client, LocalCluster

    from semiactive.core.interrupts import sigint_blocked

    client = cluster = None
    try:
        if scheduler is None:
            with sigint_blocked():
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0",
                                       silence_logs=logging.CRITICAL)  # fmt: skip
                client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=10)
            except OSError as exc:
                raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        yield client
    finally:
        log = logging.getLogger("distributed")
        level = log.level
        log.setLevel(logging.CRITICAL + 1)
        try:
            with sigint_blocked():  # a second Ctrl-C does not cut the shutdown short
                if client is not None:
                    client.close()
                if cluster is not None:
                    cluster.close()
        finally:
            log.setLevel(level)


def run_sweep(study: Study, out: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False,
              progress: Callable[[int, int, int], None] | None = None) -> SweepReport:  # fmt: skip
    """Run ``study`` into the folder ``out`` (see the module docstring).

    Parameters
    ----------
    study : Study
    out : path
        The study's folder (created; or holding this study when ``resume``).
    scheduler : str, optional
        None: an embedded LocalCluster of ``workers`` processes; ``"inline"``: this process;
        ``"tcp://HOST:PORT"``: an existing Dask cluster.
    workers : int, optional
        LocalCluster workers [default: the cores].
    resume : bool
        Finish a sweep that was stopped: the chunks on disk are kept.
    progress : callable(done_runs, total_runs, resumed_runs), optional

    Returns
    -------
    SweepReport
        ``failed`` maps chunk numbers to reasons; the final files are written only when no
        chunk failed (``--resume`` runs the failed ones again), also when every run failed
        (``runs_ok`` 0; ``failed_runs`` counts them).
    """
    check_sweep_requirements(scheduler)
    out = Path(out)
    _prepare(study, out, resume, create=False)
    tasks = study.chunks()
    sizes = [b - a for _, a, b in tasks]
    total = sum(sizes)
    done_before = [i for i in range(len(tasks)) if _chunk_path(out, i).exists()]
    pending = [i for i in range(len(tasks)) if i not in set(done_before)]
    done = sum(sizes[i] for i in done_before)
    resumed = done
    failed: dict[int, str] = {}
    t0 = time.perf_counter()
    if progress:
        progress(done, total, resumed)
    sj = study.to_dict()
    said = _Warnings()
    if scheduler == "inline":
        _prepare(study, out, resume, create=True)
        for i in pending:
            c, a, b = tasks[i]
            _write_chunk(_chunk_path(out, i), run_chunk(sj, c, a, b, parallel=True))
            done += sizes[i]
            if progress:
                progress(done, total, resumed)
    elif pending:
        with _dask(scheduler, workers or os.cpu_count() or 1) as client:
            from distributed import as_completed

            _prepare(study, out, resume, create=True)  # the folder once the cluster answers
            client.register_plugin(_worker_plugin())
            tag = study.fingerprint()
            futures = {client.submit(_remote_chunk, sj, *tasks[i], pure=False,
                                     key=f"semiactive-{tag}-{i}"): i for i in pending}  # fmt: skip
            for fut in as_completed(futures):
                i = futures[fut]
                if fut.status == "finished":
                    cols, caught = fut.result()
                    said.give(caught)
                    _write_chunk(_chunk_path(out, i), cols)
                    done += sizes[i]
                elif fut.status == "error":
                    exc = fut.exception()
                    failed[i] = f"{type(exc).__name__}: {exc}".replace("\n", " ")
                else:
                    failed[i] = f"the task was {fut.status}"
                if progress:
                    progress(done, total, resumed)
    else:
        _prepare(study, out, resume, create=True)
    rep = SweepReport(len(tasks), len(done_before), failed, 0.0, [])
    if not failed:
        with warnings.catch_warnings(record=True) as caught:  # the step check's, once with
            warnings.simplefilter("always")  # the chunks'
            rep.files, rep.runs_ok, rep.failed_runs = _finish(study, out)
        said.give([w.message for w in caught])
        rep.runs = total
    rep.seconds = time.perf_counter() - t0
    return rep


def interrupted_sweep(study: Study, out: str | Path) -> str:
    """What an interrupted sweep left in ``out``, in one line: the chunks kept and how to go
    on, or that nothing was written."""
    out = Path(out)
    if not (out / STUDY_FILE).is_file():
        return "nothing was written"
    n = sum(1 for i in range(len(study.chunks())) if _chunk_path(out, i).is_file())
    return (f"{n} of {len(study.chunks())} chunks are kept in {out / CHUNK_DIR}; run again "
            "with --resume to finish the sweep")  # fmt: skip


# -- the table and the final files ---------------------------------------------------------
def step_check(study: Study, table):
    """The sweep's step check (:class:`~semiactive.studies.step_error.StepError`): the first
    :data:`STEP_RUNS` vehicles of every controller run again in this process at ``dt / 2``
    with the same control period and compared with ``table``'s rows, per window and index
    (a vehicle that failed in the table is not compared; one that fails at ``dt / 2`` is in
    ``failures``). The runs are keyed by vehicle: ``RunKey(controller, road, vehicle)``."""
    from dataclasses import replace

    from semiactive.studies.scaffold import RunKey
    from semiactive.studies.step_error import StepError

    half = replace(study, dt=study.dt / 2, control_dt=study.control_period).to_dict()
    cols = table.to_pydict()
    where = {(c, r): i for i, (c, r) in enumerate(zip(cols["controller"], cols["run"],
                                                      strict=True))}  # fmt: skip
    out = StepError(study.dt, study.control_period, study.step_tolerance)
    n = min(STEP_RUNS, study.runs)

    def indices(columns: dict, i: int) -> dict[str, dict[str, float]]:
        return {w: {j: columns[f"{w}.{j}"][i] for j in INDEX_NAMES} for w in study.windows()}

    for c in study.controllers:
        todo = [r for r in range(n) if cols["status"][where[(c, r)]] == STATUS_OK]
        if not todo:
            continue
        fine = run_chunk(half, c, 0, n, parallel=True)
        for r in todo:
            out.runs.append(RunKey(c, study.road, r))
            if fine["status"][r] != STATUS_OK:
                out.failures[f"{c} vehicle {r}"] = f"{fine['status'][r]}: {fine['reason'][r]}"
                continue
            out.add(c, indices(cols, where[(c, r)]), indices(fine, r))
    return out


def load_table(study: Study, out: Path):
    """Every chunk's columns, concatenated in table order (controller, then run): a pyarrow
    ``Table``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(_chunk_path(out, i)) for i in range(len(study.chunks()))]
    return pa.concat_tables(tables)


def _finish(study: Study, out: Path) -> tuple[list[str], int, dict[tuple[str, str], int]]:
    """results.parquet, summary.csv / .md / .json, box plots, report.html (each atomic): the
    files, the successful runs and the failed ones (:func:`count_failures`)."""
    import csv
    import io as _io

    import pyarrow.parquet as pq

    from semiactive.io.files import (
        atomic_path,
        write_bytes_atomic,
        write_json_atomic,
        write_text_atomic,
    )
    from semiactive.studies.sweep_report import boxplots, report_html, summarize, summary_markdown

    table = load_table(study, out)
    with atomic_path(out / "results.parquet") as tmp:
        pq.write_table(table, tmp)
    rows = summarize(table, study)
    step = step_check(study, table) if study.step_check else None
    buf = _io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    write_text_atomic(out / "summary.csv", buf.getvalue())
    write_json_atomic(out / "summary.json", {
        "study": study.to_dict(), "summary": rows,
        "step_error": None if step is None else step.to_dict()})  # fmt: skip
    md = summary_markdown(rows, study, step)
    write_text_atomic(out / "summary.md", md)
    pngs = boxplots(table, study)
    for name, data in pngs.items():
        write_bytes_atomic(out / name, data)
    cols = table.to_pydict()
    failures = [f"{c} run {r}: {s}: {why}" for c, r, s, why in zip(
        cols["controller"], cols["run"], cols["status"], cols["reason"], strict=True)
        if s != STATUS_OK]  # fmt: skip
    write_text_atomic(out / "report.html", report_html(study, md, pngs, failures[:200]))
    files = ["results.parquet", "summary.csv", "summary.json", "summary.md", *pngs, "report.html"]
    return (files, *count_failures(table, study))
