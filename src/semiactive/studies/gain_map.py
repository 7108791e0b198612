"""When semi-active control pays: the bound's and the best causal law's comfort gain over
passive, mapped over the damper's un-energised force, its voltage authority and the car.

Each map is a grid of two scale factors on the identified car and damper (:data:`MAPS`):

* ``friction-viscous``: the damper's 0 V friction (``sigma_a`` and ``sigma_1`` of (2), so its
  yield force ``sigma_a / a0`` and its bristle damping together) and its 0 V viscous term
  ``sigma_2``, the voltage terms unchanged;
* ``authority``: the voltage authority (``sigma_0`` and ``sigma_b``, what a volt adds) and the
  whole un-energised force (``sigma_a``, ``sigma_1``, ``sigma_2`` together);
* ``mass-spring``: the body mass ``m2`` and the suspension spring ``k2``, the damper as
  identified.

In every cell: passive's comfort, the best causal law's (the lowest among the laws of
:data:`CAUSAL`) and the bound's (:func:`~semiactive.control.optimal.optimal_preview` with
``wk=False``: it minimises J4 = ``rms x2''`` (33), the paper's comfort index), and the gains
``1 - J4 / J4_passive``. The causal laws run as one Monte Carlo study per map and road whose
vehicles are the cells (:func:`~semiactive.studies.sweep.run_sweep`, ``[vary]`` given run by
run with ``values``), on Dask or in this process; like every sweep, the laws are designed for
the identified car and damper and drive the cell's (so on the ``mass-spring`` map the
model-based laws drive a car they were not designed for, and the force-tracking laws invert the
identified damper everywhere). The bound is solved per cell in worker processes from 0 V and
``v_max / 2``, replayed in the engine and checked: its replay within 0.5 % of its cost and at
or below passive and the best causal law of its cell (passive only where no law ran); a cell
that fails a check has no bound gain (NaN, with its reason).
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from semiactive.core.errors import InputError, SimulationError, check_positive, check_seed
from semiactive.studies.scaffold import StudyConfig, check_count

__all__ = ["CAUSAL", "MAPS", "GainMapConfig", "GainMaps", "cell_plant", "run_gain_maps"]

MAPS: dict[str, tuple[tuple[str, tuple[str, ...]], tuple[str, tuple[str, ...]]]] = {
    "friction-viscous": (("0 V friction (sigma_a, sigma_1)", ("sigma_a", "sigma_1")),
                         ("0 V viscous (sigma_2)", ("sigma_2",))),
    "authority": (("voltage authority (sigma_0, sigma_b)", ("sigma_0", "sigma_b")),
                  ("0 V force (sigma_a, sigma_1, sigma_2)", ("sigma_a", "sigma_1", "sigma_2"))),
    "mass-spring": (("body mass m2", ("m2",)), ("spring k2", ("k2",))),
}  # fmt: skip
"""Each map's two axes: a label and the parameters its scale factor multiplies."""
DAMPER_SCALES = (0.1, 0.3, 0.6, 1.0, 1.5)
"""The scale factors of a damper axis (1: as identified)."""
CAR_SCALES = (0.7, 0.85, 1.0, 1.15, 1.3)
"""The scale factors of a car axis (1: the paper's car)."""
CAUSAL = ("skyhook-onoff", "skyhook", "groundhook", "hybrid", "add", "sh-add", "lqr-clipped",
          "hinf")  # fmt: skip
"""The causal laws of the maps (each runs in the sweep's batch engine)."""


