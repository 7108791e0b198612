"""The fronts of the bound: the best comfort a semi-active damper can buy at each level of body
displacement and of tyre load, and where every controller lies against them.

Each front is traced by weighted sums: the bound (:func:`~semiactive.control.optimal.
optimal_preview`) minimises ``comfort^2 + w * other^2`` for a series of weights ``w``, where
``comfort`` is J4 (``rms x2''``, (33)) on the paper's test stages and the Wk-weighted ``a_w`` on
the benchmark's roads, and ``other`` the body displacement (``mu`` times the mean square of
``x2``, so J1 (30) over the same run) or the tyre load (``rho`` times the mean square of ``g``
times the dynamic tyre load over the static one). The weights are :data:`WEIGHT_FACTORS` times
passive's ratio ``comfort^2 / other^2`` on the same road, so that factor 1 weighs both alike at
passive. The points run from the comfort bound (factor 0) to the displacement or tyre-load
bound.

Every point is a checked bound solve, replayed in the engine (a point that fails a check is
drawn hollow and never used for a statement):

1. its voltages replayed in the engine reproduce its weighted cost within
   :data:`~semiactive.studies.benchmark.REPLAY_TOLERANCE` (0.5 %);
2. its weighted cost is at or below every causal controller's and every constant voltage's on
   the same road, with the same weight;
3. halving the control interval and the step changes its weighted cost by less than
   :data:`REFINE_TOLERANCE` (1 %), the finer problem solved from the coarse voltages.

After the grid, up to :data:`CORNER_POINTS` points are added one at a time between the two
checked points on either side of passive's comfort, where the targets are decided.

Each point after the first starts from 0 V, from the previous point's voltages (a warm start
along the front) and from the voltage of the causal law with the lowest weighted cost; the
first from 0 V, ``v_max / 2`` and that law's.

**Roads.** ``paper-bump``, ``paper-sine`` and ``paper-cgrade`` are the paper's test stages (27)
on their own, from rest (:meth:`~semiactive.models.roads.PaperRoad.stage_road`, for the
stage's length: 3, 5 and 3 s; C-grade the paper's realisation of ``seed``). The controllers
are run on the same stage roads from rest; the adaptive ones, which need the adaptation stage,
are also placed from the paper's whole timeline with a settling gap before the bump
(``PaperRoad(settle=...)``), at their stage's indices. Any other name is a road of
:func:`~semiactive.models.roads.make_road` run for ``duration``.

**Targets.** On the paper's stages the region of the paper's targets
(:data:`~semiactive.studies.paper.TARGETS`): J4 at or below passive's and J1 below a factor of
H-infinity's (0.9 on the bump and C-grade, 1 on the sine), both from the runs from rest; on the
benchmark's roads the same with ``a_w`` for J4. On the tyre-load fronts: comfort and tyre load
both at or below passive's. A checked point of the front inside a region shows that a damper
history reaching it exists; the bound knows the road in advance, so no causal controller need
reach it. No point inside does not prove the region empty: the bound is a local optimum of a
discretised problem, weighted sums find only the convex part of a front, and the windows are
receding.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from semiactive.core.errors import InputError, SimulationError, check_positive, check_seed
from semiactive.studies.scaffold import NameMessages, StudyConfig, check_controllers, check_count

__all__ = [
    "FRONTS",
    "PAPER_CASES",
    "REFINE_TOLERANCE",
    "WEIGHT_FACTORS",
    "FrontConfig",
    "FrontResults",
    "case_road",
    "run_fronts",
    "trace_front",
]

FRONTS = {"displacement": ("J1", "mu"), "tyre": ("tyre_load", "rho")}
"""Each front's second index and the bound's weight that buys it (:func:`~semiactive.control.
optimal.optimal_preview`'s ``mu`` [1/s^4] or ``rho`` [-])."""
PAPER_CASES = ("paper-bump", "paper-sine", "paper-cgrade")
"""The paper's test stages as roads of their own, from rest."""
DEFAULT_ROADS = (*PAPER_CASES, "iso-C", "bump")
WEIGHT_FACTORS = (0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
"""The weights of a front's points, in units of passive's ``comfort^2 / other^2``."""
REFINE_TOLERANCE = 0.01
"""Check 3: halving the interval and the step may change a point's cost by less than 1 %."""
CORNER_POINTS = 3
"""Points added where a front crosses passive's comfort (:attr:`FrontConfig.corner_points`)."""
CONSTANT_VOLTAGES = (0.5, 1.0, 2.5, 5.0)
"""[V] The constant voltages every point is checked against (0 V is passive)."""
TARGET_FACTORS = {"paper-bump": 0.9, "paper-sine": 1.0, "paper-cgrade": 0.9}
"""The factor on H-infinity's J1 in the paper's targets (:data:`~semiactive.studies.paper.
TARGETS`); 0.9 on every other road."""
TIMELINE = ("adaptive", "adaptive-smooth")
"""The controllers also placed from the paper's whole timeline (they adapt on its first stage)."""


CONTROLLER_MESSAGES = NameMessages(
    empty="controllers: give at least one", repeated="controllers: a name is repeated in {names}"
)


def _default_controllers() -> tuple[str, ...]:
    from semiactive.studies.benchmark import BOUND, default_controllers

    return tuple(n for n in default_controllers("quarter") if n != BOUND)


@dataclass(frozen=True)
class FrontConfig(StudyConfig):
    """What the fronts depend on (SI units).

    Attributes
    ----------
    roads : tuple of str
        ``paper-bump``, ``paper-sine``, ``paper-cgrade`` and roads of :func:`~semiactive.models.
        roads.make_road` (default :data:`DEFAULT_ROADS`).
    fronts : tuple of str
        Keys of :data:`FRONTS`.
    seed : int
        Seed of the random roads (and of the paper's C-grade realisation).
    duration : float
        [s] of the roads other than the paper's stages.
    factors : tuple of float
        :data:`WEIGHT_FACTORS`: the points of each front.
    settle : float
        [s] The settling gap of the paper's timeline the adaptive controllers are placed from.
    controllers : tuple of str
        The controllers placed against the fronts (default: the benchmark's, without the
        bound); every point is also checked against them.
    refine : bool
        Check 3 at every point (it doubles the solve).
    corner_points : int
        Points added, one at a time, between the checked points on either side of passive's
        comfort (the geometric mean of their factors; a quarter of the next factor after 0),
        where the front's targets are decided (default :data:`CORNER_POINTS`).
    workers : int or None
        Processes the fronts are traced in (default: one per core, at most the fronts).
    damper : ModifiedLuGre or None
        The damper (lag-free modified LuGre, as the bound needs; default: the identified one).
    damper_file : str or None
        The parameter file ``damper`` was read from (recorded).
    dt : float
        Engine step [s] of every run and replay (a divisor of the bound's 2 ms interval).
    """

    roads: tuple[str, ...] = DEFAULT_ROADS
    fronts: tuple[str, ...] = tuple(FRONTS)
    seed: int = 1
    duration: float = 2.0
    factors: tuple[float, ...] = WEIGHT_FACTORS
    settle: float = 2.0
    controllers: tuple[str, ...] = field(default_factory=_default_controllers)
    refine: bool = True
    corner_points: int = CORNER_POINTS
    workers: int | None = None
    damper: Any = None
    damper_file: str | None = None
    dt: float = 1e-4
    RECORDED: ClassVar[tuple[str, ...]] = ("roads", "fronts", "seed", "duration", "factors",
                                           "settle", "controllers", "refine", "corner_points",
                                           "damper", "dt")  # fmt: skip

    def __post_init__(self) -> None:
        from semiactive.models.roads import make_road

        self._set("seed", check_seed("seed", self.seed))
        check_positive("duration", self.duration)
        check_positive("dt", self.dt)  # a divisor of the bound's interval: run_fronts checks
        for spec in self.roads:
            if spec.startswith("paper-"):
                if spec not in PAPER_CASES:
                    raise InputError(f"roads: {spec!r} is not one of the paper's stages "
                                     f"{', '.join(PAPER_CASES)}")  # fmt: skip
            else:
                make_road(spec, self.seed)
        if not self.roads:
            raise InputError("roads: give at least one")
        bad = [f for f in self.fronts if f not in FRONTS]
        if bad or not self.fronts:
            raise InputError(f"fronts: give some of {', '.join(FRONTS)}, got {list(self.fronts)}")
        factors = tuple(float(f) for f in self.factors)
        if (len(factors) < 2 or not all(math.isfinite(f) and f >= 0 for f in factors)
                or list(factors) != sorted(set(factors))):  # fmt: skip
            raise InputError(f"factors: at least two distinct weights >= 0 in increasing order, "
                             f"got {list(self.factors)}")  # fmt: skip
        self._set("factors", factors)
        self._set("controllers", check_controllers(self.controllers, CONTROLLER_MESSAGES))
        if "optimal-preview" in self.controllers:
            raise InputError("controllers: optimal-preview is the bound the fronts are made "
                             "of, not a controller to place against them")  # fmt: skip
        for name in ("roads", "fronts"):
            got = getattr(self, name)
            if len(set(got)) < len(got):
                raise InputError(f"{name}: a name is repeated in {list(got)}")
        if "passive" not in self.controllers or "hinf" not in self.controllers:
            raise InputError("controllers: the fronts' targets need passive and hinf among them")
        if self.workers is not None:
            self._set("workers", check_count(self.workers, 1, "workers: a whole number >= 1"))
        self._set("corner_points", check_count(self.corner_points, 0,
                                               "corner_points: a whole number >= 0"))  # fmt: skip
        if self.damper is not None:
            from semiactive.models.dampers import ModifiedLuGre

            if not isinstance(self.damper, ModifiedLuGre) or self.damper.coil_tau != 0:
                raise InputError(f"{self.damper_file or 'damper'}: the fronts' bound needs the "
                                 "modified LuGre damper without coil lag")  # fmt: skip

    def paper_config(self, **kw):
        """The :class:`~semiactive.studies.paper.PaperConfig` the controllers are built with
        (the paper's car, this damper, no held-out seeds), with ``kw`` on top."""
        from semiactive.studies.paper import PaperConfig

        more = {} if self.damper is None else {"damper": self.damper}
        return PaperConfig(controllers=self.controllers, heldout_seeds=(), dt=self.dt,
                           **more, **kw)  # fmt: skip


def case_road(spec: str, seed: int, duration: float):
    """``(road, duration [s], wk, comfort index)`` of a front's road: a paper stage on its own
    from rest (J4, unweighted) or a road of ``make_road`` (``a_w``, Wk-weighted)."""
    from semiactive.models.roads import PaperRoad, make_road

    if spec in PAPER_CASES:
        stage = spec.removeprefix("paper-")
        paper = PaperRoad(seed=seed)
        t0, t1 = paper.stages()[stage]
        return paper.stage_road(stage), t1 - t0, False, "J4"
    return make_road(spec, seed), duration, True, "a_w"


def _indices(res, wk: bool, window: str = "all",
             span: tuple[float, float] = (-math.inf, math.inf)) -> dict[str, float]:  # fmt: skip
    """The indices a front is drawn in: ``comfort`` (J4 or ``a_w``), J1, ``tyre_load``, J6 (and
    J4 and ``a_w``), over the run's index window ``window``, which spans ``span`` [s]."""
    from semiactive.analysis.metrics import standard_indices

    row = standard_indices(res, *span)
    js = res.indices[window]
    return {"comfort": float(row["a_w"] if wk else js["J4"]), "J1": float(js["J1"]),
            "tyre_load": float(row["tyre_load"]), "J6": float(js["J6"]),
            "J4": float(js["J4"]), "a_w": float(row["a_w"])}  # fmt: skip


def _weights(key: str, weight: float) -> dict[str, float]:
    """The bound's ``rho`` and ``mu`` with ``weight`` on ``key``."""
    return {"rho": weight if key == "rho" else 0.0, "mu": weight if key == "mu" else 0.0}


def _cost(res, wk: bool, key: str, weight: float) -> float:
    """The bound's weighted cost of an engine run (:func:`~semiactive.control.optimal.
    bound_cost`)."""
    from semiactive.control.optimal import bound_cost

    w = _weights(key, weight)
    return bound_cost(res, wk=wk, rho=w["rho"], mu=w["mu"])


def _other_term(res, wk: bool, key: str) -> float:
    """The mean square the weight ``key`` multiplies in the bound's cost of ``res``."""
    return _cost(res, wk, key, 1.0) ** 2 - _cost(res, wk, key, 0.0) ** 2


def trace_front(spec: str, front: str, cfg: FrontConfig,
                progress: Callable[[str], None] | None = None) -> dict:  # fmt: skip
    """One front on one road (see the module docstring): the controllers' runs and indices,
    then the bound at each weight, replayed and checked. Returns a plain dict (what
    :class:`FrontResults` keeps under ``fronts[(road, front)]``)."""
    from semiactive.control.controllers import ConstantVoltage
    from semiactive.control.optimal import optimal_preview, replay_error, voltage_per_interval
    from semiactive.sim.engine import simulate
    from semiactive.studies.benchmark import REPLAY_TOLERANCE
    from semiactive.studies.paper import build_controllers

    say = progress or (lambda _m: None)
    start = time.perf_counter()
    road, duration, wk, comfort = case_road(spec, cfg.seed, cfg.duration)
    index, key = FRONTS[front]
    pcfg = cfg.paper_config()
    car, damper = pcfg.car, pcfg.damper
    ctrls: dict[str, Any] = dict(build_controllers(pcfg)[0])
    ctrls.update({f"constant {v:g} V": ConstantVoltage(v) for v in CONSTANT_VOLTAGES})
    runs, failures = {}, {}
    for name, ctrl in ctrls.items():
        try:
            runs[name] = simulate(road, ctrl, duration=duration, vehicle=car, damper=damper,
                                  **pcfg.loop())  # fmt: skip
        except SimulationError as exc:
            if name in ("passive", "hinf"):  # the weights' scale, the regions: no front
                raise SimulationError(exc.outcome, f"{name} on {spec}: {exc}", t=exc.t) from None
            failures[name] = str(exc)
    ref = _cost(runs["passive"], wk, key, 0.0) ** 2 / _other_term(runs["passive"], wk, key)
    causal = [n for n in runs if not n.startswith("constant") and n != "passive"
              and np.any(runs[n].voltages > 0)]  # fmt: skip

    def solve(factor: float, previous: np.ndarray | None) -> tuple[dict, np.ndarray | None]:
        """One checked point at ``factor``, warm-started from ``previous`` (None: from
        ``v_max / 2``): the point and its voltages (None where the solve failed)."""
        weight = factor * ref
        costs = {n: _cost(r, wk, key, weight) for n, r in runs.items()}
        w = _weights(key, weight)
        best = min(causal, key=costs.__getitem__) if causal else None
        starts: dict[str, Any] = {"passive": 0.0}
        starts.update({"half": "half"} if previous is None else {"previous": previous})
        if best is not None:
            r = runs[best]
            starts[best] = voltage_per_interval(r.t[:-1], r.voltages[:-1], duration)
        point: dict[str, Any] = {"factor": factor, "weight": weight}
        try:
            b = optimal_preview(road, duration, vehicle=car, damper=damper, wk=wk,
                                starts=starts, rho=w["rho"], mu=w["mu"])  # fmt: skip
            replay = simulate(road, b.controller(), duration=duration, vehicle=car,
                              damper=damper, dt=cfg.dt)  # fmt: skip
        except SimulationError as exc:
            point.update(ok=False, failure=str(exc))
            say(f"{spec}, {front}: factor {factor:g} failed: {exc}")
            return point, None
        replayed = _cost(replay, wk, key, weight)
        error = replay_error(replayed, b.cost)
        point.update(_indices(replay, wk), cost_model=b.cost, cost_replayed=replayed,
                     replay_error=error, replay_ok=abs(error) <= REPLAY_TOLERANCE,
                     best_causal=best, best_causal_cost=costs[best] if best else math.nan,
                     below_every_causal=all(replayed <= c for c in costs.values()),
                     seconds=b.solve_seconds, iterations=b.iterations,
                     best_start=[e["best"] for e in b.window_log])  # fmt: skip
        if cfg.refine:
            try:
                fine = optimal_preview(road, duration, vehicle=car, damper=damper, wk=wk,
                                       interval=b.interval / 2, substeps=2,
                                       starts={"coarse": np.repeat(b.v, 2, axis=0)},
                                       rho=w["rho"], mu=w["mu"])  # fmt: skip
                point.update(refine_error=replay_error(fine.cost, b.cost),
                             refine_seconds=fine.solve_seconds)  # fmt: skip
                point["refine_ok"] = bool(abs(point["refine_error"]) < REFINE_TOLERANCE)
            except SimulationError as exc:
                point.update(refine_ok=False, refine_failure=str(exc))
        point["ok"] = bool(point["replay_ok"] and point["below_every_causal"]
                           and point.get("refine_ok", True))  # fmt: skip
        say(f"{spec}, {front}: factor {factor:g}: {comfort} {point['comfort']:.4g} m/s^2, "
            f"{index} {point[index]:.4g} ({'checked' if point['ok'] else 'FAILED a check'}, "
            f"{b.solve_seconds:.0f} s)")  # fmt: skip
        return point, b.v

    points: list[dict] = []
    voltages: dict[float, np.ndarray] = {}
    previous = None
    for factor in cfg.factors:
        point, v = solve(factor, previous)
        points.append(point)
        if v is not None:
            voltages[factor] = previous = v
    # then towards where the front crosses passive's comfort: the factor between the last
    # checked point at or below it and the next one above it (where the targets are decided)
    limit = _indices(runs["passive"], wk)["comfort"]
    for _ in range(cfg.corner_points):
        ok = sorted((p for p in points if p.get("ok")), key=lambda p: p["factor"])
        pair = next(((a, b) for a, b in zip(ok, ok[1:], strict=False)
                     if a["comfort"] <= limit < b["comfort"]), None)  # fmt: skip
        if pair is None:
            break
        fa, fb = pair[0]["factor"], pair[1]["factor"]
        point, v = solve(math.sqrt(fa * fb) if fa > 0 else fb / 4, voltages[fa])
        point["corner"] = True
        points.append(point)
        if v is None or not point.get("ok"):  # the same pair again: the same point
            break
        voltages[point["factor"]] = v
    points.sort(key=lambda p: p["factor"])
    return {"road": spec, "front": front, "duration": duration, "wk": wk, "comfort": comfort,
            "index": index, "weight": key, "reference_weight": ref, "points": points,
            "controllers": {n: _indices(r, wk) for n, r in runs.items()},
            "failures": failures, "seconds": time.perf_counter() - start}  # fmt: skip


def timeline_points(cfg: FrontConfig) -> tuple[dict, dict]:
    """The adaptive controllers among ``cfg.controllers`` (and passive and H-infinity, to
    compare) on the paper's whole timeline with ``cfg.settle`` s of settling before the bump:
    ``({stage road: {name: indices}}, {name: failure})``, the indices over each stage."""
    from semiactive.control.adaptive import AdaptiveController
    from semiactive.models.roads import PaperRoad
    from semiactive.sim.engine import simulate
    from semiactive.studies.paper import build_controllers

    pcfg = cfg.paper_config(settle=cfg.settle)
    ctrls = build_controllers(pcfg)[0]
    names = [n for n, c in ctrls.items()
             if isinstance(c, AdaptiveController) or n in ("passive", "hinf")]  # fmt: skip
    road = PaperRoad(seed=cfg.seed, settle=cfg.settle)
    out: dict[str, dict] = {s: {} for s in PAPER_CASES if s in cfg.roads}
    failures = {}
    for name in names:
        try:
            res = simulate(road, ctrls[name], duration=PaperRoad.PAPER_DURATION, vehicle=pcfg.car,
                           damper=pcfg.damper, **pcfg.loop())  # fmt: skip
        except SimulationError as exc:
            failures[name] = str(exc)
            continue
        for spec in out:
            stage = spec.removeprefix("paper-")
            out[spec][name] = _indices(res, False, stage, road.stages()[stage])
    return out, failures


@dataclass
class FrontResults:
    """What :func:`run_fronts` returns.

    Attributes
    ----------
    config : FrontConfig
    fronts : dict
        ``{(road, front): trace}``, each trace as :func:`trace_front` returns it.
    timeline : dict
        ``{paper stage road: {controller: indices}}`` from the paper's settled timeline
        (:func:`timeline_points`).
    failures : dict
        ``{what: reason}`` of the fronts and runs that failed.
    seconds : float
        Wall time [s].
    """

    config: FrontConfig
    fronts: dict = field(default_factory=dict)
    timeline: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)
    seconds: float = math.nan

    def region(self, spec: str, front: str) -> dict:
        """The target region of one front (see the module docstring): ``comfort`` at most
        ``comfort_limit`` and the front's index below ``index_limit`` (at or below on the
        tyre-load front), with what they come from."""
        tr = self.fronts[(spec, front)]
        ctl = tr["controllers"]
        if front == "displacement":
            factor = TARGET_FACTORS.get(spec, 0.9)
            return {"comfort_limit": ctl["passive"]["comfort"], "comfort_of": "passive",
                    "index_limit": factor * ctl["hinf"]["J1"],
                    "index_of": f"{factor:g} x hinf", "strict": True}  # fmt: skip
        return {"comfort_limit": ctl["passive"]["comfort"], "comfort_of": "passive",
                "index_limit": ctl["passive"]["tyre_load"], "index_of": "passive",
                "strict": False}  # fmt: skip

    def inside(self, spec: str, front: str, row: dict) -> bool:
        """Whether indices ``row`` lie in the front's target region."""
        r = self.region(spec, front)
        index = FRONTS[front][0]
        below = row[index] < r["index_limit"] if r["strict"] else row[index] <= r["index_limit"]
        return bool(row["comfort"] <= r["comfort_limit"] and below)

    def verdict(self, spec: str, front: str) -> dict:
        """Whether the region is reached on one front: by the bound's checked points (and the
        lowest index among them at comfort at or below the limit), and by which controllers
        (from rest; and from the paper's timeline)."""
        tr = self.fronts[(spec, front)]
        index = FRONTS[front][0]
        r = self.region(spec, front)
        ok = [p for p in tr["points"] if p.get("ok")]
        at_comfort = [p for p in ok if p["comfort"] <= r["comfort_limit"]]
        best = min(at_comfort, key=lambda p: p[index]) if at_comfort else None
        return {
            **r,
            "index": index,
            "checked_points": len(ok),
            "points": len(tr["points"]),
            "bound_reaches": any(self.inside(spec, front, p) for p in ok),
            "bound_points_inside": [p["factor"] for p in ok if self.inside(spec, front, p)],
            "bound_least_index_at_comfort": best[index] if best else math.nan,
            "bound_least_index_factor": best["factor"] if best else math.nan,
            "controllers_inside": sorted(n for n, row in tr["controllers"].items()
                                         if self.inside(spec, front, row)),
            "timeline_inside": sorted(n for n, row in self.timeline.get(spec, {}).items()
                                      if self.inside(spec, front, row)),
        }  # fmt: skip

    def paper_targets(self) -> list[dict]:
        """Each of the paper's targets (:data:`~semiactive.studies.paper.TARGETS`) on the
        stages traced: the controllers that meet it alone (from rest), and whether the bound's
        displacement front meets it together with J4 at or below passive's (for J6, among the
        front's checked points inside the J4-J1 region)."""
        from semiactive.studies.paper import TARGETS

        out = []
        for tid, text, j, stage, ref, factor in TARGETS:
            spec = f"paper-{stage}"
            if j is None or (spec, "displacement") not in self.fronts:
                continue
            tr = self.fronts[(spec, "displacement")]
            ctl = tr["controllers"]
            limit = factor * ctl[ref][j]
            alone = sorted(n for n, row in ctl.items() if not n.startswith("constant")
                           and (row[j] <= limit if j == "J4" else row[j] < limit))  # fmt: skip
            v = self.verdict(spec, "displacement")
            inside = [
                p for p in tr["points"] if p.get("ok") and self.inside(spec, "displacement", p)
            ]
            if j == "J6":
                joint = any(p["J6"] < limit for p in inside)
            else:
                joint = v["bound_reaches"]
            out.append({"id": tid, "text": text, "road": spec, "limit": limit,
                        "met_alone_by": alone, "bound_meets_with_J4_and_J1": bool(joint),
                        "bound_least_J1_at_J4": v["bound_least_index_at_comfort"],
                        "J1_limit": v["index_limit"]})  # fmt: skip
        return out

    def to_json(self) -> dict:
        """Everything as plain JSON: the configuration, each front's points and controllers,
        its verdict, the paper's targets and the wall times."""
        fronts = []
        for (spec, front), tr in self.fronts.items():
            fronts.append({**tr, "verdict": self.verdict(spec, front)})
        return {"config": self.config.to_dict(), "fronts": fronts,
                "timeline": self.timeline, "paper_targets": self.paper_targets(),
                "failures": self.failures, "seconds": self.seconds,
                "solve_seconds": sum(p.get("seconds", 0.0) + p.get("refine_seconds", 0.0)
                                     for tr in self.fronts.values()
                                     for p in tr["points"])}  # fmt: skip


_PROGRESS: list = []
"""In a worker process: the queue its fronts report their points to (:func:`_report_to`)."""


def _report_to(queue) -> None:
    """A worker's initializer: report progress to ``queue``."""
    _PROGRESS[:] = [queue]


def _front_task(spec: str, front: str, cfg: FrontConfig) -> dict:
    """One front in a worker process, each point reported to the calling process's queue
    (warnings such as the damper's envelope are left to the calling process, which runs the
    same controllers on the paper's timeline)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return trace_front(spec, front, cfg, _PROGRESS[0].put if _PROGRESS else None)


def run_fronts(cfg: FrontConfig | None = None,
               progress: Callable[[str], None] | None = None) -> FrontResults:  # fmt: skip
    """Every front of ``cfg`` (see the module docstring), one per worker process at a time,
    while this process places the adaptive controllers from the paper's timeline; a front that
    fails is recorded in ``failures`` with its reason."""
    import concurrent.futures as cf
    import multiprocessing
    import queue as queues

    from semiactive.control.optimal import DEFAULT_INTERVAL, check_replay_step, require_casadi
    from semiactive.core.interrupts import usable_cores, worker_pool

    cfg = cfg or FrontConfig()
    require_casadi()
    check_replay_step(DEFAULT_INTERVAL, cfg.dt)
    say = progress or (lambda _m: None)
    start = time.perf_counter()
    res = FrontResults(cfg)
    tasks = [(spec, front) for spec in cfg.roads for front in cfg.fronts]
    workers = min(cfg.workers or usable_cores(), len(tasks))
    said: Any = multiprocessing.Queue()  # the workers' progress, one line per point

    def tell() -> None:
        while True:
            try:
                say(said.get_nowait())
            except queues.Empty:
                return

    with worker_pool(workers, _report_to, (said,)) as pool:
        futures = {pool.submit(_front_task, spec, front, cfg): (spec, front)
                   for spec, front in tasks}  # fmt: skip
        say(f"{len(tasks)} fronts of {len(cfg.factors)} points in {workers} worker processes")
        if any(s in PAPER_CASES for s in cfg.roads):
            say("the adaptive controllers on the paper's timeline ...")
            res.timeline, failed = timeline_points(cfg)
            res.failures.update({f"{n} on the paper's timeline": why for n, why in failed.items()})
        pending = set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=0.5, return_when=cf.FIRST_COMPLETED)
            tell()
            for fut in done:
                spec, front = futures[fut]
                try:
                    tr = fut.result()
                except (InputError, RuntimeError, cf.process.BrokenProcessPool) as exc:
                    res.failures[f"{front} front on {spec}"] = str(exc)  # (SimulationError too)
                    say(f"the {front} front on {spec} failed: {exc}")
                    continue
                res.fronts[(spec, front)] = tr
                res.failures.update({f"{n} on {spec} ({front} front)": why
                                     for n, why in tr["failures"].items()})  # fmt: skip
                ok = sum(bool(p.get("ok")) for p in tr["points"])
                say(f"the {front} front on {spec}: {ok} of {len(tr['points'])} points checked, "
                    f"{tr['seconds']:.0f} s")  # fmt: skip
    tell()  # what the workers said last (their queue's feeders are flushed as they end)
    said.close()
    res.fronts = {k: res.fronts[k] for k in tasks if k in res.fronts}
    res.seconds = time.perf_counter() - start
    return res
