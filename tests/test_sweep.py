"""Monte Carlo studies: the study file, the table, Dask, kill-and-resume, failed runs."""

import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semiactive import QuarterCar, default_damper, simulate
from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.cli.main import main
from semiactive.control.controllers import Passive
from semiactive.control.laws import ADD, SHADD, SkyhookOnOff
from semiactive.control.registry import make_controller
from semiactive.core.errors import InputError
from semiactive.studies.sweep import Study, run_sweep
from semiactive.studies.sweep_report import summarize

# the module fixture runs once: every test of this module on one xdist worker
pytestmark = pytest.mark.xdist_group("sweep")

HERE = Path(__file__).parent

SMALL = """
[sweep]
controllers = ["passive", "skyhook-onoff", "skyhook"]
road = "iso-C"
duration = 0.5
runs = 7
chunk = 3
seed = 4
[vary]
m2 = { uniform = [250.0, 450.0] }
sigma_0 = { normal = [5.49e5, 5.49e4] }
"""


def _study(tmp_path, text, name="study.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _table(folder):
    return pq.read_table(Path(folder) / "results.parquet")


@pytest.fixture(scope="module")
def inline_small(tmp_path_factory):
    d = tmp_path_factory.mktemp("inline")
    study = Study.from_dict(__import__("tomllib").loads(SMALL))
    run_sweep(study, d / "out", scheduler="inline")
    return study, d / "out"


NEEDED = {"controllers": "['passive']", "road": "'bump'", "duration": "0.5", "runs": "3"}


def _sweep_table(**keys):
    """A [sweep] table with every key a study needs, ``keys`` (TOML literals) changed or added
    (None: left out)."""
    table = {**NEEDED, **keys}
    return "[sweep]\n" + "".join(f"{k} = {v}\n" for k, v in table.items() if v is not None)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        (_sweep_table(runz="5"), "runz"),
        (_sweep_table(runs="0"), "runs"),
        (_sweep_table(dt="-1.0"), "dt"),
        (_sweep_table(controllers="['passive', 'nope']"), "controllers"),
        (_sweep_table(road="'moon'"), "road"),
        (_sweep_table() + "[vary]\nmass = { uniform = [1.0, 2.0] }\n", "mass"),
        (_sweep_table() + "[vary]\nm2 = { gamma = [1.0, 2.0] }\n", "gamma"),
        (_sweep_table() + "[vary]\nm2 = { uniform = [450.0, 250.0] }\n", "m2"),
        (_sweep_table() + "[vary]\nm2 = { normal = [300.0, -1.0] }\n", "m2"),
        (_sweep_table() + "[vary]\nm2 = { uniform = [1.0] }\n", "m2"),
        (_sweep_table() + "[vary]\nm2 = 300.0\n", "m2"),
        (_sweep_table() + "[vary]\nm2 = { values = [300.0, 310.0] }\n", "2 values for 3 runs"),
        (_sweep_table() + "[vary]\nm2 = { values = [300.0, 'a', 1.0] }\n", "finite numbers"),
        (_sweep_table() + "[vary]\nm2 = { values = [] }\n", "m2: values"),
        (_sweep_table() + "[study]\nx = 1\n", "study"),
        ("not = toml = at all\n", "study.toml"),
        # a study names what it runs: nothing is taken from defaults
        ("", "no [sweep] table"),
        ("[vary]\nm2 = { uniform = [250.0, 450.0] }\n", "no [sweep] table"),
        ("[sweep]\n", "[sweep] is missing controllers, road, duration, runs"),
        (_sweep_table(runs=None), "[sweep] is missing runs (a study needs"),
        (_sweep_table(controllers=None, duration=None), "is missing controllers, duration ("),
        ("sweep = 3\n", "[sweep] must be a table"),
        # nothing silently changed
        (_sweep_table(duration="0.12345"), "0.12345 s is not a whole number of steps"),
        (_sweep_table(controllers="['constant']", voltage="100.0"), "outside 0..v_max = 5 V"),
    ],
)
def test_bad_study_files_exit_2_naming_the_key(tmp_path, capsys, text, key):
    p = _study(tmp_path, text)
    assert main(["sweep", str(p), "--out", str(tmp_path / "out"), "--scheduler", "inline"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("semiactive: error: ") and key in err
    assert not (tmp_path / "out").exists()


def test_the_needed_keys_make_a_study():
    """The four needed keys alone: a study, the other keys at their documented defaults."""
    import tomllib

    study = Study.from_dict(tomllib.loads(_sweep_table()))
    assert (study.controllers, study.road, study.duration, study.runs) == (("passive",), "bump",
                                                                           0.5, 3)  # fmt: skip
    rest = (study.dt, study.seed, study.road_seeds, study.chunk, study.voltage, study.vary)
    assert rest == (1e-4, 0, 1, 64, 2.5, {})


def test_values_give_each_run_its_value_and_survive_the_record():
    """``{ values = [...] }``: run i takes values[i] (a design given in full, beside a drawn
    parameter whose draws do not change); the study's record reads back the same study."""
    import tomllib

    text = _sweep_table() + "[vary]\nm2 = { values = [250.0, 300.0, 350.0] }\n"
    study = Study.from_dict(tomllib.loads(text))
    np.testing.assert_array_equal(study.draws()["m2"], [250.0, 300.0, 350.0])
    both = Study.from_dict(tomllib.loads(text + "k2 = { uniform = [1.5e4, 2.5e4] }\n"))
    drawn = Study.from_dict(tomllib.loads(_sweep_table() + "[vary]\nk2 = { uniform = [1.5e4, "
                                          "2.5e4] }\n"))  # fmt: skip
    np.testing.assert_array_equal(both.draws()["k2"], drawn.draws()["k2"])
    again = Study.from_json(json.loads(json.dumps(study.to_dict())))
    assert again == study and again.fingerprint() == study.fingerprint()
    short = replace(study, vary={"m2": ("values", (250.0, 300.0))})  # made in Python
    with pytest.raises(InputError, match="2 values for 3 runs"):
        short.draws()


@pytest.mark.slow
def test_the_batch_rows_equal_the_engine_on_the_drawn_vehicles(tmp_path):
    """The sweep's rows of two-state and force-tracking laws (the batch engine) against simulate
    on the same drawn car and damper, in every window of the paper's road: the force laws'
    inverse model and observer stay those of the nominal damper."""
    laws = {
        "passive": Passive(),
        "skyhook-onoff": SkyhookOnOff(),
        "add": ADD(),
        "sh-add": SHADD(),
        **{name: make_controller(name) for name in ("hybrid", "lqr-clipped", "hinf")},
    }
    study = Study(controllers=tuple(laws), duration=14.0, runs=2, chunk=2,
                  seed=1, road_seeds=2, vary={"m2": ("uniform", 250.0, 450.0),
                                              "sigma_2": ("normal", 1.4e3, 1e2)})  # fmt: skip
    run_sweep(study, tmp_path / "out", scheduler="inline")
    cols = _table(tmp_path / "out").to_pydict()
    assert cols["road_seed"] == [1, 2] * len(laws)
    base = default_damper()
    for row in range(2 * len(laws)):
        assert cols["status"][row] == "ok"
        road = study.make_road(cols["road_seed"][row] - study.seed)
        car = QuarterCar(m2=cols["m2"][row])
        damper = type(base)(**{**base.to_dict(), "sigma_2": cols["sigma_2"][row]})
        ctrl = laws[cols["controller"][row]]
        ref = simulate(road, ctrl, duration=14.0, dt=study.dt, vehicle=car, damper=damper)
        assert set(study.windows()) == {"all", "adaptation", "bump"}
        for w in study.windows():
            for j in INDEX_NAMES:
                assert cols[f"{w}.{j}"][row] == pytest.approx(ref.indices[w][j], rel=1e-10,
                                                              abs=1e-14), (row, w, j)  # fmt: skip


def test_a_half_car_study_drives_each_drawn_car_with_laws_built_for_the_nominal_one(tmp_path):
    """vehicle = "half": its parameters in [vary], every row what simulate gives on the drawn
    half car with the controller built for the nominal one (through simulate: the batch engine
    is the quarter car's); a quarter-car design or a quarter-car parameter is refused."""
    from semiactive.models.vehicles import HalfCar

    text = ('[sweep]\ncontrollers = ["passive", "skyhook"]\nroad = "iso-C"\nduration = 1.0\n'
            'runs = 2\nchunk = 2\nvehicle = "half"\n[vary]\nm_body = { uniform = [600.0, 800.0] }'
            '\n')  # fmt: skip
    study = Study.from_dict(tomllib.loads(text))
    run_sweep(study, tmp_path / "out", scheduler="inline")
    cols = _table(tmp_path / "out").to_pydict()
    for row in range(4):
        assert cols["status"][row] == "ok"
        car = HalfCar(m_body=cols["m_body"][row])
        ctrl = make_controller(cols["controller"][row], vehicle=HalfCar())  # the nominal car's
        ref = simulate(study.make_road(0), ctrl, duration=1.0, dt=study.dt, vehicle=car)
        for j in INDEX_NAMES:
            assert cols[f"all.{j}"][row] == pytest.approx(ref.indices["all"][j], rel=1e-12), j
    assert cols["all.J4"][0] != cols["all.J4"][1]  # the drawn cars differ
    with pytest.raises(InputError, match="designed for the quarter car, not the half car"):
        Study.from_dict(tomllib.loads(text.replace('"skyhook"', '"hinf"')))
    with pytest.raises(InputError, match="m2: unknown parameter"):
        Study.from_dict(tomllib.loads(text.replace("m_body =", "m2 =")))


SWEEP_HERE = """
import sys, tomllib
import pyarrow.parquet as pq
from semiactive.core import jit
from semiactive.studies.sweep import Study, run_sweep
run_sweep(Study.from_dict(tomllib.loads(sys.argv[1])), sys.argv[2], scheduler="inline")
table = pq.read_table(sys.argv[2] + "/results.parquet").to_pydict()
print(repr(table), jit.cache_stats()["semiactive.sim.batch.run_batch_kernel"])
"""


@pytest.mark.slow
def test_the_batch_kernel_compiled_here_or_loaded_from_the_cache_gives_the_same_bits(tmp_path):
    """The small study in a process that compiles the batch kernel and in one that loads it
    from the cache: the same table to the last bit (a function LLVM inlined when compiled in
    the same process, but called from the cache, once changed a skyhook run's J1 by 2e-16)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    outs = []
    for run in ("compiled", "loaded"):
        proc = subprocess.run([sys.executable, "-c", SWEEP_HERE, SMALL, str(tmp_path / run)],
                              capture_output=True, text=True, env=env, timeout=600)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-3000:]
        outs.append(proc.stdout.strip().splitlines()[-1])
    (table0, stats0), (table1, stats1) = (out.rsplit(" (", 1) for out in outs)
    assert stats0.startswith("0, 1") and stats1.startswith("1, 0")  # (hits, misses)
    assert table0 == table1 and "'skyhook'" in table0


def test_every_batch_controller_goes_through_the_batch_engine(monkeypatch):
    """A chunk of each of BATCH_CONTROLLERS runs without simulate (made to fail here), and a
    chunk of a law the batch engine does not run (adaptive) calls it."""
    import semiactive.sim.engine as engine
    from semiactive.studies.sweep import BATCH_CONTROLLERS, run_chunk

    class Called(Exception):
        pass

    def refuse(*args, **kwargs):
        raise Called

    monkeypatch.setattr(engine, "simulate", refuse)
    study = Study(controllers=BATCH_CONTROLLERS, duration=0.2, runs=2, chunk=2, road="bump",
                  vary={"m2": ("uniform", 250.0, 450.0)})  # fmt: skip
    for name in BATCH_CONTROLLERS:
        cols = run_chunk(study.to_dict(), name, 0, 2)
        assert cols["status"] == ["ok", "ok"], (name, cols["reason"])
    with pytest.raises(Called):
        run_chunk(Study(controllers=("adaptive",), duration=0.2, runs=1, chunk=1,
                        road="bump").to_dict(), "adaptive", 0, 1)  # fmt: skip


@pytest.mark.slow
def test_half_and_full_car_chunks_go_through_the_vehicle_batch_engine(monkeypatch):
    """A half- and a full-car chunk of every batch law but the quarter car's hinf runs without
    simulate and gives the indices simulate gives (the chunk again with the vehicle batch
    engine refused), two road realisations of 8 cars each in one chunk; a varied wheelbase
    (each car its own rear road inputs) goes through simulate."""
    import semiactive.sim.engine as engine
    import semiactive.sim.vehicle_batch as vb
    from semiactive.studies.sweep import BATCH_CONTROLLERS, run_chunk

    names = [c for c in BATCH_CONTROLLERS if not c.startswith("hinf")]
    real = engine.simulate
    calls: list[float] = []

    def guard(*a, **k):  # sh-add's design measures its crossing by simulate: runs of 0.3 s
        calls.append(k["duration"])
        return real(*a, **k)

    monkeypatch.setattr(engine, "simulate", guard)
    for vehicle, vary, runs in (("half", {"m_body": ("uniform", 600.0, 800.0)}, 16),
                                ("full", {"k_front": ("uniform", 1.6e4, 2.2e4)}, 16),
                                ("half", {"a": ("uniform", 1.0, 1.3)}, 2)):  # fmt: skip
        study = Study(controllers=tuple(names), duration=0.3, runs=runs, chunk=runs,
                      road="iso-C", vehicle=vehicle, vary=vary, voltage=1.5,
                      road_seeds=2 if runs == 16 else 1)  # fmt: skip
        batch = {}
        for c in names:
            calls.clear()
            batch[c] = run_chunk(study.to_dict(), c, 0, runs)
            through_simulate = calls.count(study.duration)
            assert through_simulate == (runs if "a" in vary else 0), (vehicle, c, calls)
        with monkeypatch.context() as mp:
            mp.setattr(vb, "vehicle_runs_in_batch", lambda *a: False)
            for c in names:
                ref = run_chunk(study.to_dict(), c, 0, runs)
                assert batch[c]["status"] == ref["status"] == ["ok"] * runs, (vehicle, c)
                for col in study.index_columns():
                    assert np.allclose(batch[c][col], ref[col], rtol=1e-10, atol=1e-14), (c, col)


def test_the_table_summary_and_report(inline_small):
    study, out = inline_small
    table = _table(out)
    cols = table.to_pydict()
    assert table.num_rows == study.runs * len(study.controllers)
    assert cols["controller"] == [c for c in study.controllers for _ in range(study.runs)]
    assert cols["run"] == list(range(study.runs)) * len(study.controllers)
    draws = study.draws()
    assert np.array_equal(cols["m2"][: study.runs], draws["m2"])
    assert np.array_equal(cols["m2"][study.runs :], np.tile(draws["m2"], 2))  # paired
    assert set(cols["status"]) == {"ok"}
    rows = summarize(table, study)
    key = "all.J4"
    x = np.array(cols[key])
    sky = next(r for r in rows if r["controller"] == "skyhook" and r["index"] == key)
    mine, passive = x[2 * study.runs :], x[: study.runs]
    assert sky["p50"] == pytest.approx(np.median(mine))
    assert sky["p5"] <= sky["p50"] <= sky["p95"]
    assert sky["p_beats_passive"] == pytest.approx(np.mean(mine < passive))
    assert next(r for r in rows if r["controller"] == "passive")["p_beats_passive"] is None
    html = (out / "report.html").read_text()
    assert "data:image/png;base64" in html and "<td>m2</td>" in html
    assert "<th>P(skyhook &lt; passive)</th>" in html and "{" not in html.split("<body>")[1]
    assert (out / "box_all.png").stat().st_size > 10_000
    md = (out / "summary.md").read_text()
    assert "P(skyhook-onoff < passive)" in md and "**all**" in md


def test_the_step_check_repeats_the_first_vehicles_at_half_the_step(inline_small):
    """summary.json's step check equals, for passive, the largest relative change of each
    index over the first vehicles computed here from ``simulate`` at dt / 2 deciding every dt
    (the vehicles rebuilt from the table's drawn parameters); a vehicle count of 7 < STEP_RUNS
    repeats all 7."""
    from semiactive.analysis.metrics import INDEX_NAMES
    from semiactive.models.dampers import default_damper
    from semiactive.models.parameters import with_plant_parameters
    from semiactive.models.vehicles import QuarterCar
    from semiactive.sim.engine import simulate
    from semiactive.studies.sweep import STEP_RUNS

    study, out = inline_small
    doc = json.loads((out / "summary.json").read_text())["step_error"]
    n = min(STEP_RUNS, study.runs)
    assert n == 7 and doc["dt_repeat"] == study.dt / 2 and doc["control_dt"] == study.dt
    assert [(r["controller"], r["seed"]) for r in doc["runs"]] == [
        (c, v) for c in study.controllers for v in range(n)]  # fmt: skip
    cols = _table(out).to_pydict()
    want: dict[str, float] = {}
    for v in range(n):  # passive's rows come first
        car, damper = with_plant_parameters(QuarterCar(), default_damper(),
                                            {k: cols[k][v] for k in ("m2", "sigma_0")})  # fmt: skip
        r = simulate(study.make_road(), None, duration=study.duration, dt=study.dt / 2,
                     control_dt=study.dt, vehicle=car, damper=damper)  # fmt: skip
        for j in INDEX_NAMES:
            coarse, fine = cols[f"all.{j}"][v], float(r.indices["all"][j])
            c = 0.0 if fine == coarse else abs(fine - coarse) / abs(coarse)
            want[j] = max(want.get(j, 0.0), c)
    got = doc["change"]["passive"]["all"]
    for j in INDEX_NAMES:
        assert got[j] == pytest.approx(want[j], rel=1e-6, abs=1e-13), j
    md = (out / "summary.md").read_text()
    assert "Step check" in md and ("no index changes" in md or "†" in md)


@pytest.mark.slow
def test_local_cluster_of_1_and_2_workers_give_the_inline_table(tmp_path, inline_small):
    study, ref = inline_small
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        rep = run_sweep(study, out, workers=workers)
        assert rep.failed == {} and rep.chunks == len(study.chunks())
        assert _table(out).equals(_table(ref)), workers


@pytest.mark.slow
def test_an_existing_cluster_and_a_killed_worker(tmp_path, inline_small, monkeypatch):
    """--scheduler tcp://...: the same table; a worker killed (SIGKILL) while it holds chunks
    costs their time, not the sweep (its nanny restarts it and Dask runs them again)."""
    from distributed import Client, LocalCluster

    study, _ = inline_small
    slow = replace(study, controllers=("slow_controller:SlowPassive", "passive"), chunk=1, runs=8)
    monkeypatch.syspath_prepend(str(HERE))
    ref = tmp_path / "ref"
    run_sweep(slow, ref, scheduler="inline")
    env = {"PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                      env=env) as cluster, Client(cluster) as client:  # fmt: skip
        pids = list(client.run(os.getpid).values())
        done = []

        def kill_when_started(done_runs, total, resumed):
            if done_runs >= 2 and not done:
                os.kill(pids[0], signal.SIGKILL)
                done.append(done_runs)

        rep = run_sweep(slow, tmp_path / "out", scheduler=cluster.scheduler_address,
                        progress=kill_when_started)  # fmt: skip
        broken = replace(slow, controllers=("passive", "slow_controller:BrokenPassive"))
        bad = run_sweep(broken, tmp_path / "bad", scheduler=cluster.scheduler_address)
    assert done and rep.failed == {}
    assert _table(tmp_path / "out").equals(_table(ref))
    # the broken controller's chunks failed with its reason; the others are kept
    assert sorted(bad.failed) == list(range(8, 16)) and bad.files == []
    assert all("a bug in the user's controller" in why for why in bad.failed.values())
    assert len(list((tmp_path / "bad" / "chunks").glob("chunk-*.parquet"))) == 8
    assert not (tmp_path / "bad" / "results.parquet").exists()


def test_failed_runs_are_rows_with_their_reason(tmp_path):
    """Invalid draws (a negative mass) and diverging vehicles (negative damping) are rows with
    a status and a reason, through both the batch and the engine; the sweep goes on."""
    study = Study(controllers=("passive", "skyhook"), road="bump", duration=1.0, runs=12,
                  chunk=5, seed=2, vary={"m2": ("normal", 300.0, 200.0),
                                         "sigma_2": ("uniform", -4e5, 4e5)})  # fmt: skip
    rep = run_sweep(study, tmp_path / "out", scheduler="inline")
    assert rep.failed == {}
    cols = _table(tmp_path / "out").to_pydict()
    status = np.array(cols["status"])
    ok = status == "ok"
    assert ok.any() and (~ok).any()
    for i in range(len(status)):
        values = [cols[c][i] for c in study.index_columns()]
        if ok[i]:
            assert np.isfinite(values).all() and cols["reason"][i] == ""
        else:
            assert np.isnan(values).all() and cols["reason"][i]
        if cols["m2"][i] < 0.1:
            assert status[i] == "invalid" and "m2" in cols["reason"][i]
    negative = np.array(cols["sigma_2"]) < -3e5
    assert not ok[negative & (np.array(cols["m2"]) > 100)].any()  # every one diverged
    assert (status == "invalid").any()
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "| J1 |" in md and "P(skyhook < passive)" in md and "Failed runs: passive" in md


def _shipped(name: str) -> str:
    from importlib.resources import files

    return (files("semiactive") / "data" / name).read_text(encoding="utf-8")


DAMPER_STUDY = """
[sweep]
controllers = ["constant"]
road = "iso-C"
duration = 0.5
runs = 2
chunk = 2
damper = "bw.toml"
[vary]
c0_a = { uniform = [1000.0, 3000.0] }
"""


def test_the_study_damper_file_is_beside_the_study_and_drives_every_run(tmp_path, monkeypatch):
    """``damper = "bw.toml"`` is found in the study file's folder (not the current one), its
    model's parameters are what [vary] draws, study.json records it, and each run is the
    engine's with the file's damper and the drawn value."""
    from semiactive.control.controllers import ConstantVoltage
    from semiactive.models.dampers import load_damper
    from semiactive.studies.sweep import run_chunk

    (tmp_path / "study").mkdir()
    (tmp_path / "here").mkdir()
    (tmp_path / "study" / "bw.toml").write_text(_shipped("utfsm_best.toml"))
    _study(tmp_path / "study", DAMPER_STUDY)
    monkeypatch.chdir(tmp_path / "here")
    study = Study.from_toml(Path("..") / "study" / "study.toml")
    bw = load_damper(tmp_path / "study" / "bw.toml")
    assert study.damper == {"file": str((tmp_path / "study" / "bw.toml").resolve()),
                            "model": "bouc-wen", **bw.to_dict()}  # fmt: skip
    assert study.nominal_damper() == bw and "damper" not in Study().to_dict()
    cols = run_chunk(study.to_dict(), "constant", 0, 2)
    assert cols["status"] == ["ok", "ok"] and cols["c0_a"][0] != cols["c0_a"][1]
    for row in range(2):
        drawn = replace(bw, c0_a=cols["c0_a"][row])
        ref = simulate(study.make_road(0), ConstantVoltage(2.5), duration=0.5, damper=drawn)
        for j in INDEX_NAMES:
            assert cols[f"all.{j}"][row] == pytest.approx(ref.indices["all"][j], rel=1e-12), j


def test_a_bad_study_damper_is_one_line_naming_the_key_and_the_file(tmp_path, capsys):
    (tmp_path / "bw.toml").write_text(_shipped("utfsm_best.toml"))
    sub = tmp_path / "sub"
    sub.mkdir()
    for text, needles in (
        ('[sweep]\ndamper = "bw.toml"\n', ["[sweep] damper:", "sub/bw.toml: no such file"]),
        ("[sweep]\ndamper = 3\n", ["[sweep] damper: a parameter file's path, got 3"]),
        ('[sweep]\ndamper = "../bw.toml"\ncontrollers = ["passive", "hinf"]\n',
         ["[sweep] damper:", "bw.toml: controller 'hinf' is built on the modified LuGre"]),
        ('[sweep]\ndamper = "../bw.toml"\n[vary]\nsigma_0 = { uniform = [1.0, 2.0] }\n',
         ["[vary] sigma_0: unknown parameter", "c0_a"]),
    ):  # fmt: skip
        keys = 'road = "bump"\nduration = 0.1\nruns = 2\n'  # the keys a study needs
        if "controllers" not in text:
            keys += 'controllers = ["passive"]\n'
        p = _study(sub, text.replace("[sweep]\n", "[sweep]\n" + keys))
        code = main(["sweep", str(p), "--out", str(tmp_path / "out"), "--scheduler", "inline"])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert all(n in err for n in needles), (needles, err)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_lugre_stiffness_study_is_not_given_to_the_batch_engine(tmp_path):
    """The batch engine knows the six LuGre parameters only: passive on a lugre-stiffness
    damper runs in the engine, so its accumulator stiffness k_acc is in every row."""
    from semiactive.control.controllers import Passive
    from semiactive.models.dampers import LuGreStiffness, damper_toml, load_damper
    from semiactive.studies.sweep import run_chunk

    stiff = LuGreStiffness(**default_damper().to_dict(), k_acc=2.0e4)
    (tmp_path / "ls.toml").write_text(damper_toml(stiff))
    p = _study(tmp_path, '[sweep]\ncontrollers = ["passive"]\nroad = "bump"\nduration = 1.5\n'
                         'runs = 1\nchunk = 1\ndamper = "ls.toml"\n')  # fmt: skip
    study = Study.from_toml(p)
    assert load_damper(tmp_path / "ls.toml") == stiff
    cols = run_chunk(study.to_dict(), "passive", 0, 1)
    ref = simulate(study.make_road(0), Passive(), duration=1.5, damper=stiff)
    lugre = simulate(study.make_road(0), Passive(), duration=1.5, damper=default_damper())
    assert cols["all.J1"][0] == pytest.approx(ref.indices["all"]["J1"], rel=1e-12)
    assert ref.indices["all"]["J1"] != pytest.approx(lugre.indices["all"]["J1"], rel=1e-3)


@pytest.mark.parametrize(
    "extra",
    [
        ["--scheduler", "nowhere"],
        ["--workers", "0"],
        pytest.param(["--scheduler", "tcp://127.0.0.1:1"], marks=pytest.mark.slow),
    ],
)  # 10 s connect timeout
def test_bad_options_exit_2_and_write_nothing(tmp_path, capsys, extra):
    p = _study(tmp_path, SMALL)
    assert main(["sweep", str(p), "--out", str(tmp_path / "out"), *extra]) == 2
    assert extra[-1] in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_the_folder_is_never_overwritten(tmp_path, inline_small):
    study, _ = inline_small
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    p = _study(tmp_path, SMALL)
    assert main(["sweep", str(p), "--out", str(tmp_path / "mine"), "--scheduler", "inline"]) == 2
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"
    assert main(["sweep", str(p), "--out", str(tmp_path / "new"), "--resume"]) == 2
    other = _study(tmp_path, SMALL.replace("runs = 7", "runs = 8"), "other.toml")
    run_sweep(study, tmp_path / "done", scheduler="inline")
    for args in ([str(p)], [str(other), "--resume"]):
        assert main(["sweep", *args, "--out", str(tmp_path / "done"), "--scheduler",
                     "inline"]) == 2  # fmt: skip


KILL = """
[sweep]
controllers = ["slow_controller:SlowPassive"]
road = "iso-C"
duration = 0.2
runs = 12
chunk = 1
[vary]
m2 = { uniform = [250.0, 450.0] }
"""


@pytest.mark.slow
def test_a_cluster_sweep_gives_its_workers_warnings_once_in_one_line(tmp_path):
    """A sweep whose runs go through simulate on 2 workers, with the shipped damper (fitted on
    slow rig tests): the envelope's warning reaches the command once per quantity, as one
    line, however many chunks and workers gave it."""
    p = _study(tmp_path, KILL.replace("runs = 12", "runs = 4"))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get(
        "PYTHONPATH", "")])}  # fmt: skip
    out = subprocess.run([sys.executable, "-c", "import sys; from semiactive.cli.main import "
                          "main; sys.exit(main(sys.argv[1:]))", "sweep", str(p), "--out",
                          str(tmp_path / "out"), "--workers", "2"], env=env,
                         capture_output=True, text=True, timeout=280)  # fmt: skip
    assert out.returncode == 0, out.stderr
    said = [ln for ln in out.stderr.splitlines() if "warning" in ln.lower()]
    assert said and all(
        ln.startswith(
            "semiactive: warning: simulate: the damper is driven outside the range it was fitted on"
        )
        for ln in said
    ), said
    for phrase in ("peak rod velocity", "stroke amplitude", "stroke frequency"):
        assert sum(phrase in ln for ln in said) <= 1, (phrase, said)


@pytest.mark.slow
def test_sigkill_then_resume_equals_an_uninterrupted_sweep(tmp_path):
    """A sweep killed (SIGKILL) after some chunks keeps them; --resume runs the rest, and the
    table equals an uninterrupted sweep's."""
    p = _study(tmp_path, KILL)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get(
        "PYTHONPATH", "")])}  # fmt: skip
    cmd = [sys.executable, "-c", "import sys; from semiactive.cli.main import main; "
           "sys.exit(main(sys.argv[1:]))", "sweep", str(p), "--scheduler", "inline"]  # fmt: skip
    # each chunk builds its controller for 0.3 s, so the 12 take 3.6 s or more while the poll
    # looks every 20 ms (deadline: 120 s, for a cold compile on a busy machine); a sweep that
    # still ended before three chunks were seen is tried again in a new folder
    for attempt in range(3):
        killed = tmp_path / f"killed-{attempt}"
        proc = subprocess.Popen([*cmd, "--out", str(killed)], env=env, start_new_session=True,
                                stderr=subprocess.PIPE)  # fmt: skip
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((killed / "chunks").glob("chunk-*.parquet"))) >= 3:
                break
            time.sleep(0.02)
        if proc.poll() is None:
            break
        assert proc.returncode == 0, proc.stderr.read().decode()[-2000:]
    assert proc.poll() is None, "three sweeps ended before three of their chunks were seen"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = len(list((killed / "chunks").glob("chunk-*.parquet")))
    assert 3 <= kept < 12 and not (killed / "results.parquet").exists()
    done = subprocess.run([*cmd, "--out", str(killed), "--resume"], env=env,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert f"({kept} from before)" in done.stdout
    whole = subprocess.run([*cmd, "--out", str(tmp_path / "whole")], env=env,
                           capture_output=True, text=True, timeout=300)  # fmt: skip
    assert whole.returncode == 0, whole.stderr
    assert _table(killed).equals(_table(tmp_path / "whole"))
    assert _table(killed).num_rows == 12


# -- the summary against hand computations on a table with failures ----------------------------
def _hand_table(study, rows):
    """A results table as the sweep writes it, from ``rows`` of (controller, run, status,
    {column: value}) (a column left out is NaN)."""
    import pyarrow as pa

    cols = {"controller": [], "run": [], "status": []}
    cols.update({c: [] for c in study.index_columns()})
    for ctrl, run, status, values in rows:
        cols["controller"].append(ctrl)
        cols["run"].append(run)
        cols["status"].append(status)
        for c in study.index_columns():
            cols[c].append(float(values.get(c, np.nan)))
    return pa.table(cols)


def _linear_percentile(values, p):
    """The p-th percentile by linear interpolation between the sorted values at rank
    p / 100 (n - 1) (Hyndman and Fan's definition 7), by hand."""
    v = sorted(values)
    r = p / 100.0 * (len(v) - 1)
    lo = int(math.floor(r))
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (r - lo) * (v[hi] - v[lo])


def _small_study():
    return Study(controllers=("passive", "skyhook", "add"), road="bump", duration=1.0, runs=21)


def _table_with_failures(study):
    """passive: run 5 failed, J1 = 100 elsewhere; skyhook: runs 3 and 7 failed, run 11 ran but
    its J1 is undefined (NaN), J1 = 10 run elsewhere; add: no failure, J1 = 50. The other
    indices are run + 1 on every successful run."""
    rows = []
    for ctrl in study.controllers:
        for run in range(21):
            failed = (ctrl, run) in {("passive", 5), ("skyhook", 3), ("skyhook", 7)}
            vals = {} if failed else {f"all.J{j}": run + 1.0 for j in range(2, 7)}
            if not failed:
                j1 = {"passive": 100.0, "skyhook": 10.0 * run, "add": 50.0}[ctrl]
                vals["all.J1"] = np.nan if (ctrl, run) == ("skyhook", 11) else j1
            rows.append((ctrl, run, "diverged" if failed else "ok", vals))
    return _hand_table(study, rows)


def test_summary_statistics_by_hand_on_a_table_with_failures():
    """skyhook's J1 over its 18 successful finite runs, 10 x {0..20} without 3, 7 and 11:
    mean (2100 - 210) / 18 = 105; sorted, p5 is at rank 0.05 * 17 = 0.85 (0 + 0.85 * 10 = 8.5),
    p50 at rank 8.5 (between 100 and 120: 110), p95 at rank 16.15 (between 190 and 200: 191.5;
    p90 would be 183). Failed runs are counted per controller (passive 1, skyhook 2, add 0),
    a NaN index of a successful run is not a failure. P(skyhook < passive) over the 17 runs
    where both have a J1 (skyhook's good runs without passive's failed run 5): J1 < 100 on runs
    0, 1, 2, 4, 6, 8, 9, so 7 / 17."""
    from semiactive.studies.sweep_report import summarize

    study = _small_study()
    rows = {(r["controller"], r["index"]): r for r in summarize(_table_with_failures(study),
                                                                study)}  # fmt: skip
    sky = rows[("skyhook", "all.J1")]
    assert (sky["n_ok"], sky["n_failed"]) == (18, 2)
    assert sky["mean"] == pytest.approx(105.0, rel=1e-12)
    assert (sky["p5"], sky["p50"], sky["p95"]) == pytest.approx((8.5, 110.0, 191.5), rel=1e-12)
    assert sky["p_beats_passive"] == pytest.approx(7 / 17, rel=1e-12)
    assert (rows[("skyhook", "all.J2")]["n_ok"], rows[("skyhook", "all.J2")]["n_failed"]) == (19, 2)
    for ctrl, failed in (("passive", 1), ("skyhook", 2), ("add", 0)):
        for col in study.index_columns():
            assert rows[(ctrl, col)]["n_failed"] == failed, (ctrl, col)
    assert rows[("passive", "all.J1")]["p_beats_passive"] is None
    assert rows[("add", "all.J1")]["p_beats_passive"] == 1.0  # 50 < 100 on all 20 common runs


def test_summary_markdown_by_hand():
    """The markdown cell is the median with the 5th-95th percentiles of the hand computation,
    and the failed runs are listed per controller."""
    from semiactive.studies.sweep_report import summarize, summary_markdown

    study = _small_study()
    md = summary_markdown(summarize(_table_with_failures(study), study), study)
    row = next(line for line in md.splitlines() if line.startswith("| J1 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:4] == ["100 (100 - 100)", "110 (8.5 - 191.5)", "50 (50 - 50)"]
    assert cells[4:] == [f"{7 / 17:.4g}", "1"]
    assert "Failed runs: passive 1, skyhook 2, add 0." in md


@settings(max_examples=25, deadline=None)
@given(
    status=st.lists(st.sampled_from(["ok", "ok", "ok", "diverged", "invalid"]), min_size=18,
                    max_size=18),
    values=st.lists(st.one_of(st.floats(-10.0, 10.0), st.just(float("nan"))), min_size=18,
                    max_size=18),
)  # fmt: skip
def test_summary_against_a_plain_twin(status, values):
    """Random statuses and values for 3 controllers x 6 runs (J1 random, the others the run
    number; failed rows keep their values, which must not count): every statistic against a
    plain loop over the rows."""
    from semiactive.studies.sweep_report import summarize

    study = Study(controllers=("passive", "skyhook", "add"), road="bump", duration=1.0, runs=6)
    rows = []
    for i, (s, x) in enumerate(zip(status, values, strict=True)):
        ctrl, run = study.controllers[i // 6], i % 6
        # a failed row's values (NaN in the sweep's tables) must not count even when finite
        vals = {"all.J1": x, **{f"all.J{j}": float(run) for j in range(2, 7)}}
        rows.append((ctrl, run, s, vals))
    got = {(r["controller"], r["index"]): r for r in summarize(_hand_table(study, rows), study)}
    j1 = {}
    for ctrl, run, s, vals in rows:
        if s == "ok" and not math.isnan(vals["all.J1"]):
            j1.setdefault(ctrl, {})[run] = vals["all.J1"]
    for ctrl in study.controllers:
        r = got[(ctrl, "all.J1")]
        mine = j1.get(ctrl, {})
        assert r["n_failed"] == sum(1 for c, _, s, _ in rows if c == ctrl and s != "ok")
        assert r["n_ok"] == len(mine)
        if not mine:
            assert r["mean"] is None and r["p50"] is None
            continue
        v = list(mine.values())
        assert r["mean"] == pytest.approx(sum(v) / len(v), rel=1e-12, abs=1e-12)
        for p in (5, 50, 95):
            assert r[f"p{p}"] == pytest.approx(_linear_percentile(v, p), rel=1e-12, abs=1e-12)
        both = sorted(set(mine) & set(j1.get("passive", {})))
        if ctrl == "passive" or not both:
            assert r["p_beats_passive"] is None
        else:
            want = sum(mine[k] < j1["passive"][k] for k in both) / len(both)
            assert r["p_beats_passive"] == pytest.approx(want, rel=1e-12)


# -- failed runs in the terminal and in the figures ---------------------------------------------
def _stable(m1, m2, dt):
    """Whether ``dt`` is inside the engine's stable range for this car (the engine's own
    largest stable step, found by bisection; the sweep checks each vehicle another way)."""
    from semiactive.sim.engine import largest_stable_step

    return largest_stable_step(QuarterCar(m1=m1, m2=m2), (default_damper(),))[0] >= dt


def test_a_sweep_in_which_every_run_fails_exits_3_and_writes_its_folder(tmp_path, capsys):
    """Wheels of 2-5 kg need a step below 0.7 ms: at dt = 1 ms no run can start. Exit 3, one
    line that says so with the count per controller and reason, nothing on stdout; the folder
    holds the table, the summary, the figure and the report all the same."""
    vary = "[vary]\nm1 = { uniform = [2.0, 5.0] }\n"
    text = _sweep_table(controllers="['passive', 'skyhook-onoff']", duration="0.2", runs="5",
                        dt="1e-3", chunk="3") + vary  # fmt: skip
    study = Study.from_toml(_study(tmp_path, text))
    assert not any(_stable(m1, 300.0, 1e-3) for m1 in study.draws()["m1"])
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "study.toml"), "--out", str(out), "--scheduler",
                 "inline"]) == 3  # fmt: skip
    got = capsys.readouterr()
    lines = [x for x in got.err.splitlines() if not x.startswith("sweep: ")]
    assert lines == [f"semiactive: simulation failed: no run succeeded (10 of 10 runs failed: "
                     f"passive 5 (step too large), skyhook-onoff 5 (step too large)); the table "
                     f"and the reasons are in {out}/"]  # fmt: skip
    assert got.out == ""
    assert {"results.parquet", "summary.md", "box_all.png", "report.html"} <= {
        p.name for p in out.iterdir()}  # fmt: skip
    assert set(_table(out).column("status").to_pylist()) == {"step_too_large"}


def test_failed_runs_are_counted_per_controller_and_reason(tmp_path, capsys):
    """Seed 3 draws 3 negative body masses (invalid) and, among the others, 2 wheels too light
    for dt = 1 ms (step too large), for each controller: one line with those counts, most
    frequent first, then the usual result (exit 0)."""
    text = _sweep_table(controllers="['passive', 'skyhook-onoff']", duration="0.2", runs="12",
                        dt="1e-3", chunk="5", seed="3") + (
        "[vary]\nm2 = { normal = [300.0, 200.0] }\nm1 = { uniform = [3.0, 40.0] }\n")  # fmt: skip
    study = Study.from_toml(_study(tmp_path, text))
    d = study.draws()
    invalid = d["m2"] < 0.1  # QuarterCar's range of a mass starts at 0.1 kg
    unstable = ~invalid & ~np.array([_stable(a, max(b, 0.1), 1e-3)
                                     for a, b in zip(d["m1"], d["m2"], strict=True)])  # fmt: skip
    assert (invalid.sum(), unstable.sum()) == (3, 2)
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "study.toml"), "--out", str(out), "--scheduler",
                 "inline"]) == 0  # fmt: skip
    got = capsys.readouterr()
    lines = [x for x in got.err.splitlines() if not x.startswith("sweep: ")]
    each = "5 (3 invalid parameters, 2 step too large)"
    assert lines == [f"semiactive: 10 of 24 runs failed: passive {each}, skyhook-onoff {each}"]
    assert f"wrote {out}/" in got.out
    cols = _table(out).to_pydict()
    want = ["invalid" if i else "step_too_large" if u else "ok"
            for i, u in zip(invalid, unstable, strict=True)]  # fmt: skip
    assert cols["status"] == want * 2


