"""The paper's experiment (section 4): adaptation stage, then bump / sine / C-grade tests.

A thin composition: car, damper, road, controllers, engine, metrics. Every controller runs the
whole 22 s timeline of :class:`~semiactive.models.roads.PaperRoad` (random road 0-11 s, then the
test
profile (27)); the adaptive controllers adapt during 0-11 s and are then tested "using reached
parameters". The results are J1-J6 (30)-(33) per stage (Table 3), the estimates (Figs 4-5),
and the verdict on every claim of the paper's sections 4 and 5 (:data:`CLAIMS`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import ClassVar

import numpy as np

from semiactive.analysis.metrics import improvement
from semiactive.control.adaptive import (
    ESTIMATE_NAMES,
    AdaptiveController,
    AdaptiveGains,
    true_estimates,
)
from semiactive.control.hinf import HinfWeights
from semiactive.control.registry import CONTROLLERS, ControllerSetup
from semiactive.core.errors import InputError, check_nonnegative, check_positive, check_seed
from semiactive.models.dampers import ModifiedLuGre, damper_for, damper_parameters, default_damper
from semiactive.models.roads import PaperRoad
from semiactive.models.vehicles import QuarterCar
from semiactive.sim.engine import SimulationResult, check_step, simulate
from semiactive.studies.frequency import build_controller
from semiactive.studies.scaffold import (
    Failure,
    NameMessages,
    RunKey,
    StudyConfig,
    check_controllers,
    run_every,
)
from semiactive.studies.step_error import LoopSettings, StepError

__all__ = [
    "PaperConfig",
    "PaperResults",
    "run_paper",
    "build_controllers",
    "CLAIMS",
    "DEFAULT_CONTROLLERS",
    "HELDOUT_SEEDS",
    "TARGETS",
    "TUNING_SEEDS",
    "evaluate_targets",
]

DEFAULT_CONTROLLERS = CONTROLLERS.names(tag="paper")
"""The controllers the experiment runs by default: those of the registry tagged ``paper``."""
STAGES = ("adaptation", "bump", "sine", "cgrade")
TUNING_SEEDS = tuple(range(8))
"""Road seeds the adaptive gains and ``adaptive-smooth``'s voltage penalty were chosen on."""
HELDOUT_SEEDS = tuple(range(8, 16))
"""Road seeds never used for tuning: the targets and claims are reported on them as pass
fractions (``results.json["heldout"]``)."""

# The paper's claims (its sections 4-5): (id, text, index, stage, claimed reduction % vs H-inf)
CLAIMS = (
    ("J1-bump", "reduces body displacement J1 vs H-inf on the bump", "J1", "bump", 35.3),
    ("J1-sine", "reduces body displacement J1 vs H-inf on the sine", "J1", "sine", 7.1),
    ("J1-cgrade", "reduces body displacement J1 vs H-inf on C-grade", "J1", "cgrade", 58.4),
    ("J6-bump", "reduces RMS voltage J6 vs H-inf on the bump", "J6", "bump", 10.4),
    ("J6-cgrade", "reduces RMS voltage J6 vs H-inf on C-grade", "J6", "cgrade", 6.4),
)


CONTROLLER_MESSAGES = NameMessages(
    empty="controllers: give at least one", repeated="controllers: a name is repeated in {names}"
)


