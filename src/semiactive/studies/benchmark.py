"""The benchmark of semi-active control laws against the optimal bound, on standard metrics.

A thin composition: every controller (the standard laws of :mod:`semiactive.control.laws`, the
paper's,
a user's) on every road, the ISO 2631-1 / road-holding metrics of
:func:`~semiactive.analysis.metrics.standard_indices` with J4, mean and standard deviation over
seeds;
the bound ``optimal-preview`` (:mod:`semiactive.control.optimal`) on the roads it is computed on,
with
its checks; Savaresi's frequency responses (:mod:`semiactive.studies.frequency`) and their band
indices normalised by passive; passive dampers at constant voltages from 0 to ``v_max``.

Roads (:data:`ROADS`): ``paper`` (the paper's 22 s timeline, reported per stage:
``paper-adaptation``, ``paper-bump``, ``paper-sine``, ``paper-cgrade``), ``iso-A`` .. ``iso-H``
(ISO 8608 at 20 m/s) and ``bump``, each over ``duration`` seconds from rest (the paper road over
its 22 s). Every run starts from rest and from the controller's initial state; the adaptive
controllers therefore adapt on the road they are scored on (on the paper's test stages they
have adapted during 0-11 s, as in the paper).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from semiactive.control.registry import BOUND, CONTROLLERS, ControllerSetup, check_damper_for
from semiactive.core.errors import InputError, SimulationError, check_positive
from semiactive.models.dampers import DamperModel
from semiactive.models.vehicles import Vehicle
from semiactive.studies.frequency import ROAD_VELOCITY, build_controller
from semiactive.studies.scaffold import (
    Failure,
    NameMessages,
    RunKey,
    StudyConfig,
    StudyRuns,
    check_controllers,
    check_count,
    check_names,
    check_timeline,
    run_every,
)
from semiactive.studies.step_error import (
    LoopSettings,
    StepError,
    estimate_step_error,
    first_seeds,
)

__all__ = [
    "BOUND",
    "DEFAULT_BOUND_ROADS",
    "DEFAULT_ROADS",
    "INDEX_UNITS",
    "VEHICLE_UNITS",
    "BenchmarkConfig",
    "BenchmarkResults",
    "default_controllers",
    "index_units",
    "run_benchmark",
    "undefined_reason",
]

DEFAULT_ROADS = ("paper", "iso-B", "iso-C", "bump")
DEFAULT_BOUND_ROADS = ("iso-C", "bump")
"""Where the bound is computed by default: its IPOPT solves take 5-16 s per 2 s window from the
benchmark's three starts, in worker processes while the causal runs go on: ISO C (every seed)
and the bump."""
PAPER_STAGES = ("adaptation", "bump", "sine", "cgrade")
RANDOM_ROADS = tuple(f"iso-{c}" for c in "ABCDEFGH")
ROADS = ("paper", *RANDOM_ROADS, "bump")
INDEX_UNITS = {"a_w": "m/s^2", "vdv": "m/s^1.75", "J4": "m/s^2", "tyre_load": "-",
               "susp_rms": "m", "susp_peak": "m", "power": "W", "bound_cost": "m/s^2"}  # fmt: skip
"""Every index of ``benchmark.json`` and its unit (``bound_cost`` = the bound's objective,
:func:`~semiactive.control.optimal.bound_cost`: ``sqrt`` of the mean square Wk-weighted body
acceleration over the whole run from rest, on a half or full car the driver's seat's with the
weighted pitch and roll; on the roads where the bound is computed)."""
CONSTANT_LEVELS = 6
"""Constant voltages 0, v_max / 5, ..., v_max of the passive curve in the comfort plane."""
DEFAULT_DT = 2.5e-5
"""The benchmark's integration step [s]: four steps per control period (:data:`DEFAULT_CONTROL_DT`),
the coarsest at which no index of the default run changes by more than 0.5 % with the step
halved (two-state skyhook's coil power moves 1.4 % at 1e-4 s and 4.5 % at 5e-5 s)."""
DEFAULT_CONTROL_DT = 1e-4
"""The controllers' period [s] of the benchmark: 10 kHz, the paper's step."""
REPLAY_TOLERANCE = 5e-3
"""The bound's replay in the engine must reproduce its cost within 0.5 %: over three times the
largest error measured (0.15 % on 1 s of ISO B at dt = 1e-4 s; 0.10 % on 0.8 s of the bump;
0.018 % or less on the default roads)."""


def default_controllers(vehicle: str = "quarter") -> tuple[str, ...]:
    """Passive, the standard laws, the paper's other controllers and the bound; on a half or
    full car, passive, the standard laws and every other law of the registry for that car
    (``modal-skyhook``, ``wheelbase-preview``), and on the half car the bound (on the full
    car it is left out by default: its four dampers make each solve several times longer;
    name it to run it)."""
    names = ["passive", *CONTROLLERS.names(tag="benchmark")]
    if vehicle != "quarter":
        names += [e.name for e in CONTROLLERS
                  if (e.vehicles is None or vehicle in e.vehicles) and e.name not in names
                  and e.name not in ("constant", BOUND)]  # fmt: skip
        return (*names, BOUND) if vehicle == "half" else tuple(names)
    names += [n for n in CONTROLLERS.names(tag="paper") if n not in names]
    return (*names, BOUND)


VEHICLE_UNITS = {"pitch_a_w": "m/s^2", "roll_a_w": "m/s^2", "a_v": "m/s^2", "pitch_rms": "rad",
                 "roll_rms": "rad"}  # fmt: skip
"""The indices a half or full car adds (:func:`~semiactive.analysis.metrics.vehicle_indices`),
besides per wheel ``tyre_load_<wheel>`` [-] and per damper ``stroke_rms_<damper>``,
``stroke_peak_<damper>`` [m]."""


def index_units(vehicle) -> dict[str, str]:
    """Every index of the benchmark of ``vehicle`` and its unit. On a half or full car ``a_w``
    and ``vdv`` are the driver's seat's, ``tyre_load`` the largest of the wheels', ``susp_rms``
    and ``susp_peak`` the largest of the dampers' and ``power`` that of every coil; the
    per-axis, per-wheel and per-damper values follow."""
    if vehicle.name == "quarter":
        return dict(INDEX_UNITS)
    body = {vehicle.coordinates[b] for b in vehicle.body_coordinates}
    out = dict(INDEX_UNITS)
    out.update({k: u for k, u in VEHICLE_UNITS.items() if k.split("_")[0] in body | {"a"}})
    out.update({vehicle.damper_signal("tyre_load", j): "-" for j in range(vehicle.n_dampers)})
    for base in ("stroke_rms", "stroke_peak"):
        out.update({vehicle.damper_signal(base, j): "m" for j in range(vehicle.n_dampers)})
    return out


def _road_names(spec: str) -> tuple[str, ...]:
    return tuple(f"paper-{s}" for s in PAPER_STAGES) if spec == "paper" else (spec,)


def _canonical_road(spec: str) -> str:
    s = spec.strip()
    low = s.lower()
    for name in ROADS:
        if low == name.lower():
            return name
    raise InputError(f"unknown benchmark road {spec!r} (choose {', '.join(ROADS)})")


CONTROLLER_MESSAGES = NameMessages(empty="benchmark: give at least one controller",
                                   repeated="benchmark: a controller is named twice")  # fmt: skip
ROAD_MESSAGES = NameMessages(empty="benchmark: give at least one road",
                             repeated="benchmark: a road is named twice")  # fmt: skip


@dataclass(frozen=True)
class BenchmarkConfig(StudyConfig, LoopSettings):
    """What the benchmark runs (SI units); besides these, the control loop and the step check
    of :class:`~semiactive.studies.step_error.LoopSettings` (``control_dt`` default
    :data:`DEFAULT_CONTROL_DT`).

    Attributes
    ----------
    controllers : tuple of str
        Registry names or ``module:Class``; ``optimal-preview`` is the bound [default:
        :func:`default_controllers` of the car].
    roads : tuple of str
        From :data:`ROADS`.
    seeds : int
        Seeds 0 .. seeds - 1 of the random roads (and of the paper's random stage), >= 1.
    duration : float
        [s] of the ISO roads and the bump (the paper road runs its 22 s).
    dt : float
        Integration step [s] (default :data:`DEFAULT_DT`).
    bound_roads : tuple of str or None
        Roads the bound is computed on (ISO and bump roads, each among ``roads``); default
        those of :data:`DEFAULT_BOUND_ROADS` that are among ``roads``.
    n_freqs : int
        Frequencies of the frequency responses over 0.5-25 Hz (0: none).
    workers : int
        Processes for the bound's solves (default: the cores, at most 2).
    damper : DamperModel, optional
        The damper of every run, any model the controllers can be built for
        (:func:`~semiactive.models.dampers.check_damper_for`) [default: the package's identified
        one].
    damper_file : str, optional
        The parameter file ``damper`` was read from (recorded in :meth:`to_dict`).
    vehicle : Vehicle, optional
        The car of every run [default: the quarter car]. On a half or full car the default
        controllers leave out the quarter-car designs (and, on the full car, the bound), the
        ranking and the bound score the driver's seat's ``a_v`` (:attr:`comfort`); the
        frequency responses are the seat's, the worst wheel's, heave, pitch and (full car)
        roll (:func:`~semiactive.studies.frequency.frequency_response`).
    """

    controllers: tuple[str, ...] = field(default_factory=default_controllers)
    roads: tuple[str, ...] = DEFAULT_ROADS
    seeds: int = 3
    duration: float = 2.0
    dt: float = DEFAULT_DT
    control_dt: float | None = DEFAULT_CONTROL_DT
    bound_roads: tuple[str, ...] | None = None
    n_freqs: int = 16
    workers: int = field(default_factory=lambda: max(1, min(2, os.cpu_count() or 1)))
    damper: DamperModel | None = None
    damper_file: str | None = None
    vehicle: Vehicle | None = None
    RECORDED: ClassVar[tuple[str, ...]] = ("vehicle", "controllers", "roads", "seeds",
                                           "duration", "dt", *LoopSettings.LOOP_FIELDS,
                                           "bound_roads", "n_freqs", "damper")  # fmt: skip

    def __post_init__(self) -> None:
        from semiactive.models.dampers import default_damper
        from semiactive.models.vehicles import QuarterCar, Vehicle

        if self.damper is None:
            self._set("damper", default_damper())
        if self.vehicle is None:
            self._set("vehicle", QuarterCar())
        if not isinstance(self.vehicle, Vehicle):
            raise InputError(f"benchmark: vehicle must be a Vehicle, got {self.vehicle!r}")
        quarter = self.car.name == "quarter"
        if not quarter and tuple(self.controllers) == default_controllers():
            self._set("controllers", default_controllers(self.car.name))  # the car's defaults
        check_controllers(self.controllers, CONTROLLER_MESSAGES)
        roads = check_names([_canonical_road(r) for r in self.roads], ROAD_MESSAGES)
        self._set("roads", roads)
        if self.bound_roads is None:
            bound_roads = tuple(r for r in DEFAULT_BOUND_ROADS if r in roads)
        else:
            bound_roads = tuple(_canonical_road(r) for r in self.bound_roads)
            for r in bound_roads:
                if r not in roads:
                    raise InputError(f"--bound-roads: {r} is not among the roads "
                                     f"({', '.join(roads)})")  # fmt: skip
        if "paper" in bound_roads:
            raise InputError("benchmark: the bound is not computed on the 22 s paper road "
                             "(hours of IPOPT); choose ISO or bump roads")  # fmt: skip
        self._set("bound_roads", bound_roads)
        self._set("seeds", check_count(self.seeds, 1, "--seeds must be a whole number >= 1, got "
                                       f"{self.seeds}"))  # fmt: skip
        check_positive("duration", self.duration)
        check_positive("dt", self.dt)
        if int(self.n_freqs) != self.n_freqs or self.n_freqs < 0 or self.n_freqs == 1:
            raise InputError(f"n_freqs must be 0 or a whole number >= 2, got {self.n_freqs}")
        if int(self.workers) != self.workers or self.workers < 1:
            raise InputError(f"workers must be a whole number >= 1, got {self.workers}")
        bound = (BOUND,) if self.runs_bound else ()
        check_damper_for(self.damper, (*self.causal, *bound), self.damper_file or "damper")
        if self.runs_bound:  # last: it loads the bound's module
            from semiactive.control.optimal import DEFAULT_INTERVAL, check_replay_step

            check_replay_step(DEFAULT_INTERVAL, self.dt)
        check_timeline(self.roads, self.duration, self.dt)
        self.check_loop(min(_duration(self, r) for r in self.roads))

    @property
    def car(self) -> Vehicle:
        """The car of every run (the quarter car filled in)."""
        assert self.vehicle is not None  # (__post_init__ sets it)
        return self.vehicle

    def to_dict(self) -> dict:
        out = super().to_dict()
        out["vehicle"] = {"vehicle": self.car.name, **self.car.to_dict()}
        return out

    @property
    def model(self) -> DamperModel:
        """The damper of every run (the default one filled in)."""
        assert self.damper is not None  # (__post_init__ sets it)
        return self.damper

    @property
    def runs_bound(self) -> bool:
        """Whether the bound is computed (it is among the controllers, on some road)."""
        return BOUND in self.controllers and bool(self.bound_roads)

    @property
    def comfort(self) -> str:
        """The index the controllers are ranked by and the bound minimises: ``a_w`` on the
        quarter car; on a half or full car ``a_v``, the point vibration total value at the
        driver's seat (its vertical ``a_w`` with the weighted pitch and roll: a bound scored on
        the seat alone buys it with pitch, see :func:`~semiactive.control.optimal.
        optimal_preview`)."""
        return "a_w" if self.car.name == "quarter" else "a_v"

    @property
    def causal(self) -> tuple[str, ...]:
        return tuple(c for c in self.controllers if c != BOUND)

    def seeds_of(self, road: str) -> tuple[int, ...]:
        """The seeds a road is run with (the bump is deterministic: one run)."""
        return (0,) if road == "bump" else tuple(range(self.seeds))


@dataclass
class BenchmarkResults:
    """Everything :func:`run_benchmark` measured.

    Attributes
    ----------
    config : BenchmarkConfig
    runs : dict
        ``runs[controller][road]`` = list of per-seed index dicts (missing seeds failed).
    failures : dict
        ``failures[controller][road]`` = list of reasons.
    bound : dict
        Per (road, seed) of the bound: its model cost, its replayed cost, the best causal
        controller's cost and the checks.
    curve : dict
        ``curve[road][voltage]`` = per-seed ``(a_w, tyre_load)`` of passive dampers at constant
        voltages.
    frequency : dict
        ``frequency[controller]`` = :class:`~semiactive.studies.frequency.FrequencyResponse`.
    band : dict
        ``band[controller]`` = comfort and road-holding band indices over passive.
    step : StepError or None
        The step check of the causal controllers' runs (None: not run).
    seconds : float
    """

    config: BenchmarkConfig
    runs: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)
    bound: dict = field(default_factory=dict)
    curve: dict = field(default_factory=dict)
    frequency: dict = field(default_factory=dict)
    band: dict = field(default_factory=dict)
    controller_configs: dict = field(default_factory=dict)
    step: StepError | None = None
    seconds: float = math.nan

    def summary(self) -> dict:
        """``results[controller][road][index] = {"mean", "std", "n", "seeds", "step_flag"}``
        (std with ddof 1, None for one run; ``mean`` and ``std`` are NaN where every seed
        failed; ``step_flag``: the index changes by more than the tolerance with the step
        halved, :attr:`step`)."""
        out: dict = {}
        for ctrl, by_road in self.runs.items():
            for road, rows in by_road.items():
                cell = out.setdefault(ctrl, {}).setdefault(road, {})
                units = index_units(self.config.car)
                keys = [k for k in units if any(k in r for r in rows)] if rows else []
                for k in keys or [k for k in units if k != "bound_cost"]:
                    vals = np.array([r[k] for r in rows if k in r], dtype=float)
                    n = int(vals.size)
                    mean = float(np.mean(vals)) if n else math.nan
                    std = float(np.std(vals, ddof=1)) if n > 1 else (None if n else math.nan)
                    seeds = [r["seed"] for r in rows if k in r]
                    flag = self.step is not None and self.step.flagged(ctrl, road, k)
                    cell[k] = {"mean": mean, "std": std, "n": n, "seeds": seeds,
                               "step_flag": flag}  # fmt: skip
        return out

    def above_bound(self, ctrl: str, road: str, index: str | None = None) -> float:
        """Mean over the seeds where both ran of ``index / bound's index - 1`` (NaN where
        there is no common seed; ``index`` default :attr:`BenchmarkConfig.comfort`)."""
        index = index or self.config.comfort
        bound = {r["seed"]: r[index] for r in self.runs.get(BOUND, {}).get(road, [])}
        mine = {r["seed"]: r[index] for r in self.runs.get(ctrl, {}).get(road, [])}
        common = sorted(set(bound) & set(mine))
        if not common:
            return math.nan
        return float(np.mean([mine[s] / bound[s] - 1.0 for s in common]))

    def gap_closed(self, ctrl: str, road: str,
                   index: str | None = None) -> tuple[str | None, dict[int, float]]:  # fmt: skip
        """The best other causal law on ``road`` (the lowest mean ``index``; default
        :attr:`BenchmarkConfig.comfort`) and, per seed where it, ``ctrl`` and the bound ran,
        the fraction of the gap between that law and the bound that ``ctrl`` closes, ``(best -
        ctrl) / (best - bound)`` (negative where ``ctrl`` is worse than it; NaN where that law
        is not above the bound: no gap)."""
        index = index or self.config.comfort

        def by_seed(name: str) -> dict[int, float]:
            return {r["seed"]: r[index] for r in self.runs.get(name, {}).get(road, [])}

        others = [(c, r[1]) for c, *r in self.ranking(road, index)
                  if c in self.config.causal and c != ctrl and not math.isnan(r[0])]  # fmt: skip
        if not others:
            return None, {}
        best_name = others[0][0]
        bound, mine, best = by_seed(BOUND), by_seed(ctrl), by_seed(best_name)
        seeds = sorted(set(bound) & set(mine) & set(best))
        out = {s: (best[s] - mine[s]) / (best[s] - bound[s]) if best[s] > bound[s] else math.nan
               for s in seeds}  # fmt: skip
        return best_name, out

    def ranking(self, road: str, index: str | None = None) -> list[tuple[str, float, float]]:
        """``(controller, mean, std)`` on ``road`` by ascending mean ``index`` (failed ones
        last; default :attr:`BenchmarkConfig.comfort`)."""
        index = index or self.config.comfort
        rows = []
        for ctrl, by_road in self.summary().items():
            if road in by_road and index in by_road[road]:
                c = by_road[road][index]
                rows.append((ctrl, c["mean"], c["std"]))
        return sorted(rows, key=lambda r: (math.isnan(r[1]), r[1]))

    def to_json(self) -> dict:
        """The document of ``benchmark.json`` (NaN kept: :func:`~semiactive.io.files.strict_json`
        turns it into null with a reason)."""
        bound = [{"road": r, "seed": s, **v} for (r, s), v in sorted(self.bound.items())]
        bound_roads = (self.config.bound_roads or ()) if BOUND in self.config.controllers else ()
        freq = {c: {"f": fr.f.tolist(), "amplitude": fr.amplitude.tolist(),
                    "acc": fr.acc.tolist(), "tyre": fr.tyre.tolist(),
                    **{k: g.tolist() for k, g in fr.channels.items()}}
                for c, fr in self.frequency.items()}  # fmt: skip
        comfort = self.config.comfort
        curve = {road: {f"{v:g}": {comfort: [p[0] for p in pts],
                                   "tyre_load": [p[1] for p in pts]}
                        for v, pts in by_v.items()}
                 for road, by_v in self.curve.items()}  # fmt: skip
        return {
            "schema": "semiactive-benchmark/1",
            "config": self.config.to_dict(),
            "units": index_units(self.config.car),
            "results": self.summary(),
            "failures": self.failures,
            "bound": {
                "controller": BOUND,
                "roads": list(bound_roads),
                "not_computed_on": [
                    n for r in self.config.roads for n in _road_names(r) if r not in bound_roads
                ],
                "settings": _bound_settings(),
                "solves": bound,
            },
            "controller_configs": self.controller_configs,
            "passive_curve": curve,
            "frequency_response": {"road_velocity_m_s": ROAD_VELOCITY, "controllers": freq},
            "band_indices": self.band,
            "step_error": None if self.step is None else self.step.to_dict(),
            "seconds": self.seconds,
        }