def _panels(fig):
    """Per panel (J1 .. J6): its texts as (text, x, rotation), its tick labels, and whether
    it drew a box."""
    out = []
    for ax in fig.axes:
        texts = [(t.get_text(), t.get_position()[0], t.get_rotation()) for t in ax.texts]
        ticks = [t.get_text() for t in ax.get_xticklabels()]
        out.append((texts, ticks, len(ax.lines) > 0))
    return out


def test_box_plots_say_where_there_are_no_successful_runs():
    """passive: every run a value; skyhook: every run failed; add: succeeded, but J6 is NaN
    (undefined) on every run. Each panel: skyhook's place (x = 2) says "no successful runs"
    (J6 also add's, x = 3), the others are boxes; a table in which every run failed: one
    message in the middle of each panel, no box."""
    from semiactive.studies.sweep_report import NO_DATA, boxplot_figures

    study = _small_study()
    rows = []
    for ctrl in study.controllers:
        for run in range(21):
            vals = {f"all.J{j}": run + 1.0 for j in range(1, 7)}
            if ctrl == "add":
                vals["all.J6"] = np.nan
            rows.append((ctrl, run, "diverged" if ctrl == "skyhook" else "ok", vals))
    (fig,) = boxplot_figures(_hand_table(study, rows), study).values()
    for j, (texts, ticks, boxes) in enumerate(_panels(fig), start=1):
        empty = [2, 3] if j == 6 else [2]
        assert texts == [(NO_DATA, x, 90.0) for x in empty], j
        assert ticks == ["passive", "skyhook (0 of 21)",
                         "add (0 of 21)" if j == 6 else "add"]  # fmt: skip
        assert boxes
    failed = [(c, r, "invalid", {}) for c, r, _, _ in rows]
    (fig,) = boxplot_figures(_hand_table(study, failed), study).values()
    for texts, _, boxes in _panels(fig):
        assert texts == [(NO_DATA, 0.5, 0.0)] and not boxes