@dataclass(frozen=True)
class PaperConfig(StudyConfig, LoopSettings):
    """Everything the experiment depends on (SI units); besides these, the control loop and the
    step check of :class:`~semiactive.studies.step_error.LoopSettings` (``step_check``: every
    controller also at ``dt / 2`` with the same period, Table 3's step uncertainty).

    Attributes
    ----------
    seed : int
        Seed of the random road stages.
    dt : float
        Integration step [s] (and by default the controllers' period).
    car : QuarterCar
        The true car.
    damper : ModifiedLuGre
        The true damper (default: identified from the measured UTFSM data), of the modified
        LuGre model: the experiment is built on it.
    controllers : tuple of str
        Which controllers to run: names of :data:`semiactive.control.registry.CONTROLLERS` or
        ``"package.module:ClassName"`` (default :data:`DEFAULT_CONTROLLERS`).
    car_offset, damper_offset : float
        Initial estimate errors of the adaptive controllers (0.15 = 15 % too high).
    gains : AdaptiveGains
    weights : HinfWeights
    adapt_until : float
        End of adaptation [s] (default: the end of the adaptation stage of (27)).
    heldout_seeds : tuple of int
        Seeds the claims and :data:`TARGETS` are also checked on, as pass fractions (default
        :data:`HELDOUT_SEEDS`; empty: not run). Needs ``passive`` and ``hinf``.
    settle : float
        Settling gap [s] of a second run of every controller (``PaperRoad(settle=...)``): the
        bump from rest instead of with the random road's left-over motion (0: not run).
    damper_file : str, optional
        The parameter file ``damper`` was read from (recorded in :meth:`to_dict`).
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
    heldout_seeds: tuple[int, ...] = HELDOUT_SEEDS
    settle: float = 2.0
    damper_file: str | None = None
    RECORDED: ClassVar[tuple[str, ...]] = (
        "seed", "dt", "car", "damper", "controllers", "car_offset", "damper_offset",
        "adapt_until", "gains", "weights", "heldout_seeds", "tuning_seeds",
        *LoopSettings.LOOP_FIELDS, "settle")  # fmt: skip

    def __post_init__(self) -> None:
        check_positive("dt", self.dt)
        check_nonnegative("adapt_until", self.adapt_until)
        self._set("seed", check_seed("seed", self.seed))
        if isinstance(self.heldout_seeds, str | bytes) or not hasattr(self.heldout_seeds,
                                                                       "__iter__"):  # fmt: skip
            raise InputError(f"heldout_seeds must be a list of seeds, got {self.heldout_seeds!r}")
        seeds = tuple(check_seed("heldout_seeds", x) for x in self.heldout_seeds)
        self._set("heldout_seeds", seeds)
        from semiactive.models.roads import PAPER_DURATION
        from semiactive.sim.timegrid import is_whole_steps

        if not is_whole_steps(PAPER_DURATION, self.dt):  # else its last stage is cut short
            raise InputError(f"dt = {self.dt:g} s: the paper's {PAPER_DURATION:g} s timeline "
                             f"is not a whole number of steps of {self.dt:g} s; choose a dt "
                             "that divides it, e.g. 1e-4 s")  # fmt: skip
        self.check_loop(PAPER_DURATION)
        PaperRoad(settle=self.settle)  # checks the gap
        check_controllers(self.controllers, CONTROLLER_MESSAGES, self.damper,
                          self.damper_file or "damper", needs_lugre="the paper's experiment "
                          "(its estimates' true values, Fig 3's rig identification)")  # fmt: skip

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
        [damper]         # sigma_a ... a0, v_max; or file = "params.toml" (and these on top)
        [gains]          # fields of AdaptiveGains
        [weights]        # fields of HinfWeights
        """
        from semiactive.io.files import read_toml

        data = read_toml(path)
        if "damper" in data and "damper" in overrides:
            raise InputError(f"{path}: [damper] and --damper both give the damper; give one")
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
                    file = value["file"]
                    if not isinstance(file, str):
                        raise InputError(f"{path}: [damper] file must be a path, got {file!r}")
                    more = {k: v for k, v in value.items() if k != "file"}
                    kw[key] = damper_for(file, more, prefix=f"{path}: [damper] file:")
                    kw["damper_file"] = file
                else:
                    names = set(damper_parameters(ModifiedLuGre))
                    bad = set(value) - names
                    if bad:
                        raise InputError(f"{path}: [damper] has unknown key(s) {sorted(bad)}")
                    kw[key] = replace(base.damper, **value)
            elif key in {f.name for f in fields(cls)} - {"damper_file"}:
                listed = key in ("controllers", "heldout_seeds") and isinstance(value, list)
                kw[key] = tuple(value) if listed else value
            else:
                raise InputError(f"{path}: unknown key {key!r}")
        kw.update(overrides)
        try:
            return cls(**kw)
        except TypeError as exc:
            raise InputError(f"{path}: {exc}") from None

    @property
    def tuning_seeds(self) -> tuple[int, ...]:
        """The seeds the adaptive gains were tuned on (:data:`TUNING_SEEDS`)."""
        return TUNING_SEEDS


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
    targets: dict = field(default_factory=dict)  # targets[controller] = evaluate_targets(...)
    half_step: dict | None = None  # table at dt/2: half_step[controller][stage][J]
    step: StepError | None = None  # the step check: the table against half_step
    settled: dict | None = None  # {"settle", "carried_over", "table"}: the settling gap's runs
    heldout: dict | None = None  # pass fractions over cfg.heldout_seeds (see run_paper)

    def to_json(self) -> dict:
        """``results.json`` content."""
        from semiactive.core.version import __version__

        cfg = self.config.to_dict()
        cfg["version"] = __version__
        if self.hinf_gamma is not None:
            cfg["hinf_gamma"] = self.hinf_gamma
        cfg["adaptive"] = {name: _controller_of(self.runs[name]).to_config()
                           for name in self.estimates}  # fmt: skip
        return {
            "controllers": self.table,
            "estimates": self.estimates,
            "claims": self.claims,
            "targets": self.targets,
            "failures": self.failures,
            "half_step": self.half_step,
            "step_error": None if self.step is None else self.step.to_dict(),
            "settled": self.settled,
            "heldout": self.heldout,
            "config": cfg,
        }