def _make_road(spec: str, seed: int):
    from semiactive.models.roads import make_road

    return make_road(spec, seed=seed)


def _duration(cfg: BenchmarkConfig, spec: str) -> float:
    from semiactive.models.roads import PaperRoad

    return PaperRoad.PAPER_DURATION if spec == "paper" else cfg.duration


def _indices(result, spec: str, seed: int, with_cost: bool) -> dict[str, dict[str, float]]:
    """Index dicts per reported road name of one run (with the road's ``seed``)."""
    from semiactive.analysis.metrics import standard_indices_by_window, vehicle_indices_by_window
    from semiactive.control.optimal import bound_cost

    windows = (
        {f"paper-{s}": w for s, w in result.road.stages().items()}
        if spec == "paper"
        else {spec: (0.0, float(result.t[-1]))}
    )
    if result.vehicle.name == "quarter":
        out = standard_indices_by_window(result, windows)
    else:
        out = {name: _vehicle_row(result.vehicle, row)
               for name, row in vehicle_indices_by_window(result, windows).items()}  # fmt: skip
    cost = bound_cost(result) if with_cost else math.nan  # of the whole run: one per run
    for name, row in out.items():
        row["seed"] = seed
        row["J4"] = float(result.indices[name.removeprefix("paper-") if spec == "paper" else
                                         "all"]["J4"])  # fmt: skip
        if with_cost:
            row["bound_cost"] = cost
    return out