# -- Ctrl-C ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "where",
    [
        # 6 s once the workers' numba cache is warm, 50 s on a machine where it is not
        pytest.param(["--workers", "2"], marks=pytest.mark.slow, id="local-cluster"),
        pytest.param(["--scheduler", "inline"], id="inline"),
    ],
)
def test_ctrl_c_is_one_line_and_keeps_the_chunks(tmp_path, where):
    """SIGINT to the whole process group (a terminal's Ctrl-C: the embedded cluster's workers
    get it too) once the 4 chunks of 0.3 s are written and those of 3 s, holding the GIL, are
    running (a worker busy when the cluster closes is where distributed logs errors): exit
    130, the progress lines and one line saying what was kept (no traceback, no blank line),
    every process of the group gone, and the chunks written before the signal intact."""
    from ctrl_c import Command, group_ends

    text = KILL.replace("runs = 12", "runs = 4").replace(
        '["slow_controller:SlowPassive"]',
        '["slow_controller:SlowPassive", "slow_controller:BusyPassive"]')  # fmt: skip
    p = _study(tmp_path, text)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get(
        "PYTHONPATH", "")])}  # fmt: skip
    # the 4 chunks of 3 s take 6 s or more after the short ones while the poll looks every
    # 20 ms; a sweep that still outpaced it (a busy machine) is tried again in a new folder
    for attempt in range(3):
        out = tmp_path / f"out-{attempt}"
        chunks = out / "chunks"
        cmd = Command(["sweep", p, "--out", out, *where], env=env)
        try:
            four = cmd.wait_until(lambda c=chunks: len(list(c.glob("chunk-*.parquet"))) >= 4)
            before = {q.name: q.read_bytes() for q in chunks.glob("chunk-*.parquet")}
            if four and len(before) < 8:
                marker = (out / "study.json").read_bytes()
                code, lines = cmd.ctrl_c()
                break
        finally:
            cmd.kill()
        assert cmd.proc.returncode in (0, -signal.SIGKILL), cmd.lines
    else:
        pytest.fail("three sweeps wrote every chunk before the poll saw four")
    kept = sorted(chunks.iterdir())
    assert code == 130, lines
    # progress, and the one-line warning that the runs leave the damper's fit envelope
    envelope = "semiactive: warning: simulate: the damper is driven outside the range it was"
    assert all(x.startswith(("sweep: ", envelope)) for x in lines[:-1]), lines
    assert lines[-1] == (f"semiactive: interrupted; {len(kept)} of 8 chunks are kept in "
                         f"{chunks}; run again with --resume to finish the sweep")  # fmt: skip
    assert group_ends(cmd.proc.pid), "a worker process outlived the command"
    assert 4 <= len(before) <= len(kept), (sorted(before), kept, lines)
    assert all(q.name.startswith("chunk-") and q.suffix == ".parquet" for q in kept)  # no partial
    assert all(before[n] == (chunks / n).read_bytes() for n in before)
    assert all(pq.read_table(q).column("status").to_pylist() == ["ok"] for q in kept)
    assert (out / "study.json").read_bytes() == marker
    if len(kept) < 8:  # (the last ones may have come in between the look and the signal)
        assert sorted(q.name for q in out.iterdir()) == ["chunks", "study.json"]
    assert sorted(q.name for q in out.iterdir()) == ["chunks", "study.json"]
