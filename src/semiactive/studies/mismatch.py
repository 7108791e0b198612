"""Controllers on a plant that is not their model.

Every controller is designed (or, for the adaptive ones, starts) on the modified LuGre model
identified from the rig data (:func:`~semiactive.models.dampers.default_damper`). Here the plant is
different: by default the damper model that predicts held-out rig data best
(:func:`identified_plant`, Bouc-Wen after Spencer et al. 1997, shipped as package data), with a
5 ms coil lag, and every sensor the controllers read is noisy (:data:`SENSOR_NOISE`). Each
controller runs the same road twice, matched (plant = its model, exact sensors) and
mismatched, and the change of each index is reported.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import ClassVar

from semiactive.analysis.metrics import standard_indices_by_window
from semiactive.control.registry import CONTROLLERS, ControllerSetup
from semiactive.core.errors import check_nonnegative, check_seed
from semiactive.models.dampers import DamperModel, damper_record, default_damper, load_damper
from semiactive.models.roads import PaperRoad, check_road_covers, make_road
from semiactive.models.vehicles import QuarterCar
from semiactive.sim.engine import simulate
from semiactive.studies.frequency import build_controller
from semiactive.studies.scaffold import (
    NameMessages,
    RunKey,
    StudyConfig,
    check_controllers,
    check_names,
    check_timeline,
    run_every,
)
from semiactive.studies.step_error import LoopSettings, StepError, estimate_step_error, first_seeds

__all__ = [
    "COIL_LAG",
    "PLANT_FILE",
    "SENSOR_NOISE",
    "MismatchConfig",
    "MismatchResults",
    "identified_plant",
    "mismatch_markdown",
    "run_mismatch",
]

COIL_LAG = 0.005
"""Time constant [s] of the plant's coil (the RD-1005-3's current amplifier and coil)."""
SENSOR_NOISE = {
    "x1": 1e-4,  # m: wheel and body positions (LVDT / laser), 0.1 mm
    "x2": 1e-4,
    "x1_dot": 5e-3,  # m/s: velocities (integrated accelerometers), 5 mm/s
    "x2_dot": 5e-3,
    "d": 1e-4,  # m: the road under the wheel (a preview sensor), 0.1 mm
    "stroke": 1e-4,  # m: damper stroke (LVDT), 0.1 mm
    "stroke_dot": 5e-3,  # m/s: stroke velocity, 5 mm/s
    "f_meas": 10.0,  # N: load cell, 1 % of 1 kN
    "x2_ddot": 0.05,  # m/s^2: body accelerometer
}
"""Standard deviation of the white noise on each measurement (SI units), one value per sample
of the 1e-4 s engine step: of the order of automotive sensors behind a 1 kHz anti-alias
filter."""
PLANT_FILE = "utfsm_best.toml"
"""Package data: the best model of ``semiactive identify --dataset utfsm --model all``."""
PAPER_INDICES = ("J1", "J4", "J6")
ROAD_INDICES = ("a_w", "tyre_load")


def identified_plant(coil_lag: float = COIL_LAG) -> DamperModel:
    """The shipped best-by-held-out-data damper model (:data:`PLANT_FILE`) with a coil lag."""
    from importlib.resources import files

    d = load_damper(files("semiactive") / "data" / PLANT_FILE)
    return replace(d, coil_tau=check_nonnegative("coil_lag", coil_lag))


CONTROLLER_MESSAGES = NameMessages(empty="mismatch: give at least one controller",
                                   repeated="mismatch: a controller is named twice")  # fmt: skip
ROAD_MESSAGES = NameMessages(empty="mismatch: give at least one road",
                             repeated="mismatch: a road is named twice",
                             not_a_name="mismatch: road {name!r} is not a name")  # fmt: skip


@dataclass(frozen=True)
class MismatchConfig(StudyConfig, LoopSettings):
    """What the mismatch study runs; besides these, the control loop and the step check of
    :class:`~semiactive.studies.step_error.LoopSettings` (every run, matched and mismatched,
    repeated at ``dt / 2``).

    Attributes
    ----------
    controllers : tuple of str
        Registry names (default: the paper's and the benchmark's).
    roads : tuple of str
        ``paper`` (its bump, sine and C-grade stages: J1, J4, J6) and any road of ``simulate``
        (``a_w`` and tyre load over the run).
    seed : int
    duration : float
        [s] of the roads other than ``paper``.
    dt : float
        Integration step [s] (and by default the controllers' period).
    plant : DamperModel, optional
        Default :func:`identified_plant`.
    sensor_noise : dict
        Default :data:`SENSOR_NOISE`; ``{}`` for exact sensors.
    damper : DamperModel, optional
        The controllers' model: what they are built for, and the matched plant (default
        :func:`~semiactive.models.dampers.default_damper`; a model they can be built for,
        :func:`~semiactive.models.dampers.check_damper_for`).
    damper_file : str, optional
        The parameter file ``damper`` was read from (recorded in the results).
    """

    controllers: tuple[str, ...] = CONTROLLERS.names(tag="paper") + CONTROLLERS.names(
        tag="benchmark"
    )
    roads: tuple[str, ...] = ("paper", "iso-C", "bump")
    seed: int = 0
    duration: float = 4.0
    dt: float = 1e-4
    plant: DamperModel | None = None
    sensor_noise: dict = field(default_factory=lambda: dict(SENSOR_NOISE))
    damper: DamperModel = field(default_factory=default_damper)
    damper_file: str | None = None
    RECORDED: ClassVar[tuple[str, ...]] = ("controllers", "roads", "seed", "duration", "dt",
                                           *LoopSettings.LOOP_FIELDS)  # fmt: skip

    def __post_init__(self) -> None:
        self._set("seed", check_seed("seed", self.seed))
        check_controllers(self.controllers, CONTROLLER_MESSAGES, self.damper,
                          self.damper_file or "damper")  # fmt: skip
        check_names(self.roads, ROAD_MESSAGES)
        check_timeline(self.roads, self.duration, self.dt)
        for spec in self.roads:
            if spec != "paper":
                check_road_covers(make_road(spec), self.duration)
        self.check_loop(min(_duration(self, spec) for spec in self.roads))


@dataclass
class MismatchResults:
    """``table[controller][road][index] = {"matched", "mismatched", "change"}`` (change in %
    of the matched value, positive = larger); ``failures[controller][road]`` = reason."""

    config: MismatchConfig
    plant: DamperModel
    table: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)
    step: StepError | None = None
    seconds: float = 0.0

    def to_json(self) -> dict:
        from semiactive.models.dampers import model_name

        return {
            "table": self.table,
            "failures": self.failures,
            "plant": {"model": model_name(self.plant), **self.plant.to_dict()},
            "damper": damper_record(self.config.damper, self.config.damper_file),
            "sensor_noise": self.config.sensor_noise,
            "config": self.config.to_dict(),
            "step_error": None if self.step is None else self.step.to_dict(),
            "seconds": self.seconds,
        }  # fmt: skip


def _duration(cfg: MismatchConfig, spec: str) -> float:
    return PaperRoad.PAPER_DURATION if spec == "paper" else cfg.duration


def _step_groups(both: tuple[dict, dict], key: RunKey) -> dict[str, dict[str, float]]:
    """A road's matched and mismatched indices as the step check's groups."""
    return {f"{key.road} {case}": ix for case, ix in zip(CASES, both, strict=True)}


CASES = ("matched", "mismatched")


def _indices(result, spec: str) -> dict:
    if spec == "paper":
        return {f"{stage}-{j}": float(result.indices[stage][j])
                for stage in ("bump", "sine", "cgrade") for j in PAPER_INDICES}  # fmt: skip
    row = standard_indices_by_window(result, {"run": (0.0, float(result.t[-1]))})["run"]
    return {k: float(row[k]) for k in ROAD_INDICES}


def run_mismatch(cfg: MismatchConfig | None = None,
                 progress: Callable[[str], None] | None = None) -> MismatchResults:  # fmt: skip
    """Run every controller matched and mismatched on every road (see the module docstring)."""
    cfg = cfg or MismatchConfig()
    say = progress or (lambda _msg: None)
    start = time.perf_counter()
    car, model = QuarterCar(), cfg.damper
    plant = cfg.plant if cfg.plant is not None else identified_plant()
    out = MismatchResults(cfg, plant)
    ctrls = {n: build_controller(ControllerSetup(n, car, model, cfg.control_period))
             for n in cfg.controllers}  # fmt: skip

    def both(ctrl, road, key: RunKey, half: bool = False) -> tuple[dict, dict]:
        if not half:
            say(f"{key.controller} on {key.road}: matched and mismatched ...")
        loop, duration = cfg.loop(half), _duration(cfg, key.road)
        a = simulate(road, ctrl, duration=duration, vehicle=car, damper=model, **loop)
        b = simulate(road, ctrl, duration=duration, vehicle=car, damper=plant,
                     sensor_noise=cfg.sensor_noise, noise_seed=cfg.seed, **loop)  # fmt: skip
        return _indices(a, key.road), _indices(b, key.road)

    def road_of(spec: str, seed: int):
        return PaperRoad(seed=seed) if spec == "paper" else make_road(spec, seed)

    done = run_every(ctrls, cfg.roads, both, seeds=lambda _spec: (cfg.seed,), make_road=road_of)
    if cfg.step_check:
        say(f"step check: every run again at dt / 2 = {cfg.dt / 2:g} s")
        out.step = estimate_step_error(
            done, ctrls, lambda c, road, key: both(c, road, key, half=True), _step_groups,
            dt=cfg.dt, control_dt=cfg.control_period, make_road=road_of, sample=first_seeds,
            tolerance=cfg.step_tolerance)  # fmt: skip
    for name in cfg.controllers:  # in the order of the controllers, then of the roads
        for spec in cfg.roads:
            key = RunKey(name, spec, cfg.seed)
            if key in done.failed:
                out.failures.setdefault(name, {})[spec] = done.failed[key].reason
            if key not in done.ok:
                continue
            ia, ib = done.ok[key]
            out.table.setdefault(name, {})[spec] = {
                k: {"matched": ia[k], "mismatched": ib[k],
                    "change": 100.0 * (ib[k] / ia[k] - 1.0) if ia[k] else math.nan}
                for k in ia
            }  # fmt: skip
    out.seconds = time.perf_counter() - start
    return out


def mismatch_markdown(res: MismatchResults) -> str:
    """Per road, a table of each controller's indices matched -> mismatched (change %)."""
    lines = []
    for spec in res.config.roads:
        names = [n for n in res.config.controllers if spec in res.table.get(n, {})]
        if not names:
            continue
        keys = list(res.table[names[0]][spec])
        lines += [f"### {spec}", "", "| controller | " + " | ".join(keys) + " |",
                  "|---" * (len(keys) + 1) + "|"]  # fmt: skip
        for n in names:
            cells = []
            for k in keys:
                c = res.table[n][spec][k]
                ch = "n/a" if not math.isfinite(c["change"]) else f"{c['change']:+.1f} %"
                a, b = (f"{c[case]:.4g}" + ("" if res.step is None else
                                                 res.step.mark(n, f"{spec} {case}", k))
                        for case in CASES)  # fmt: skip
                cells.append(f"{a} -> {b} ({ch})")
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        lines.append("")
    for n, by in res.failures.items():
        for spec, why in by.items():
            lines.append(f"- {n} on {spec} failed: {why}")
    if res.step is not None:
        lines += ["", res.step.sentence()]
        lines += res.step.failure_lines()
    return "\n".join(lines)