def _controller_of(res: SimulationResult):
    """The controller a run was driven by (every run of the experiment has one)."""
    assert res.controller is not None
    return res.controller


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
        ctrl = build_controller(ControllerSetup(name, cfg.car, cfg.damper, cfg.control_period,
                                                options))  # fmt: skip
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
    """Every claim of :data:`CLAIMS`, for every adaptive controller: our number and
    whether it holds (direction of the claim reproduced). Reductions are in % against
    H-infinity (:func:`~semiactive.analysis.metrics.improvement`; negative = worse)."""
    out: list[dict] = []
    if "hinf" not in table:
        return out
    for name in estimates:
        for cid, text, j, stage, claimed in CLAIMS:
            ours = improvement(table["hinf"][stage][j], table[name][stage][j])
            extra = {}
            if "hinf-offset" in table:  # the same claim against hinf designed 15 % / 10 % off
                extra["vs_offset"] = improvement(table["hinf-offset"][stage][j],
                                                 table[name][stage][j])  # fmt: skip
            out.append(_claim(name, cid, text, claimed, f"{claimed:.1f} %", ours, "%",
                              ours > 0, **extra))  # fmt: skip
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
            worst = max(errs, key=lambda n: errs[n])
            out.append(_claim(name, f"converge-{group}",
                              f"{group} estimates converge to their true values (Figs 4-5; "
                              "within 5 % at the end of adaptation)", 5.0,
                              "within 5 %", 100 * errs[worst], "%", errs[worst] <= 0.05,
                              worst=worst))  # fmt: skip
    return out


# The targets a chattering-free variant is held to: (id, text, index, stage,
# reference controller, factor on its value). Met when ours <= factor x reference (J4) or
# ours < factor x reference (J1, J6); "estimates": every estimate within 5 % at 11 s.
TARGETS = (
    ("J4-bump", "J4 at or below passive on the bump", "J4", "bump", "passive", 1.0),
    ("J4-sine", "J4 at or below passive on the sine", "J4", "sine", "passive", 1.0),
    ("J4-cgrade", "J4 at or below passive on C-grade", "J4", "cgrade", "passive", 1.0),
    ("J1-bump", "J1 at least 10 % below H-inf on the bump", "J1", "bump", "hinf", 0.9),
    ("J1-cgrade", "J1 at least 10 % below H-inf on C-grade", "J1", "cgrade", "hinf", 0.9),
    ("J1-sine", "J1 below H-inf on the sine (the paper's claim, direction)", "J1", "sine",
     "hinf", 1.0),
    ("J6-bump", "J6 below H-inf on the bump", "J6", "bump", "hinf", 1.0),
    ("J6-cgrade", "J6 below H-inf on C-grade", "J6", "cgrade", "hinf", 1.0),
    ("estimates", "every estimate within 5 % of its true value at 11 s", None, None, None, 0.05),
)  # fmt: skip
_J_UNITS = {"J1": "-", "J4": "m/s^2", "J6": "V"}