def _vehicle_row(car, row: dict[str, float]) -> dict[str, float]:
    """A half or full car's :func:`~semiactive.analysis.metrics.vehicle_indices` under the
    benchmark's names (:func:`index_units`): the seat's ``a_w`` and ``vdv``, the worst wheel's
    tyre load, the worst damper's strokes, every coil's power, then each axis, wheel and
    damper."""
    m = range(car.n_dampers)
    out = {"a_w": row["seat_a_w"], "vdv": row["seat_vdv"],
           "tyre_load": max(row[car.damper_signal("tyre_load", j)] for j in m),
           "susp_rms": max(row[car.damper_signal("stroke_rms", j)] for j in m),
           "susp_peak": max(row[car.damper_signal("stroke_peak", j)] for j in m),
           "power": row["power"]}  # fmt: skip
    units = index_units(car)
    out.update({k: v for k, v in row.items() if k in units and k not in out})
    return out


def _bound_task(spec: str, seed: int, duration: float, car, damper, starts: dict) -> dict:
    """One bound solve (run in a worker process) from ``starts``: the voltages, what they
    cost, and each window's starts."""
    from semiactive.control.optimal import optimal_preview

    b = optimal_preview(_make_road(spec, seed), duration, vehicle=car, damper=damper,
                        starts=starts)  # fmt: skip
    return {"v": b.v, "interval": b.interval, "cost": b.cost, "seconds": b.solve_seconds,
            "iterations": b.iterations, "windows": b.windows, "starts": list(b.starts),
            "window_log": list(b.window_log)}  # fmt: skip


