"""The benchmark command: the schema of benchmark.json, its statistics against runs made here,
the bound's place in it, and bad input (exit 2, nothing written)."""

import json
import math

import numpy as np
import pytest

from semiactive import simulate
from semiactive.analysis.metrics import standard_indices
from semiactive.cli.main import main
from semiactive.control.registry import make_controller
from semiactive.io.files import verify_result_folder
from semiactive.models.roads import make_road
from semiactive.studies.benchmark import DEFAULT_CONTROL_DT, DEFAULT_DT

# the module fixture runs once: every test of this module on one xdist worker
pytestmark = pytest.mark.xdist_group("benchmark")

pytest.importorskip("casadi")

ARGS = ["benchmark", "--controllers", "passive,skyhook,add,optimal-preview",
        "--roads", "iso-C,bump", "--bound-roads", "bump", "--seeds", "2", "--duration", "0.8",
        "--freqs", "3"]  # fmt: skip


LOOP = {"dt": DEFAULT_DT, "control_dt": DEFAULT_CONTROL_DT}
"""The benchmark's step and control period (2.5e-5 s, 1e-4 s): the runs made here use them."""


def _no_nan(text):
    raise AssertionError(f"non-strict JSON constant {text}")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "out"
    assert main([*ARGS, "--out", str(out)]) == 0
    doc = json.loads((out / "benchmark.json").read_text(), parse_constant=_no_nan)
    return out, doc