def evaluate_targets(table, estimates, name) -> list[dict]:
    """:data:`TARGETS` for the adaptive controller ``name``: per target our value, the limit it
    is held to and whether it holds. Needs ``passive`` and ``hinf`` in ``table``."""
    out = []
    for tid, text, j, stage, ref, factor in TARGETS:
        if j is None:
            err = max(abs(e["final"] / e["true"] - 1) for e in estimates[name].values())
            ours, limit, unit, ok = 100 * err, 100 * factor, "%", err <= factor
        else:
            ours, limit, unit = table[name][stage][j], factor * table[ref][stage][j], _J_UNITS[j]
            ok = ours <= limit if j == "J4" else ours < limit
        out.append(dict(id=tid, text=text, ours=ours, limit=limit, unit=unit, holds=bool(ok)))
    return out


def _run_all(ctrls, road, cfg, say, half: bool = False) -> tuple[dict, dict, dict, dict, dict]:
    """Every controller on ``road`` at the step ``cfg.dt`` (``half``: at ``dt / 2``, the same
    control period): (runs, table, estimates, timings, failures) as :class:`PaperResults` holds
    them. ``say(i, name, text)`` reports each run."""
    truth = dict(zip(ESTIMATE_NAMES, true_estimates(cfg.car, cfg.damper), strict=True))

    def told(i: int, key: RunKey, what, seconds: float) -> None:
        say(i, key.controller, what.reason if isinstance(what, Failure) else
            f"{PaperRoad.PAPER_DURATION} s simulated in {seconds:.2f} s")  # fmt: skip

    done = run_every(ctrls, ("paper",), lambda ctrl, rd, _key: simulate(
        rd, ctrl, duration=PaperRoad.PAPER_DURATION, vehicle=cfg.car, damper=cfg.damper,
        **cfg.loop(half)),
        make_road=lambda _spec, _seed: road, on_run=told)  # fmt: skip
    runs = {key.controller: res for key, res in done.ok.items()}
    timings = {key.controller: s for key, s in done.seconds.items()}
    failures = {key.controller: f.reason for key, f in done.failed.items()}
    table, estimates = {}, {}
    for name, res in runs.items():
        table[name] = {stage: res.indices[stage] for stage in road.stages()}
        ctrl = ctrls[name]
        if isinstance(ctrl, AdaptiveController):
            k_end = int(np.searchsorted(res.t, cfg.adapt_until, side="right")) - 1
            init = dict(zip(ESTIMATE_NAMES, ctrl.initial_estimates(), strict=True))
            estimates[name] = {n: {"initial": float(init[n]),
                                   "final": float(res.record[n][k_end]),
                                   "true": float(truth[n])} for n in ESTIMATE_NAMES}  # fmt: skip
    return runs, table, estimates, timings, failures


def _fraction(flags: list[bool]) -> dict:
    return {"passes": int(sum(flags)), "of": len(flags),
            "fraction": float(np.mean(flags)) if flags else None}  # fmt: skip


def _heldout(cfg, ctrls, claim_ids, progress) -> dict:
    """The claims (``claim_ids[controller]``) and :data:`TARGETS` on each held-out seed, and
    their pass fractions. A seed on which passive, hinf or the adaptive controller failed
    counts as not passing."""
    per_seed: dict = {}
    claims: dict = {}
    targets: dict = {}
    failed: dict = {}
    adaptive = [n for n, c in ctrls.items() if isinstance(c, AdaptiveController)]
    for seed in cfg.heldout_seeds:
        if progress:
            progress(f"held-out seed {seed} ({len(ctrls)} controllers) ...")
        runs, table, estimates, _, failures = _run_all(ctrls, PaperRoad(seed=seed), cfg,
                                                       lambda *a: None)  # fmt: skip
        per_seed[str(seed)] = table
        failed.update({f"{n} (seed {seed})": why for n, why in failures.items()})
        ok = "passive" in table and "hinf" in table
        by_claim = {}
        if ok:
            for c in evaluate_claims(table, runs, estimates):
                by_claim[(c["controller"], c["id"])] = c["holds"]
        for name in adaptive:
            if ok and name in table:
                tg = {t["id"]: t["holds"] for t in evaluate_targets(table, estimates, name)}
            else:
                tg = {}
            for tid, *_ in TARGETS:
                targets.setdefault(name, {}).setdefault(tid, []).append(tg.get(tid, False))
            for cid in claim_ids.get(name, ()):
                claims.setdefault(name, {}).setdefault(cid, []).append(
                    by_claim.get((name, cid), False)
                )
    return {
        "seeds": list(cfg.heldout_seeds),
        "targets": {n: {t: _fraction(f) for t, f in by.items()} for n, by in targets.items()},
        "claims": {n: {c: _fraction(f) for c, f in by.items()} for n, by in claims.items()},
        "failures": failed,
        "per_seed": per_seed,
    }