def run_benchmark(cfg: BenchmarkConfig | None = None,
                  progress: Callable[[str], None] | None = None) -> BenchmarkResults:  # fmt: skip
    """Run the benchmark (see the module docstring); ``progress(message)`` is told what runs.

    The roads the bound is computed on run first: each bound solve then starts, in a worker
    process, from passive (0 V), ``v_max / 2`` and the voltage of the best causal law on its
    road and seed (:func:`bound_starts`), while the other roads run here.

    A controller whose run fails is recorded with its reason in ``failures`` and left out of
    that road's statistics; a failed bound solve likewise (``failures["optimal-preview"]``).
    """
    from semiactive.control.controllers import ConstantVoltage

    cfg = BenchmarkConfig() if cfg is None else cfg
    say = progress or (lambda _msg: None)
    start = time.perf_counter()
    car, res = cfg.car, BenchmarkResults(cfg)
    with _bound_solves(cfg, say) as (submit, solves):
        built = {
            name: build_controller(ControllerSetup(name, car, cfg.model, cfg.control_period))
            for name in cfg.causal
        }  # bad names and vehicles are found before any run
        res.controller_configs = {name: ctrl.to_config() for name, ctrl in built.items()}
        levels = {f"constant {v:g} V": float(v)
                  for v in np.linspace(0.0, cfg.model.v_max, CONSTANT_LEVELS)}  # fmt: skip
        ctrls = {**built, **{label: ConstantVoltage(v) for label, v in levels.items()}}
        bound_roads = (cfg.bound_roads or ()) if cfg.runs_bound else ()
        voltages: dict[RunKey, np.ndarray] = {}
        first = _run_roads(cfg, car, ctrls, [r for r in cfg.roads if r in bound_roads], say,
                           voltages)  # fmt: skip
        for spec in bound_roads:
            for seed in cfg.seeds_of(spec):
                submit(spec, seed, bound_starts(first, voltages, spec, seed, built))
        rest = _run_roads(cfg, car, ctrls, [r for r in cfg.roads if r not in bound_roads], say,
                          voltages)  # fmt: skip
        done = _merged(cfg, first, rest)
        costs = _collect(cfg, done, levels, res)
        if cfg.step_check:  # the causal controllers' first seed on every road, at dt / 2
            sample = [k for k in first_seeds(done) if k.controller in built]
            say(f"step check: {len(sample)} runs again at dt / 2 = {cfg.dt / 2:g} s")
            res.step = estimate_step_error(
                done, ctrls, lambda c, road, key: _run(cfg, car, c, road, key, half=True),
                _step_indices, dt=cfg.dt, control_dt=cfg.control_period, make_road=_make_road,
                sample=lambda _done: sample, tolerance=cfg.step_tolerance)  # fmt: skip
        if cfg.n_freqs:
            _frequency_responses(cfg, car, built, res, say)
        for spec, seed, sol in solves():
            _check_bound(cfg, car, spec, seed, sol, costs.get((spec, seed), {}), res)
            if (spec, seed) in res.bound:  # replayed and checked
                say(f"the bound on {spec}, seed {seed}: {sol['cost']:.4g} m/s^2 in "
                    f"{sol['seconds']:.0f} s")  # fmt: skip
    res.seconds = time.perf_counter() - start
    return res