@pytest.mark.slow
def test_folder_is_whole(run):
    out, _ = run
    assert verify_result_folder(out) == []
    names = {p.name for p in out.iterdir()}
    assert {"benchmark.json", "ranking.md", "report.html", "plane.png", "frequency_acc.png",
            "frequency_tyre.png", "manifest.json"} <= names  # fmt: skip
    assert (out / "plane.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "ranking.md").read_text()
    assert "### iso-C (2 seeds, mean ± std)" in md and "the bound" in md


@pytest.mark.slow
def test_schema(run):
    _, doc = run
    res = doc["results"]
    assert set(res) == {"passive", "skyhook", "add", "optimal-preview"}
    for ctrl in ("passive", "skyhook", "add"):
        assert set(res[ctrl]) == {"iso-C", "bump"}
    assert set(res["optimal-preview"]) == {"bump"}  # only where it is computed
    assert doc["bound"]["not_computed_on"] == ["iso-C"]
    for ctrl, by_road in res.items():
        for road, cell in by_road.items():
            for index in ("a_w", "vdv", "J4", "tyre_load", "susp_rms", "susp_peak", "power"):
                entry = cell[index]
                assert set(entry) == {"mean", "std", "n", "seeds", "step_flag"}, (ctrl, road, index)
                assert entry["seeds"] == ([0, 1] if road == "iso-C" else [0])
                assert entry["n"] == len(entry["seeds"])
                assert np.isfinite(entry["mean"])
                if road == "bump":
                    assert entry["std"] is None  # one run: no spread to report
                else:
                    assert entry["std"] >= 0
                assert index in doc["units"]
    (solve,) = doc["bound"]["solves"]
    assert solve["road"] == "bump" and solve["replay_ok"] and solve["below_every_causal"]
    # compared with every causal controller and every constant voltage on its road
    assert set(solve["compared_with"]) == {"passive", "skyhook", "add"} | {
        f"constant {v:g} V" for v in (0, 1, 2, 3, 4, 5)
    }
    assert doc["bound"]["settings"]["interval"] == 2e-3
    assert doc["controller_configs"]["skyhook"]["controller"] == "skyhook"
    assert set(doc["band_indices"]) == {"passive", "skyhook", "add"}
    assert "undefined" not in doc


@pytest.mark.slow
def test_statistics_are_those_of_the_runs(run):
    """mean and std (ddof 1) over seeds 0 and 1, recomputed here from two plain runs."""
    _, doc = run
    vals = []
    for seed in (0, 1):
        res = simulate(make_road("iso-C", seed=seed), make_controller("skyhook"), duration=0.8,
                       **LOOP)  # fmt: skip
        vals.append(standard_indices(res)["a_w"])
    cell = doc["results"]["skyhook"]["iso-C"]["a_w"]
    assert cell["mean"] == pytest.approx(np.mean(vals), rel=1e-9)
    assert cell["std"] == pytest.approx(np.std(vals, ddof=1), rel=1e-9)
    assert vals[0] != vals[1]  # the seeds are different roads


@pytest.mark.slow
def test_the_bound_is_the_lowest_on_its_road(run):
    _, doc = run
    bump = {c: r["bump"]["a_w"]["mean"] for c, r in doc["results"].items()}
    assert min(bump, key=bump.get) == "optimal-preview"


@pytest.mark.parametrize(
    "args, message",
    [
        (["--controllers", "passive,skyhoook"], "unknown controller 'skyhoook'"),
        (["--roads", "iso-Z"], "unknown benchmark road 'iso-Z'"),
        (["--seeds", "0"], "--seeds must be a whole number >= 1"),
        (["--bound-roads", "paper"], "not computed on the 22 s paper road"),
        (["--controllers", ","], "--controllers: give at least one name"),
        (["--roads", "bump", "--bound-roads", "iso-C"], "iso-C is not among the roads"),
        (["--duration", "-1"], "duration"),
        (["--dt", "3e-4"], "not a whole number of engine steps"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["benchmark", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_without_casadi_the_bound_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi raises ImportError
    out = tmp_path / "out"
    assert main(["benchmark", "--roads", "bump", "--out", str(out)]) == 2
    assert "pip install 'semiactive[optimal]'" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow  # a whole benchmark run (14 s cold)
def test_the_damper_file_is_the_damper_of_every_run(tmp_path, capsys):
    """--damper with the shipped Bouc-Wen file: benchmark.json records it, and the constant
    controller's row is a run made here with that damper (not with the default one)."""
    from importlib.resources import files
    from pathlib import Path

    from semiactive.models.dampers import default_damper, load_damper

    best = Path(str(files("semiactive") / "data" / "utfsm_best.toml"))
    out = tmp_path / "out"
    assert main(["benchmark", "--controllers", "constant", "--roads", "bump", "--duration", "1.5",
                 "--freqs", "0", "--damper", str(best), "--out", str(out)]) == 0  # fmt: skip
    capsys.readouterr()
    doc = json.loads((out / "benchmark.json").read_text(), parse_constant=_no_nan)
    record = doc["config"]["damper"]
    assert record["file"] == str(best.resolve()) and record["model"] == "bouc-wen"
    a_w = {}
    for label, damper in (("file", load_damper(best)), ("default", default_damper())):
        res = simulate(make_road("bump", seed=0), make_controller("constant"), duration=1.5,
                       damper=damper, **LOOP)  # fmt: skip
        a_w[label] = standard_indices(res)["a_w"]
    got = doc["results"]["constant"]["bump"]["a_w"]["mean"]
    assert got == pytest.approx(a_w["file"], rel=1e-12)
    assert a_w["file"] != pytest.approx(a_w["default"], rel=0.01)


# -- the statistics of BenchmarkResults by hand, on runs written here --------------------------
def _results(runs):
    from semiactive.studies.benchmark import BenchmarkConfig, BenchmarkResults

    cfg = BenchmarkConfig(controllers=("passive", "skyhook", "add"), roads=("iso-C", "bump"),
                          seeds=3, n_freqs=0)  # fmt: skip
    return BenchmarkResults(cfg, runs=runs)


def _row(seed, a_w, **kw):
    return {"seed": seed, "a_w": a_w, "vdv": 2 * a_w, "J4": 3 * a_w, "tyre_load": 0.1,
            "susp_rms": 0.01, "susp_peak": 0.02, "power": 1.0, **kw}  # fmt: skip


def test_summary_mean_std_and_seeds_by_hand():
    """skyhook on iso-C ran seeds 0 and 2 (seed 1 failed): a_w 1.0 and 1.6, mean 1.3, sample
    std (ddof 1) sqrt(((-0.3)^2 + 0.3^2) / 1) = 0.424264; vdv twice that. One run (bump):
    std None. Every seed failed (add on iso-C): mean NaN, std NaN, n 0."""
    res = _results({"skyhook": {"iso-C": [_row(0, 1.0), _row(2, 1.6)], "bump": [_row(0, 0.7)]},
                    "add": {"iso-C": []}})  # fmt: skip
    s = res.summary()
    cell = s["skyhook"]["iso-C"]["a_w"]
    assert cell["mean"] == pytest.approx(1.3, rel=1e-12)
    assert cell["std"] == pytest.approx(math.sqrt(0.18), rel=1e-12)
    assert (cell["n"], cell["seeds"]) == (2, [0, 2])
    assert s["skyhook"]["iso-C"]["vdv"]["mean"] == pytest.approx(2.6, rel=1e-12)
    assert s["skyhook"]["bump"]["a_w"] == {"mean": 0.7, "std": None, "n": 1, "seeds": [0],
                                           "step_flag": False}  # fmt: skip
    empty = s["add"]["iso-C"]["a_w"]
    assert math.isnan(empty["mean"]) and math.isnan(empty["std"]) and empty["n"] == 0


def test_above_bound_and_ranking_by_hand():
    """above_bound: the mean over the seeds both ran of a_w / bound - 1: seeds 0 and 1 common
    (skyhook's seed 2 has no bound), (1.2 / 1.0 - 1 + 3.0 / 2.0 - 1) / 2 = 0.35. The ranking
    sorts by the mean, ascending, with a controller whose every run failed last."""
    from semiactive.studies.benchmark import BOUND

    res = _results({
        "add": {"iso-C": []},  # first: a NaN key would not sort last by itself
        BOUND: {"iso-C": [_row(0, 1.0), _row(1, 2.0)]},
        "skyhook": {"iso-C": [_row(0, 1.2), _row(1, 3.0), _row(2, 9.0)]},
        "passive": {"iso-C": [_row(0, 2.0), _row(1, 2.4)]},
    })  # fmt: skip
    assert res.above_bound("skyhook", "iso-C") == pytest.approx(0.35, rel=1e-12)
    assert math.isnan(res.above_bound("add", "iso-C"))
    ranking = res.ranking("iso-C")
    assert [r[0] for r in ranking] == [BOUND, "passive", "skyhook", "add"]
    assert ranking[1][1:] == pytest.approx((2.2, math.sqrt(0.08)), rel=1e-12)
    assert ranking[2][1] == pytest.approx(13.2 / 3, rel=1e-12)


PROGRESS = ("the bound", "road ", "frequency response of ", "rendering figures")
"""How the benchmark's progress lines on stderr begin."""


def test_ctrl_c_is_one_line_ends_the_workers_and_keeps_the_previous_result(tmp_path, capsys):
    """SIGINT to the whole process group (a terminal's Ctrl-C: the bound's worker processes get
    it too) while the bound is being solved: exit 130, the progress lines and one line
    ``semiactive: interrupted`` (no traceback, no blank line), no worker left and none waited
    for (they ignore SIGINT: the command ends them at once, where the solve of 2 s of road
    takes 20-40 s), and the folder of the previous run unchanged."""
    import os
    from pathlib import Path

    from ctrl_c import Command, group_ends

    out = tmp_path / "out"
    assert main(["benchmark", "--controllers", "passive,skyhook", "--roads", "bump", "--seeds", "1",
                 "--duration", "0.2", "--freqs", "0", "--out", str(out)]) == 0  # fmt: skip
    capsys.readouterr()
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    here = str(Path(__file__).parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([here, os.environ.get("PYTHONPATH", "")])}
    cmd = Command(["benchmark", "--controllers", "passive,optimal-preview", "--roads", "bump",
                   "--bound-roads", "bump", "--seeds", "1", "--duration", "2", "--freqs", "0",
                   "--out", out], env=env)  # fmt: skip
    try:
        # the solve (seconds) has started once the causal runs begin beside it
        assert cmd.wait_until(lambda: any(x.startswith("road ") for x in cmd.lines)), cmd.lines
        code, lines = cmd.ctrl_c()
    finally:
        cmd.kill()
    assert code == 130, lines
    assert all(x.startswith(PROGRESS) for x in lines[:-1]), lines
    assert lines[-1] == "semiactive: interrupted (no result folder was replaced)"
    assert group_ends(cmd.proc.pid), "a worker process outlived the command"
    assert cmd.seconds < 10.0, "the command waited for its workers"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert verify_result_folder(out) == []


def test_the_bound_starts_from_passive_and_the_best_causal_law():
    """0 V, v_max / 2 and, of the laws that ran on the road and seed, the one with the lowest
    bound cost whose voltage is not 0 throughout (passive's is: it is the 0 V start already)."""
    from semiactive.studies.benchmark import bound_starts
    from semiactive.studies.scaffold import RunKey, StudyRuns

    done: StudyRuns = StudyRuns()
    volts = {}
    for name, cost, v in (("passive", 1.0, 0.0), ("a", 1.3, 2.0), ("b", 1.1, 1.0),
                          ("c", 1.2, 4.0)):  # fmt: skip
        key = RunKey(name, "iso-C", 2)
        done.ok[key] = {"iso-C": {"bound_cost": cost}}
        volts[key] = np.full(5, v)
    done.ok[RunKey("b", "iso-C", 0)] = {"iso-C": {"bound_cost": 0.1}}  # another seed
    volts[RunKey("b", "iso-C", 0)] = np.full(5, 3.0)
    got = bound_starts(done, volts, "iso-C", 2, {"passive": 0, "a": 0, "b": 0, "c": 0})
    assert list(got) == ["passive", "half", "b"] and got["passive"] == 0.0
    assert got["half"] == "half"
    np.testing.assert_array_equal(got["b"], np.full(5, 1.0))
    assert bound_starts(done, volts, "iso-C", 2, {"passive": 0}) == {"passive": 0.0,
                                                                      "half": "half"}  # fmt: skip


def test_a_half_car_benchmark_ranks_by_the_seats_a_w_with_each_axis_and_corner(tmp_path, capsys):
    """--vehicle half: the laws for any car and the bound by default (no quarter-car design;
    on the full car no bound), the seat's a_w and a_v of the run written out by hand, the worst
    wheel's tyre load, pitch columns, the pitch frequency response; and hinf refused with one
    line."""
    from semiactive import simulate
    from semiactive.analysis.metrics import vehicle_indices
    from semiactive.control.registry import make_controller
    from semiactive.models.roads import BumpRoad
    from semiactive.models.vehicles import HalfCar
    from semiactive.studies.benchmark import BOUND, BenchmarkConfig, default_controllers

    assert BenchmarkConfig(vehicle=HalfCar()).controllers == default_controllers("half")
    assert "hinf" not in default_controllers("half") and BOUND in default_controllers("half")
    assert BOUND not in default_controllers("full")
    assert "modal-skyhook" in default_controllers("half")
    out = tmp_path / "b"
    assert main(["benchmark", "--vehicle", "half", "--controllers", "passive,skyhook",
                 "--roads", "bump", "--duration", "1.0", "--no-step-check", "--freqs", "2",
                 "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads((out / "benchmark.json").read_text(), parse_constant=_no_nan)
    assert doc["config"]["vehicle"]["vehicle"] == "half"
    sky = doc["results"]["skyhook"]["bump"]
    res = simulate(BumpRoad(), make_controller("skyhook", vehicle=HalfCar(), dt=DEFAULT_CONTROL_DT),
                   duration=1.0, dt=DEFAULT_DT, vehicle=HalfCar(),
                   control_dt=DEFAULT_CONTROL_DT)  # fmt: skip
    ind = vehicle_indices(res)
    assert sky["a_w"]["mean"] == pytest.approx(ind["seat_a_w"], rel=1e-9)
    assert sky["pitch_a_w"]["mean"] == pytest.approx(ind["pitch_a_w"], rel=1e-9)
    a_v = math.hypot(ind["seat_a_w"], ind["pitch_a_w"])  # ISO 2631-1: the root sum of squares
    assert sky["a_v"]["mean"] == pytest.approx(a_v, rel=1e-9)
    worst = max(ind["tyre_load_front"], ind["tyre_load_rear"])
    assert sky["tyre_load"]["mean"] == pytest.approx(worst, rel=1e-9)
    assert sky["tyre_load_rear"]["mean"] == pytest.approx(ind["tyre_load_rear"], rel=1e-9)
    assert doc["units"]["pitch_a_w"] == "m/s^2" and "roll_a_w" not in doc["units"]
    md = (out / "ranking.md").read_text()
    assert "| seat a_w [m/s^2] |" in md and "pitch a_w [m/s^2]" in md
    capsys.readouterr()
    fr = doc["frequency_response"]["controllers"]["skyhook"]
    assert {"acc", "tyre", "pitch", "tyre_front", "tyre_rear"} <= set(fr) and "roll" not in fr
    assert fr["tyre"] == np.maximum(fr["tyre_front"], fr["tyre_rear"]).tolist()
    assert (out / "frequency_pitch.png").exists() and not (out / "frequency_roll.png").exists()
    for args, msg in ((["--controllers", "passive,hinf"], "designed for the quarter car"),):
        assert main(["benchmark", "--vehicle", "half", *args, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip()
        assert msg in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "x").exists()