def run_paper(cfg: PaperConfig | None = None,
              progress: Callable[[str], None] | None = None) -> PaperResults:  # fmt: skip
    """Run the paper's experiment.

    Besides the runs on ``cfg.seed`` at ``cfg.dt``: the same at ``dt / 2`` (``step_check``),
    with a settling gap before the bump (``settle``), and the claims and :data:`TARGETS` on
    ``cfg.heldout_seeds`` (pass fractions).

    Parameters
    ----------
    cfg : PaperConfig, optional
    progress : callable, optional
        Called with one line of text as each step starts and ends.
    """
    cfg = cfg or PaperConfig()
    road = PaperRoad(seed=cfg.seed)
    check_step(cfg.car, (cfg.damper,), cfg.dt)  # the same for every controller: fail at once
    ctrls, gamma = build_controllers(cfg, progress)

    def say(i, name, text):
        if progress:
            progress(f"[{i}/{len(ctrls)}] {name}: {text}")

    runs, table, estimates, timings, failures = _run_all(ctrls, road, cfg, say)
    claims = evaluate_claims(table, runs, estimates)
    out = PaperResults(cfg, runs, table, estimates, claims, gamma, timings, failures)
    if "passive" in table and "hinf" in table:
        out.targets = {n: evaluate_targets(table, estimates, n) for n in estimates}
    if not runs:
        return out
    if cfg.step_check:
        if progress:
            progress(f"the same at dt/2 = {cfg.dt / 2:g} s, deciding every "
                     f"{cfg.control_period:g} s (the step check) ...")  # fmt: skip
        half = _run_all({n: ctrls[n] for n in runs}, road, cfg, lambda *a: None, half=True)
        out.half_step = half[1]
        failures.update({f"{n} (dt/2)": why for n, why in half[4].items()})
        out.step = StepError(cfg.dt, cfg.control_period, cfg.step_tolerance,
                             [RunKey(n, "paper", cfg.seed) for n in runs])  # fmt: skip
        out.step.failures = {f"{n} on paper (seed {cfg.seed})": why
                             for n, why in half[4].items()}  # fmt: skip
        for n, by_stage in half[1].items():
            out.step.add(n, table[n], by_stage)
    if cfg.settle > 0:
        if progress:
            progress(f"the same with a {cfg.settle:g} s settling gap before the bump ...")
        quiet = PaperRoad(seed=cfg.seed, settle=cfg.settle)
        settled = _run_all({n: ctrls[n] for n in runs}, quiet, cfg, lambda *a: None)
        out.settled = {"settle": cfg.settle, "table": settled[1],
                       "carried_over": {n: _state_at(r, PaperRoad.T_ADAPT_END)
                                        for n, r in runs.items()}}  # fmt: skip
        failures.update({f"{n} (settled)": why for n, why in settled[4].items()})
    if cfg.heldout_seeds and "passive" in table and "hinf" in table:
        ids = {n: [c["id"] for c in claims if c["controller"] == n] for n in estimates}
        out.heldout = _heldout(cfg, {n: ctrls[n] for n in runs}, ids, progress)
    return out


def _state_at(res: SimulationResult, t: float) -> dict:
    """Body and wheel displacement [m] and velocity [m/s] at time ``t``: the motion a stage
    starting at ``t`` inherits."""
    k = int(np.searchsorted(res.t, t - 1e-12))
    return {n: float(getattr(res, n)[k]) for n in ("x2", "x2_dot", "x1", "x1_dot")}