def _run(
    cfg: BenchmarkConfig,
    car,
    ctrl,
    road,
    key: RunKey,
    half: bool = False,
    voltages: dict[RunKey, np.ndarray] | None = None,
) -> dict[str, dict[str, float]]:
    """One run's index rows per reported road (``half``: the step check's, at ``dt / 2``);
    with ``voltages``, on a road of the bound, its voltage per bound interval is kept there."""
    from semiactive.sim.engine import simulate

    # (the engine starts every run from the controller's initial state)
    on_bound = key.road in (cfg.bound_roads or ())
    r = simulate(road, ctrl, duration=_duration(cfg, key.road), vehicle=car, damper=cfg.model,
                 **cfg.loop(half))  # fmt: skip
    if voltages is not None and on_bound:
        from semiactive.control.optimal import voltage_per_interval

        voltages[key] = voltage_per_interval(r.t[:-1], r.voltages[:-1], cfg.duration)
    return _indices(r, key.road, key.seed, on_bound)


def bound_starts(done: StudyRuns, voltages: dict[RunKey, np.ndarray], spec: str, seed: int,
                 causal: Mapping[str, object]) -> dict[str, object]:  # fmt: skip
    """The bound's starts on one road and seed: 0 V (passive), ``v_max / 2`` and the voltage
    of the causal law with the lowest bound cost there among those whose voltage is not 0
    throughout (none if no such law ran). No one of them is always best (see the benchmark
    guide): ``v_max / 2`` once took IPOPT's 5000 iterations without a solution (ISO C seed 0,
    2 s) and once found the only bound below passive (0.8 s of the bump)."""
    best = None
    for name in causal:
        key = RunKey(name, spec, seed)
        if key in done.ok and key in voltages and np.any(voltages[key] > 0):
            cost = done.ok[key][spec]["bound_cost"]
            if best is None or cost < best[1]:
                best = (name, cost)
    out: dict[str, object] = {"passive": 0.0, "half": "half"}
    if best is not None:
        out[best[0]] = voltages[RunKey(best[0], spec, seed)]
    return out


