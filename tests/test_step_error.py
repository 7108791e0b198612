"""The step check: a sample of a study's runs repeated with the integration step halved and the
control period kept, every index compared, the changes above the tolerance flagged.

Expected values come from hand arithmetic, or from ``simulate`` called directly at the two
steps (not through the study code under test)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from semiactive.cli.main import main
from semiactive.core.errors import InputError, Outcome, SimulationError
from semiactive.studies.scaffold import Failure, RunKey, StudyRuns
from semiactive.studies.step_error import (
    STEP_TOLERANCE,
    StepError,
    check_tolerance,
    estimate_step_error,
    first_seeds,
    relative_change,
)


@pytest.mark.parametrize(
    "coarse, fine, expected",
    [(2.0, 2.01, 0.005), (-2.0, -2.02, 0.01), (4.0, 3.0, 0.25), (0.0, 0.0, 0.0),
     (0.0, 1e-12, math.inf), (1.5, 1.5, 0.0)],
)  # fmt: skip
def test_relative_change_by_hand(coarse, fine, expected):
    assert relative_change(coarse, fine) == pytest.approx(expected, rel=1e-12)


def test_a_change_at_the_rounding_level_is_no_change():
    """A symmetric car's roll on identical tracks is 0 in exact arithmetic: 1e-17 against 3e-17
    is no step error, while 1e-9 against 1.1e-9 still is."""
    from semiactive.studies.step_error import ROUNDING_FLOOR

    assert relative_change(1e-17, 3e-17, ROUNDING_FLOOR) == 0.0
    assert relative_change(1e-9, 1.1e-9, ROUNDING_FLOOR) == pytest.approx(0.1)
    assert relative_change(1e-17, 3e-17) == pytest.approx(2.0)


@pytest.mark.parametrize("pair", [(math.nan, 1.0), (1.0, math.nan), (math.inf, 1.0)])
def test_an_undefined_index_is_not_a_change(pair):
    assert math.isnan(relative_change(*pair))


def test_the_largest_change_is_kept_and_only_above_the_tolerance_flagged():
    """Two runs of one controller: a_w changes 0.4 % then 0.6 %, J4 0.5 % exactly (not above
    the 0.5 % tolerance), power 0 -> 0 (no change), a NaN index (not compared)."""
    step = StepError(dt=1e-4, control_dt=1e-4)
    step.add("law", {"bump": {"a_w": 1.0, "J4": 2.0, "power": 0.0, "vdv": math.nan}},
             {"bump": {"a_w": 1.004, "J4": 2.01, "power": 0.0, "vdv": 3.0}})  # fmt: skip
    step.add("law", {"bump": {"a_w": 1.0, "J4": 2.0, "power": 0.0, "vdv": 1.0}},
             {"bump": {"a_w": 0.994, "J4": 2.0, "power": 0.0, "vdv": math.nan}})  # fmt: skip
    change = step.change["law"]["bump"]
    assert change["a_w"] == pytest.approx(0.006, rel=1e-9)
    assert change["J4"] == pytest.approx(0.005, rel=1e-9) and change["power"] == 0.0
    assert "vdv" not in change
    assert step.flagged("law", "bump", "a_w") and not step.flagged("law", "bump", "J4")
    assert not step.flagged("law", "bump", "vdv") and not step.flagged("other", "bump", "a_w")
    assert [f[:3] for f in step.flags()] == [("law", "bump", "a_w")]


def test_flags_largest_first_worst_per_index_and_the_advice():
    step = StepError(dt=1e-4, control_dt=2e-4, tolerance=0.01, runs=[RunKey("a", "r")] * 3)
    step.add("a", {"r1": {"x": 1.0, "y": 1.0}, "r2": {"x": 1.0, "y": 1.0}},
             {"r1": {"x": 1.02, "y": 1.001}, "r2": {"x": 1.05, "y": 1.0}})  # fmt: skip
    step.add("b", {"r1": {"x": 1.0}}, {"r1": {"x": 1.03}})
    assert [(c, g, k) for c, g, k, _ in step.flags()] == [("a", "r2", "x"), ("b", "r1", "x"),
                                                          ("a", "r1", "x")]  # fmt: skip
    assert step.worst()["a"] == pytest.approx({"x": 0.05, "y": 0.001})
    text = step.advice()
    assert text.startswith("3 index(es) change by more than 1 %") and "a x on r2, 5 %" in text
    assert "--dt 5e-05 --control-dt 0.0002" in text
    quiet = StepError(dt=1e-4, control_dt=1e-4, runs=[RunKey("a", "r")])
    quiet.add("a", {"r": {"x": 1.0}}, {"r": {"x": 1.001}})
    assert quiet.advice().startswith("no index changes by more than 0.5 %")
    doc = step.to_dict()
    assert doc["dt_repeat"] == 5e-5 and doc["flagged"][0]["change"] == pytest.approx(0.05)


@pytest.mark.parametrize("bad", [0, 1, 1.5, -0.1, True, "0.01", None])
def test_a_tolerance_is_a_fraction(bad):
    with pytest.raises(InputError, match="step_tolerance must be a fraction between 0 and 1"):
        check_tolerance(bad)
    assert check_tolerance(0.01) == 0.01 and STEP_TOLERANCE == 0.005


def _runs(entries) -> StudyRuns:
    done: StudyRuns = StudyRuns()
    for key, value in entries:
        done.order.append(key)
        if isinstance(value, Failure):
            done.failed[key] = value
        else:
            done.ok[key] = value
    return done


def test_the_default_sample_is_the_first_seed_that_ran():
    """Seeds 2, 0, 1 of law a on iso-C with seed 0 failed: seed 1 is repeated; the bump once."""
    k = [RunKey("a", "iso-C", 2), RunKey("a", "iso-C", 0), RunKey("a", "iso-C", 1),
         RunKey("a", "bump", 0), RunKey("b", "iso-C", 3)]  # fmt: skip
    done = _runs([(k[0], 1), (k[1], Failure("diverged", "x")), (k[2], 2), (k[3], 3), (k[4], 4)])
    assert first_seeds(done) == [k[2], k[3], k[4]]


def test_estimate_repeats_the_sample_and_records_a_failed_repeat():
    keys = [RunKey("a", "r", 0), RunKey("b", "r", 0)]
    done = _runs([(keys[0], 1.0), (keys[1], 2.0)])
    told = []

    def rerun(ctrl, road, key):
        assert road == ("road", key.road, key.seed)
        if ctrl == "B":
            raise SimulationError(Outcome.NONFINITE_STATE, "it diverged\nat 1 s")
        return 1.01

    step = estimate_step_error(done, {"a": "A", "b": "B"}, rerun,
                               lambda v, key: {key.road: {"x": v}}, dt=1e-4, control_dt=1e-4,
                               make_road=lambda spec, seed: ("road", spec, seed),
                               on_run=told.append)  # fmt: skip
    assert told == keys and step.runs == keys
    assert step.change == {"a": {"r": {"x": pytest.approx(0.01)}}}
    assert step.failures == {"b on r (seed 0)": "it diverged at 1 s"}


def test_the_repeat_decides_at_the_same_instants():
    """The step check's loop (``LoopSettings.loop(half=True)``): at dt / 2 the two-state law
    still decides every dt, so its voltage changes only at whole multiples of dt."""
    from semiactive.control.registry import make_controller
    from semiactive.models.dampers import default_damper
    from semiactive.models.roads import make_road
    from semiactive.models.vehicles import QuarterCar
    from semiactive.sim.engine import simulate
    from semiactive.studies.benchmark import BenchmarkConfig

    cfg = BenchmarkConfig(controllers=("skyhook-onoff",), roads=("bump",), dt=1e-4,
                          control_dt=None, duration=1.0, n_freqs=0)  # fmt: skip
    assert cfg.loop() == {"dt": 1e-4, "control_dt": None, "delay": 0.0}
    assert cfg.loop(half=True) == {"dt": 5e-5, "control_dt": 1e-4, "delay": 0.0}
    car, damper = QuarterCar(), default_damper()
    ctrl = make_controller("skyhook-onoff", car, damper, dt=1e-4)
    r = simulate(make_road("bump"), ctrl, duration=1.0, vehicle=car, damper=damper,
                 **cfg.loop(half=True))  # fmt: skip
    changes = np.flatnonzero(np.diff(r.v) != 0) + 1  # samples where a new command shows
    assert changes.size >= 5 and np.all(changes % 2 == 0)
    every = simulate(make_road("bump"), ctrl, duration=1.0, vehicle=car, damper=damper, dt=5e-5)
    assert np.any((np.flatnonzero(np.diff(every.v) != 0) + 1) % 2 == 1)  # (halving both: odd)


def test_benchmark_step_check_against_simulate_at_both_steps():
    """The benchmark's recorded change of a_w and tyre load equals the one computed here from
    two direct ``simulate`` runs (dt and dt / 2, the same period); a tolerance below it flags
    the cell in the ranking, the JSON and the advice."""
    from semiactive.analysis.metrics import standard_indices_by_window
    from semiactive.control.registry import make_controller
    from semiactive.models.dampers import default_damper
    from semiactive.models.roads import make_road
    from semiactive.models.vehicles import QuarterCar
    from semiactive.sim.engine import simulate
    from semiactive.studies.benchmark import BenchmarkConfig, run_benchmark
    from semiactive.studies.benchmark_report import ranking_markdown

    car, damper = QuarterCar(), default_damper()
    ctrl = make_controller("skyhook-onoff", car, damper, dt=2e-4)
    by_dt = {}
    for dt in (1e-4, 5e-5):
        r = simulate(make_road("bump"), ctrl, duration=1.0, dt=dt, control_dt=2e-4, vehicle=car,
                     damper=damper)  # fmt: skip
        by_dt[dt] = standard_indices_by_window(r, {"bump": (0.0, 1.0)})["bump"]
    want = {k: abs(by_dt[5e-5][k] - by_dt[1e-4][k]) / abs(by_dt[1e-4][k])
            for k in ("a_w", "tyre_load")}  # fmt: skip
    tol = 0.5 * want["a_w"]
    cfg = BenchmarkConfig(controllers=("skyhook-onoff",), roads=("bump",), duration=1.0,
                          dt=1e-4, control_dt=2e-4, n_freqs=0, step_tolerance=tol)  # fmt: skip
    res = run_benchmark(cfg)
    got = res.step.change["skyhook-onoff"]["bump"]
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-15)
    assert res.summary()["skyhook-onoff"]["bump"]["a_w"]["step_flag"]
    assert "† |" in ranking_markdown(res) or "† " in ranking_markdown(res)
    doc = res.to_json()["step_error"]
    assert {"controller": "skyhook-onoff", "group": "bump", "index": "a_w"}.items() <= \
        next(f for f in doc["flagged"] if f["index"] == "a_w").items()  # fmt: skip
    assert doc["control_dt"] == 2e-4 and doc["dt_repeat"] == 5e-5


@pytest.mark.parametrize(
    "args, needle",
    [
        (["benchmark", "--dt", "2e-4", "--control-dt", "3e-4"],
         "control_dt = 0.0003 s must be a whole multiple of dt = 0.0002 s"),
        (["benchmark", "--delay", "-1e-4"], "delay must be a number of seconds >= 0"),
        (["benchmark", "--delay", "3e-5"], "delay = 3e-05 s must be a whole multiple of dt"),
        (["benchmark", "--step-tolerance", "2"], "step_tolerance must be a fraction"),
        (["mismatch", "--roads", "bump", "--duration", "0.5", "--delay", "0.5"],
         "delay = 0.5 s is not shorter than the run"),
        (["mismatch", "--control-dt", "1.5e-4"], "must be a whole multiple of dt = 0.0001 s"),
        (["paper", "--control-dt", "0"], "--control-dt must be > 0"),
        (["paper", "--step-tolerance", "0"], "step_tolerance must be a fraction"),
    ],
)  # fmt: skip
def test_bad_loop_options_one_line_exit_2(tmp_path, capsys, args, needle):
    code = main([*args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "o").exists()


def test_mismatch_flags_matched_and_mismatched_apart(tmp_path, capsys):
    """A tolerance no index can stay under: every compared index is flagged, in both cases of
    the road, with the mark in mismatch.md and the list in mismatch.json."""
    out = tmp_path / "m"
    assert main(["mismatch", "--controllers", "skyhook", "--roads", "bump", "--duration", "1",
                 "--step-tolerance", "1e-12", "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads((out / "mismatch.json").read_text())
    groups = {f["group"] for f in doc["step_error"]["flagged"]}
    assert groups == {"bump matched", "bump mismatched"}
    assert "†" in (out / "mismatch.md").read_text()
    assert "step check: " in capsys.readouterr().err