@dataclass(frozen=True)
class GainMapConfig(StudyConfig):
    """What the maps depend on (SI units).

    Attributes
    ----------
    maps : tuple of str
        Keys of :data:`MAPS`.
    roads : tuple of str
        Roads of :func:`~semiactive.models.roads.make_road` (default ISO C and the bump).
    seed : int
        Seed of a random road.
    duration : float
        [s] of each run (the bound in receding windows of 2 s with 0.5 s preview).
    damper_scales, car_scales : tuple of float
        The grid of a damper axis and of a car axis.
    controllers : tuple of str
        The causal laws (:data:`CAUSAL`), all run in the sweep's batch engine.
    scheduler : str or None
        The sweep's: None an embedded Dask cluster, ``"inline"`` this process, or
        ``tcp://HOST:PORT``.
    workers : int or None
        Processes of the bound's solves and of an embedded cluster (default: the cores).
    bound : bool
        Solve the bound in every cell (without it only the causal gains).
    dt : float
        Engine step [s].
    """

    maps: tuple[str, ...] = tuple(MAPS)
    roads: tuple[str, ...] = ("iso-C", "bump")
    seed: int = 1
    duration: float = 2.0
    damper_scales: tuple[float, ...] = DAMPER_SCALES
    car_scales: tuple[float, ...] = CAR_SCALES
    controllers: tuple[str, ...] = CAUSAL
    scheduler: str | None = None
    workers: int | None = None
    bound: bool = True
    dt: float = 1e-4
    RECORDED: ClassVar[tuple[str, ...]] = ("maps", "roads", "seed", "duration", "damper_scales",
                                           "car_scales", "controllers", "bound", "dt")  # fmt: skip

    def __post_init__(self) -> None:
        from semiactive.models.roads import make_road
        from semiactive.studies.sweep import BATCH_CONTROLLERS, check_scheduler

        self._set("seed", check_seed("seed", self.seed))
        check_positive("duration", self.duration)
        check_positive("dt", self.dt)
        bad = [m for m in self.maps if m not in MAPS]
        if bad or not self.maps or len(set(self.maps)) < len(self.maps):
            raise InputError(f"maps: give some of {', '.join(MAPS)}, each once, got "
                             f"{list(self.maps)}")  # fmt: skip
        if not self.roads or len(set(self.roads)) < len(self.roads):
            raise InputError(f"roads: give at least one, each once, got {list(self.roads)}")
        for spec in self.roads:
            make_road(spec, self.seed)
        for name in ("damper_scales", "car_scales"):
            got = tuple(float(x) for x in getattr(self, name))
            if (len(got) < 2 or not all(math.isfinite(x) and x > 0 for x in got)
                    or len(set(got)) < len(got)):  # fmt: skip
                raise InputError(f"{name}: at least two distinct scale factors > 0, got "
                                 f"{list(got)}")  # fmt: skip
            self._set(name, got)
        slow = [c for c in self.controllers if c not in BATCH_CONTROLLERS or c == "passive"]
        if slow or not self.controllers:
            raise InputError(f"controllers: causal laws of the sweep's batch engine other than "
                             f"passive, got {list(self.controllers)}")  # fmt: skip
        check_scheduler(self.scheduler)
        if self.workers is not None:
            self._set("workers", check_count(self.workers, 1, "workers: a whole number >= 1"))

    def axes(self, name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The scale factors of map ``name``'s x and y axes."""
        scales = self.car_scales if name == "mass-spring" else self.damper_scales
        return scales, scales


def cell_plant(name: str, sx: float, sy: float, car=None, damper=None):
    """``(car, damper, values)`` of one cell of map ``name``: the identified (or given) car and
    damper with the x axis's parameters times ``sx`` and the y axis's times ``sy``; ``values``
    the parameters changed (name -> value, SI units)."""
    from semiactive.models.dampers import default_damper
    from semiactive.models.parameters import with_plant_parameters
    from semiactive.models.vehicles import QuarterCar

    car = QuarterCar() if car is None else car
    damper = default_damper() if damper is None else damper
    (_, px), (_, py) = MAPS[name]
    values = {}
    for params, scale in ((px, sx), (py, sy)):
        for p in params:
            base = getattr(car, p) if hasattr(car, p) else getattr(damper, p)
            values[p] = float(base) * scale
    new_car, new_damper = with_plant_parameters(car, damper, values, f"map {name}")
    return new_car, new_damper, values


def _cells(cfg: GainMapConfig, name: str) -> list[tuple[float, float]]:
    xs, ys = cfg.axes(name)
    return [(x, y) for x in xs for y in ys]


def _bound_cell(name: str, spec: str, sx: float, sy: float, cfg: GainMapConfig) -> dict:
    """One cell's bound (in a worker process): solved, replayed, with passive's J4 there."""
    import warnings

    from semiactive.control.optimal import bound_cost, optimal_preview, replay_error
    from semiactive.control.registry import make_controller
    from semiactive.models.roads import make_road
    from semiactive.sim.engine import simulate

    car, damper, _ = cell_plant(name, sx, sy)
    road = make_road(spec, cfg.seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the envelope's, said once by the calling process
        try:
            passive = simulate(road, make_controller("passive"), duration=cfg.duration,
                               dt=cfg.dt, vehicle=car, damper=damper)  # fmt: skip
            b = optimal_preview(road, cfg.duration, vehicle=car, damper=damper, wk=False,
                                starts={"passive": 0.0, "half": "half"})  # fmt: skip
            replay = simulate(road, b.controller(), duration=cfg.duration, dt=cfg.dt,
                              vehicle=car, damper=damper)  # fmt: skip
        except SimulationError as exc:
            return {"failure": str(exc)}
    j4 = bound_cost(replay, wk=False)
    return {"passive": float(passive.indices["all"]["J4"]), "bound_model": b.cost,
            "bound": j4, "replay_error": replay_error(j4, b.cost),
            "seconds": b.solve_seconds, "iterations": b.iterations,
            "best_start": b.window_log[0]["best"] if b.window_log else None}  # fmt: skip


def _sweep_cells(cfg: GainMapConfig, name: str, spec: str, folder: Path) -> dict:
    """Passive and the causal laws in every cell of one map on one road, as one sweep (the
    cells its runs): ``{controller: J4 per cell}`` (NaN where a run failed) and the failures."""
    from semiactive.studies.study import Study
    from semiactive.studies.sweep import load_table, run_sweep

    cells = _cells(cfg, name)
    columns: dict[str, list[float]] = {}
    for sx, sy in cells:
        for p, v in cell_plant(name, sx, sy)[2].items():
            columns.setdefault(p, []).append(v)
    study = Study.from_dict({
        "sweep": {"controllers": ["passive", *cfg.controllers], "road": spec,
                  "duration": cfg.duration, "dt": cfg.dt, "runs": len(cells), "seed": cfg.seed,
                  "step_check": False, "chunk": len(cells)},
        "vary": {p: {"values": v} for p, v in columns.items()},
    })  # fmt: skip
    rep = run_sweep(study, folder, scheduler=cfg.scheduler, workers=cfg.workers)
    out: dict[str, list] = {c: [math.nan] * len(cells) for c in study.controllers}
    if rep.failed:  # a task that failed (not a run): no cell has its laws
        return {"J4": out, "failures": [f"the sweep of map {name} on {spec}: {why}"
                                        for why in rep.failed.values()]}  # fmt: skip
    t = load_table(study, folder).to_pydict()
    failures = []
    for ctrl, run, status, reason, j4 in zip(t["controller"], t["run"], t["status"], t["reason"],
                                             t["all.J4"], strict=True):  # fmt: skip
        if status == "ok":
            out[ctrl][run] = float(j4)
        else:
            failures.append(f"{ctrl} in cell {cells[run]}: {reason}")
    return {"J4": out, "failures": failures}


@dataclass
class GainMaps:
    """What :func:`run_gain_maps` returns.

    Attributes
    ----------
    config : GainMapConfig
    maps : dict
        ``{(map, road): {"cells": [(sx, sy)], "passive": [J4], "best_causal": [J4],
        "best_law": [name], "laws": {law: [J4]}, "bound": [J4 or NaN], "bound_cells": [dict],
        "failures": [text]}}``, the cells in the order x outer, y inner.
    seconds, bound_seconds : float
        Wall time [s], and the bound's solve time summed over the cells.
    """

    config: GainMapConfig
    maps: dict = field(default_factory=dict)
    seconds: float = math.nan
    bound_seconds: float = 0.0

    def gains(self, name: str, spec: str) -> dict[str, np.ndarray]:
        """``bound`` and ``causal``: ``1 - J4 / J4_passive`` per cell, shape (x, y) (NaN where
        it is undefined: a failed run or a bound that failed a check)."""
        m = self.maps[(name, spec)]
        xs, ys = self.config.axes(name)
        passive = np.array(m["passive"], dtype=float)

        def grid(v) -> np.ndarray:
            return (1.0 - np.array(v, dtype=float) / passive).reshape(len(xs), len(ys))

        return {"bound": grid(m["bound"]), "causal": grid(m["best_causal"])}

    def to_json(self) -> dict:
        out = []
        for (name, spec), m in self.maps.items():
            g = self.gains(name, spec)
            out.append({"map": name, "road": spec, "x": MAPS[name][0][0], "y": MAPS[name][1][0],
                        "x_scales": list(self.config.axes(name)[0]),
                        "y_scales": list(self.config.axes(name)[1]), **m,
                        "bound_gain": g["bound"].tolist(),
                        "causal_gain": g["causal"].tolist()})  # fmt: skip
        return {"config": self.config.to_dict(), "maps": out, "seconds": self.seconds,
                "bound_seconds": self.bound_seconds}  # fmt: skip


def run_gain_maps(cfg: GainMapConfig | None = None,
                  progress: Callable[[str], None] | None = None) -> GainMaps:  # fmt: skip
    """Every map of ``cfg`` on every road (see the module docstring): the causal laws as one
    sweep per map and road, then the bound in every cell in worker processes."""
    import concurrent.futures as cf

    from semiactive.core.interrupts import usable_cores, worker_pool
    from semiactive.studies.sweep import check_sweep_requirements

    cfg = cfg or GainMapConfig()
    check_sweep_requirements(cfg.scheduler)  # before any work
    if cfg.bound:
        from semiactive.control.optimal import DEFAULT_INTERVAL, check_replay_step, require_casadi

        require_casadi()
        check_replay_step(DEFAULT_INTERVAL, cfg.dt)
    say = progress or (lambda _m: None)
    start = time.perf_counter()
    res = GainMaps(cfg)
    with tempfile.TemporaryDirectory(prefix="semiactive-maps-") as tmp:
        for name in cfg.maps:
            for spec in cfg.roads:
                say(f"map {name} on {spec}: {len(_cells(cfg, name))} cells, passive and "
                    f"{len(cfg.controllers)} laws in a sweep ...")  # fmt: skip
                got = _sweep_cells(cfg, name, spec, Path(tmp) / f"{name}-{spec}")
                laws = {c: got["J4"][c] for c in cfg.controllers}
                cells = _cells(cfg, name)
                best = []
                for i in range(len(cells)):
                    ran = {c: v[i] for c, v in laws.items() if math.isfinite(v[i])}
                    best.append(min(ran, key=ran.__getitem__) if ran else None)
                res.maps[(name, spec)] = {
                    "cells": cells, "passive": got["J4"]["passive"],
                    "best_causal": [laws[b][i] if b else math.nan for i, b in enumerate(best)],
                    "best_law": best, "laws": laws, "bound": [math.nan] * len(cells),
                    "bound_cells": [{} for _ in cells], "failures": got["failures"]}  # fmt: skip
    if cfg.bound:
        jobs = [(name, spec, i, sx, sy) for (name, spec) in res.maps
                for i, (sx, sy) in enumerate(res.maps[(name, spec)]["cells"])]  # fmt: skip
        workers = min(cfg.workers or usable_cores(), len(jobs))
        say(f"the bound in {len(jobs)} cells, in {workers} worker processes ...")
        with worker_pool(workers) as pool:
            futures = {pool.submit(_bound_cell, name, spec, sx, sy, cfg): (name, spec, i)
                       for name, spec, i, sx, sy in jobs}  # fmt: skip
            for n_done, fut in enumerate(cf.as_completed(futures), 1):
                name, spec, i = futures[fut]
                m = res.maps[(name, spec)]
                try:
                    cell = fut.result()
                except cf.process.BrokenProcessPool as exc:
                    cell = {"failure": f"its worker process ended: {exc}"}
                except (InputError, RuntimeError) as exc:  # (SimulationError is one)
                    cell = {"failure": f"{type(exc).__name__}: {exc}"}
                m["bound_cells"][i] = cell
                res.bound_seconds += cell.get("seconds", 0.0)
                why = _bound_check(cell, m["passive"][i], m["best_causal"][i])
                if why is None:
                    m["bound"][i] = cell["bound"]
                else:
                    cell["check_failed"] = why
                    m["failures"].append(f"the bound in cell {m['cells'][i]}: {why}")
                if n_done % 10 == 0 or n_done == len(jobs):
                    say(f"the bound: {n_done} of {len(jobs)} cells")
    res.seconds = time.perf_counter() - start
    return res


def _bound_check(cell: dict, passive: float, best_causal: float) -> str | None:
    """Why a cell's bound is not a result (None: it is): it failed, its replay is more than
    :data:`~semiactive.studies.benchmark.REPLAY_TOLERANCE` (0.5 %) off its cost (or not
    finite), there is no passive run to compare
    it with, or it is above passive's or the best causal law's J4 (IPOPT's poorer local
    optimum). Where no causal law ran in the cell, it is compared with passive only."""
    from semiactive.studies.benchmark import REPLAY_TOLERANCE

    if "failure" in cell:
        return cell["failure"]
    if not abs(cell["replay_error"]) <= REPLAY_TOLERANCE:
        return (f"its replay is {100 * cell['replay_error']:+.2f} % off its cost (limit "
                f"{100 * REPLAY_TOLERANCE:g} %)")  # fmt: skip
    if not math.isfinite(passive):
        return "passive has no J4 in this cell: nothing to compare the bound with"
    if not cell["bound"] <= passive:
        return f"its J4 {cell['bound']:.4g} is above passive's {passive:.4g} m/s^2"
    if math.isfinite(best_causal) and not cell["bound"] <= best_causal:
        return f"its J4 {cell['bound']:.4g} is above the best causal law's {best_causal:.4g}"
    return None