def _run_roads(cfg: BenchmarkConfig, car, ctrls: dict, roads: list[str],
               say: Callable[[str], None],
               voltages: dict[RunKey, np.ndarray]) -> StudyRuns:  # fmt: skip
    """Every controller of ``ctrls`` (the causal ones and the passive curve's constant
    voltages) on ``roads``, each seed (the voltages of the runs on the bound's roads into
    ``voltages``)."""
    return run_every(ctrls, roads,
                     lambda c, road, key: _run(cfg, car, c, road, key, voltages=voltages),
                     seeds=cfg.seeds_of, make_road=_make_road,
                     on_road=lambda spec, seed: say(f"road {spec}, seed {seed}: "
                                                    f"{len(cfg.causal)} controllers"))  # fmt: skip


def _merged(cfg: BenchmarkConfig, *parts: StudyRuns) -> StudyRuns:
    """The runs of ``parts`` as one, in the order of the configuration's roads."""
    out: StudyRuns = StudyRuns()
    for part in parts:
        out.ok.update(part.ok)
        out.failed.update(part.failed)
        out.seconds.update(part.seconds)
        out.order += part.order
    rank = {r: i for i, r in enumerate(cfg.roads)}
    out.order.sort(key=lambda k: rank[k.road])  # (stable: seeds and controllers in order)
    return out


