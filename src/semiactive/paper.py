"""The paper's experiment (section 4): adaptation stage, then bump / sine / C-grade tests.

A thin composition: car, damper, road, controllers, engine, metrics. Every controller runs the
whole 22 s timeline of :class:`~semiactive.roads.PaperRoad` (random road 0-11 s, then the test
profile (27)); the adaptive controllers adapt during 0-11 s and are then tested "using reached
parameters". The results are J1-J6 (30)-(33) per stage (Table 3), the estimates (Figs 4-5),
and the verdict on every claim of ``shared/docs/system.md`` section 7.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .adaptive import ESTIMATE_NAMES, AdaptiveController, AdaptiveGains, true_estimates
from .dampers import ModifiedLuGre, default_damper, load_damper
from .engine import SimulationError, SimulationResult, check_step, simulate
from .errors import InputError, check_nonnegative, check_positive, check_seed
from .hinf import HinfWeights
from .metrics import improvement
from .registry import CONTROLLERS, ControllerSetup
from .roads import PaperRoad
from .vehicles import QuarterCar

__all__ = [
    "PaperConfig",
    "PaperResults",
    "run_paper",
    "build_controllers",
    "CLAIMS",
    "DEFAULT_CONTROLLERS",
]

DEFAULT_CONTROLLERS = CONTROLLERS.names(tag="paper")
"""The controllers the experiment runs by default: those of the registry tagged ``paper``."""
STAGES = ("adaptation", "bump", "sine", "cgrade")

# The paper's claims (system.md section 7): (id, text, index, stage, claimed reduction % vs H-inf)
CLAIMS = (
    ("J1-bump", "reduces body displacement J1 vs H-inf on the bump", "J1", "bump", 35.3),
    ("J1-sine", "reduces body displacement J1 vs H-inf on the sine", "J1", "sine", 7.1),
    ("J1-cgrade", "reduces body displacement J1 vs H-inf on C-grade", "J1", "cgrade", 58.4),
    ("J6-bump", "reduces RMS voltage J6 vs H-inf on the bump", "J6", "bump", 10.4),
    ("J6-cgrade", "reduces RMS voltage J6 vs H-inf on C-grade", "J6", "cgrade", 6.4),
)


@dataclass(frozen=True)
class PaperConfig:
    """Everything the experiment depends on (SI units).

    Attributes
    ----------
    seed : int
        Seed of the random road stages.
    dt : float
        Engine step [s].
    car : QuarterCar
        The true car.
    damper : ModifiedLuGre
        The true damper (default: identified from the measured UTFSM data).
    controllers : tuple of str
        Which controllers to run: names of :data:`semiactive.registry.CONTROLLERS` or
        ``"package.module:ClassName"`` (default :data:`DEFAULT_CONTROLLERS`).
    car_offset, damper_offset : float
        Initial estimate errors of the adaptive controllers (0.15 = 15 % too high).
    gains : AdaptiveGains
    weights : HinfWeights
    adapt_until : float
        End of adaptation [s] (default: the end of the adaptation stage of (27)).
    """

    seed: int = 0
    dt: float = 1e-4
    car: QuarterCar = field(default_factory=QuarterCar)
    damper: ModifiedLuGre = field(default_factory=default_damper)
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    car_offset: float = 0.15
    damper_offset: float = 0.10
    gains: AdaptiveGains = field(default_factory=AdaptiveGains)
    weights: HinfWeights = field(default_factory=HinfWeights)
    adapt_until: float = PaperRoad.T_ADAPT_END

    def __post_init__(self) -> None:
        check_positive("dt", self.dt)
        check_nonnegative("adapt_until", self.adapt_until)
        object.__setattr__(self, "seed", check_seed("seed", self.seed))
        if not self.controllers:
            raise InputError("controllers: give at least one")
        for name in self.controllers:
            if not isinstance(name, str):
                raise InputError(f"controllers: {name!r} is not a name")
            CONTROLLERS.validate(name)
        if len(set(self.controllers)) != len(self.controllers):
            raise InputError(f"controllers: a name is repeated in {list(self.controllers)}")

    @classmethod
    def from_toml(cls, path, **overrides) -> PaperConfig:
        """Read a configuration file; unknown keys are errors. Layout::

        seed = 0
        dt = 1e-4
        controllers = ["passive", "hinf", "adaptive"]
        car_offset = 0.15
        damper_offset = 0.10
        adapt_until = 11.0
        [car]            # any of m1, m2, c, k1, k2
        [damper]         # sigma_a ... a0, v_max, or file = "params.toml"
        [gains]          # fields of AdaptiveGains
        [weights]        # fields of HinfWeights
        """
        from .io import read_toml

        data = read_toml(path)
        base = cls()
        kw = {}
        tables = {"car": QuarterCar, "gains": AdaptiveGains, "weights": HinfWeights}
        for key, value in data.items():
            if key in tables:
                if not isinstance(value, dict):
                    raise InputError(f"{path}: [{key}] must be a table")
                names = {f.name for f in fields(tables[key])}
                bad = set(value) - names
                if bad:
                    raise InputError(f"{path}: [{key}] has unknown key(s) {sorted(bad)}")
                kw[key] = replace(getattr(base, key), **value)
            elif key == "damper":
                if not isinstance(value, dict):
                    raise InputError(f"{path}: [damper] must be a table")
                if "file" in value:
                    kw[key] = load_damper(value["file"])
                else:
                    names = {f.name for f in fields(ModifiedLuGre)}
                    bad = set(value) - names
                    if bad:
                        raise InputError(f"{path}: [damper] has unknown key(s) {sorted(bad)}")
                    kw[key] = replace(base.damper, **value)
            elif key in {f.name for f in fields(cls)}:
                kw[key] = tuple(value) if key == "controllers" else value
            else:
                raise InputError(f"{path}: unknown key {key!r}")
        kw.update(overrides)
        try:
            return cls(**kw)
        except TypeError as exc:
            raise InputError(f"{path}: {exc}") from None

    def to_dict(self) -> dict:
        """JSON-ready configuration (names of the core issue for car and damper)."""
        return {
            "seed": self.seed,
            "dt": self.dt,
            "car": self.car.to_dict(),
            "damper": self.damper.to_dict(),
            "controllers": list(self.controllers),
            "car_offset": self.car_offset,
            "damper_offset": self.damper_offset,
            "adapt_until": self.adapt_until,
            "gains": self.gains.to_dict(),
            "weights": self.weights.__dict__.copy(),
        }


@dataclass
class PaperResults:
    """What :func:`run_paper` returns.

    ``runs``, ``table`` and ``estimates`` hold the controllers whose run succeeded; a run that
    failed is in ``failures`` (``{controller: one-line reason}``) and no claim uses it.
    """

    config: PaperConfig
    runs: dict[str, SimulationResult]
    table: dict  # table[controller][stage][J]
    estimates: dict  # estimates[controller][param] = {"initial", "final", "true"}
    claims: list  # dicts: controller, id, text, claimed, ours, holds
    hinf_gamma: float | None
    timings: dict
    failures: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """``results.json`` content."""
        from . import __version__

        cfg = self.config.to_dict()
        cfg["version"] = __version__
        if self.hinf_gamma is not None:
            cfg["hinf_gamma"] = self.hinf_gamma
        cfg["adaptive"] = {name: self.runs[name].controller.to_config() for name in self.estimates}
        return {
            "controllers": self.table,
            "estimates": self.estimates,
            "claims": self.claims,
            "failures": self.failures,
            "config": cfg,
        }


def build_controllers(cfg: PaperConfig, progress=None):
    """The controllers of the experiment, by name, and the H-infinity design's verified gamma
    (``None`` without ``hinf``): H-infinity designed on ``cfg.car``, the adaptive ones starting
    ``cfg.car_offset`` / ``cfg.damper_offset`` off."""
    ctrls, gamma = {}, None
    options = dict(car_offset=cfg.car_offset, damper_offset=cfg.damper_offset, gains=cfg.gains,
                   weights=cfg.weights, adapt_until=cfg.adapt_until)  # fmt: skip
    if progress:
        progress(f"building {', '.join(cfg.controllers)} ...")
    for name in cfg.controllers:
        ctrl = CONTROLLERS.build(ControllerSetup(name, cfg.car, cfg.damper, cfg.dt, options))
        key = ctrl.name if ":" in name else name  # a user's class: the name it gives itself
        if key in ctrls:
            raise InputError(f"controllers: two controllers are named {key!r}")
        ctrls[key] = ctrl
        if key == "hinf":
            gamma = getattr(ctrl, "gamma", None)
    return ctrls, gamma


def _voltage_off_time(res: SimulationResult, t0=PaperRoad.T_BUMP_END, t1=PaperRoad.T_SINE,
                      frac=0.05) -> float:  # fmt: skip
    """Time [s] after the bump's end until the voltage stays below 5 % of v_max (before the
    sine stage starts)."""
    m = (res.t > t0) & (res.t <= t1)
    on = np.flatnonzero(res.v[m] > frac * res.damper.v_max)
    return float(res.t[m][on[-1]] - t0) if on.size else 0.0


def _claim(controller, cid, text, claimed, claimed_text, ours, unit, holds, **extra) -> dict:
    """One claim as ``results.json`` holds it: numbers as numbers (``claimed`` is ``None`` where
    the paper gives a direction only), the units, the verdict."""
    return dict(controller=controller, id=cid, text=text, claimed=claimed,
                claimed_text=claimed_text, ours=ours, unit=unit, holds=bool(holds),
                **extra)  # fmt: skip


def claim_value_text(c: dict) -> str:
    """Our number of a claim as text (``"18.5 %"``, ``"0.655 s vs H-inf 0.786 s"``, ...)."""
    if c["ours"] is None or not math.isfinite(c["ours"]):
        return "n/a"
    if c["unit"] == "s":
        return f"{c['ours']:.3f} s vs H-inf {c['reference']:.3f} s"
    if "worst" in c:
        return f"worst {c['worst']} {c['ours']:.1f} % off"
    return f"{c['ours']:.1f} %"


def evaluate_claims(table, runs, estimates) -> list[dict]:
    """Every claim of system.md section 7, for every adaptive controller: our number and
    whether it holds (direction of the claim reproduced). Reductions are in % against
    H-infinity (:func:`~semiactive.metrics.improvement`; negative = worse)."""
    out = []
    if "hinf" not in table:
        return out
    for name in estimates:
        for cid, text, j, stage, claimed in CLAIMS:
            ours = improvement(table["hinf"][stage][j], table[name][stage][j])
            out.append(_claim(name, cid, text, claimed, f"{claimed:.1f} %", ours, "%",
                              ours > 0))  # fmt: skip
        for stage in ("bump", "sine", "cgrade"):
            ours = improvement(table["hinf"][stage]["J4"], table[name][stage]["J4"])
            out.append(_claim(name, f"J4-{stage}",
                              f"body acceleration J4 gets worse vs H-inf ({stage})", None,
                              "worse (negative)", ours, "%", ours < 0))  # fmt: skip
        ta, th = _voltage_off_time(runs[name]), _voltage_off_time(runs["hinf"])
        out.append(_claim(name, "voltage-cut",
                          "cuts the voltage as soon as the bump's displacement is absorbed "
                          f"(time after {PaperRoad.T_BUMP_END} s until v stays < 5 % v_max), "
                          "sooner than H-inf", None, "sooner than H-inf", ta, "s", ta < th,
                          reference=th))  # fmt: skip
        for group, names in (("quarter-car", ESTIMATE_NAMES[:5]), ("damper", ESTIMATE_NAMES[5:])):
            errs = {n: abs(estimates[name][n]["final"] / estimates[name][n]["true"] - 1)
                    for n in names}  # fmt: skip
            worst = max(errs, key=errs.get)
            out.append(_claim(name, f"converge-{group}",
                              f"{group} estimates converge to their true values (Figs 4-5; "
                              "within 5 % at the end of adaptation)", 5.0,
                              "within 5 %", 100 * errs[worst], "%", errs[worst] <= 0.05,
                              worst=worst))  # fmt: skip
    return out


def run_paper(cfg: PaperConfig | None = None,
              progress: Callable[[str], None] | None = None) -> PaperResults:  # fmt: skip
    """Run the paper's experiment.

    Parameters
    ----------
    cfg : PaperConfig, optional
    progress : callable, optional
        Called with one line of text as each step starts and ends.
    """
    cfg = cfg or PaperConfig()
    road = PaperRoad(seed=cfg.seed)
    stages = road.stages()
    check_step(cfg.car, (cfg.damper,), cfg.dt)  # the same for every controller: fail at once
    ctrls, gamma = build_controllers(cfg, progress)
    truth = dict(zip(ESTIMATE_NAMES, true_estimates(cfg.car, cfg.damper), strict=True))
    runs, table, estimates, timings, failures = {}, {}, {}, {}, {}
    for i, (name, ctrl) in enumerate(ctrls.items(), 1):
        t0 = time.perf_counter()
        try:
            res = simulate(road, ctrl, duration=PaperRoad.PAPER_DURATION, dt=cfg.dt,
                           vehicle=cfg.car, damper=cfg.damper)  # fmt: skip
        except SimulationError as exc:
            failures[name] = str(exc)
            if progress:
                progress(f"[{i}/{len(ctrls)}] {name}: {exc}")
            continue
        timings[name] = time.perf_counter() - t0
        if progress:
            progress(f"[{i}/{len(ctrls)}] {name}: {PaperRoad.PAPER_DURATION} s simulated in "
                     f"{timings[name]:.2f} s")  # fmt: skip
        runs[name] = res
        table[name] = {stage: res.indices[stage] for stage in stages}
        if isinstance(ctrl, AdaptiveController):
            k_end = int(np.searchsorted(res.t, cfg.adapt_until, side="right")) - 1
            init = dict(zip(ESTIMATE_NAMES, ctrl.initial_estimates(), strict=True))
            estimates[name] = {n: {"initial": float(init[n]),
                                   "final": float(res.record[n][k_end]),
                                   "true": float(truth[n])} for n in ESTIMATE_NAMES}  # fmt: skip
    claims = evaluate_claims(table, runs, estimates)
    return PaperResults(cfg, runs, table, estimates, claims, gamma, timings, failures)