def _collect(cfg: BenchmarkConfig, done: StudyRuns, levels: dict[str, float],
             res: BenchmarkResults) -> dict[tuple[str, int], dict[str, float]]:  # fmt: skip
    """The runs into ``res`` (the constant voltages ``levels`` as the passive curve); the
    bound's cost of each run on the bound's roads, by (road, seed)."""
    bound_roads = cfg.bound_roads or ()
    costs: dict[tuple[str, int], dict[str, float]] = {}
    for key, what in done.each():
        name, spec, seed = key.controller, key.road, key.seed
        if isinstance(what, Failure):
            for rn in _road_names(spec):
                res.failures.setdefault(name, {}).setdefault(rn, []).append(
                    f"seed {seed}: {what.reason}")  # fmt: skip
                if name not in levels:
                    res.runs.setdefault(name, {}).setdefault(rn, [])
            continue
        for rn, row in what.items():
            if name in levels:  # the passive curve: constant voltages 0 .. v_max
                res.curve.setdefault(rn, {}).setdefault(levels[name], []).append(
                    (row[cfg.comfort], row["tyre_load"]))  # fmt: skip
            else:
                res.runs.setdefault(name, {}).setdefault(rn, []).append(row)
            if spec in bound_roads:
                costs.setdefault((spec, seed), {})[name] = row["bound_cost"]
    return costs


def _step_indices(rows: dict[str, dict[str, float]], _key: RunKey) -> dict[str, dict[str, float]]:
    """A run's indices per reported road, without the seed (what the step check compares)."""
    return {road: {k: v for k, v in row.items() if k != "seed"} for road, row in rows.items()}


def _frequency_responses(cfg: BenchmarkConfig, car, built: dict, res: BenchmarkResults,
                         say: Callable[[str], None]) -> None:  # fmt: skip
    """Savaresi's frequency responses of the causal controllers and their band indices over
    passive, into ``res``."""
    from semiactive.studies.frequency import band_indices, default_frequencies, frequency_response

    f = default_frequencies(cfg.n_freqs)
    for name in cfg.causal:
        say(f"frequency response of {name} ({cfg.n_freqs} frequencies)")
        try:
            res.frequency[name] = frequency_response(built[name], f, vehicle=car,
                                                     damper=cfg.model, **cfg.loop())  # fmt: skip
        except SimulationError as exc:
            res.failures.setdefault(name, {}).setdefault("frequency", []).append(str(exc))
    if "passive" in res.frequency:
        ref = res.frequency["passive"]
        res.band = {n: band_indices(fr, ref) for n, fr in res.frequency.items()}


@contextlib.contextmanager
def _bound_solves(cfg: BenchmarkConfig, say: Callable[[str], None]):
    """The bound's worker processes (none without the bound): yields ``(submit, solved)``,
    ``submit(road, seed, starts)`` starting a solve and ``solved()`` giving ``(road, seed,
    solve)`` as each ends (``solve`` the reason as text where it failed). On the way out by an
    exception or an interrupt, the workers are ended in the middle of their solves."""
    futures: dict = {}
    with contextlib.ExitStack() as stack:
        pool = None
        if cfg.runs_bound:
            from semiactive.control.optimal import require_casadi
            from semiactive.core.interrupts import worker_pool

            require_casadi()
            pool = stack.enter_context(worker_pool(cfg.workers))

        def submit(spec: str, seed: int, starts: dict) -> None:
            assert pool is not None  # the workers start at the first submit
            fut = pool.submit(_bound_task, spec, seed, cfg.duration, cfg.car, cfg.model, starts)
            futures[fut] = (spec, seed)
            say(f"the bound on {spec}, seed {seed}: IPOPT from {', '.join(starts)} in a worker "
                f"process ({cfg.workers} in all)")  # fmt: skip

        def solved():
            for fut in cf.as_completed(futures):
                spec, seed = futures[fut]
                try:
                    yield spec, seed, fut.result()
                except (SimulationError, cf.process.BrokenProcessPool) as exc:
                    yield spec, seed, str(exc)

        yield submit, solved


def _check_bound(cfg: BenchmarkConfig, car, spec: str, seed: int, sol: dict | str,
                 causal: dict[str, float], res: BenchmarkResults) -> None:  # fmt: skip
    """One bound solve (or why it failed) into ``res``: replayed in the engine and checked
    against the optimiser's cost and the causal controllers' (``causal``: their costs on
    this road and seed); a bound that fails a check is a failure with its reason."""
    from semiactive.control.optimal import VoltageSchedule, replay_error
    from semiactive.sim.engine import simulate

    res.runs.setdefault(BOUND, {}).setdefault(spec, [])

    def fail(why: str) -> None:
        res.failures.setdefault(BOUND, {}).setdefault(spec, []).append(f"seed {seed}: {why}")

    if isinstance(sol, str):
        fail(sol)
        return
    try:
        replay = simulate(_make_road(spec, seed),
                          VoltageSchedule(tuple(np.ravel(sol["v"]).tolist()), sol["interval"],
                                          tuple(car.damper_names)),
                          duration=cfg.duration, dt=cfg.dt, vehicle=car,
                          damper=cfg.model)  # fmt: skip
    except SimulationError as exc:
        fail(f"its replay failed: {exc}")
        return
    row = _indices(replay, spec, seed, True)[spec]
    best = min(causal, key=lambda n: causal[n]) if causal else None
    error = replay_error(row["bound_cost"], sol["cost"])
    check = {
        "cost_model": sol["cost"],
        "cost_replayed": row["bound_cost"],
        "replay_error": error,
        "replay_ok": abs(error) <= REPLAY_TOLERANCE,
        "best_causal": best,
        "best_causal_cost": causal[best] if best else math.nan,
        "below_every_causal": (  # at or below: equal where the bound kept passive's 0 V start
            all(row["bound_cost"] <= c for c in causal.values()) if causal else None
        ),  # fmt: skip
        "compared_with": sorted(causal),
        "seconds": sol["seconds"],
        "iterations": sol["iterations"],
        "windows": sol["windows"],
        "starts": sol["starts"],
        "window_log": sol["window_log"],
    }
    res.bound[(spec, seed)] = check
    if not check["replay_ok"]:
        fail(f"its replay in the engine is {100 * error:+.2f} % off the optimiser's cost "
             f"(limit {100 * REPLAY_TOLERANCE:g} %)")  # fmt: skip
    elif best is not None and check["below_every_causal"] is False:
        fail(f"{best} ({causal[best]:.4g} m/s^2) is below the bound ({row['bound_cost']:.4g} "
             "m/s^2): IPOPT stopped at a poorer local optimum")  # fmt: skip
    else:
        res.runs[BOUND][spec].append(row)


def undefined_reason(place: str) -> str | None:
    """Why a value of ``benchmark.json`` at ``place`` is null (for
    :func:`~semiactive.io.files.strict_json`)."""
    if place.startswith("results."):
        return "every run of this controller on this road failed (see failures)"
    if place.endswith("best_causal_cost"):
        return "no causal controller ran on this road"
    return None


def _bound_settings() -> dict:
    """The settings of the bound's solves (the defaults of
    :func:`~semiactive.control.optimal.optimal_preview`)."""
    import inspect

    from semiactive.control.optimal import ACCEPTABLE, MAX_ITERATIONS, optimal_preview

    sig = inspect.signature(optimal_preview)
    keys = ("wk", "rho", "mu", "interval", "substeps", "window", "preview", "tol")
    return {**{k: sig.parameters[k].default for k in keys}, "max_iterations": MAX_ITERATIONS,
            **ACCEPTABLE}  # fmt: skip
