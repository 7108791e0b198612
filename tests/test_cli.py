"""The command line: outputs, and every bad input -> exit 2, one line, nothing overwritten."""

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from semiactive.cli.main import main
from semiactive.io.files import ResultFolder, verify_result_folder


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_writes_all_outputs(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["--controller", "constant", "--voltage", "1.5", "--road", "bump", "--duration", "2"]
    code, stdout, _ = run(capsys, "simulate", *args, "--dt", "2e-4", "--out", str(out))
    assert code == 0
    for name in ("timeseries.csv", "metrics.json", "config.json", "signals.png"):
        assert (out / name).stat().st_size > 0
    metrics = json.loads((out / "metrics.json").read_text())
    config = json.loads((out / "config.json").read_text())
    assert set(metrics) >= {"J1", "J2", "J3", "J4", "J5", "J6"}
    assert metrics["J6"] == pytest.approx(1.5)
    assert set(config["vehicle"]) == {"vehicle", "m1", "m2", "c", "k1", "k2"}
    assert set(config["dampers"][0]) >= {"sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b",
                                         "a0", "v_max"}  # fmt: skip
    assert config["controller"] == {"controller": "constant", "voltage": 1.5}
    assert config["dt"] == 2e-4 and config["road"][0]["road"] == "bump" and "version" in config
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert data.shape == (10001, 10)


def test_paper_road_metrics_have_stages(tmp_path, capsys):
    code, *_ = run(capsys, "simulate", "--road", "paper", "--dt", "5e-4", "--out", str(tmp_path))
    assert code == 0
    stages = json.loads((tmp_path / "metrics.json").read_text())["stages"]
    assert list(stages) == ["adaptation", "bump", "sine", "cgrade"]


def test_param_override_is_recorded(tmp_path, capsys):
    code, *_ = run(capsys, "simulate", "--road", "sine", "--duration", "0.5", "--param", "m2=350",
                   "--param", "sigma_b=10", "--out", str(tmp_path))  # fmt: skip
    config = json.loads((tmp_path / "config.json").read_text())
    assert (
        code == 0 and config["vehicle"]["m2"] == 350.0 and config["dampers"][0]["sigma_b"] == 10.0
    )


def _bad_road_files(tmp_path):
    files = {
        "header.csv": "time,disp\n0,0\n1,0\n",
        "nan.csv": "t,d\n0,0\n0.5,nan\n1,0\n",
        "order.csv": "t,d\n0,0\n1,0\n1,0.1\n",
        "short.csv": "t,d\n0,0\n",
        "negative.csv": "t,d\n-0.5,0\n-0.25,0.01\n0,0\n1,0\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return files


BAD = [
    (["--dt", "0"], "dt"),
    (["--dt", "-1e-4"], "dt"),
    (["--duration", "0"], "duration"),
    (["--duration", "-3"], "duration"),
    (["--road", "gravel"], "unknown road"),
    (["--controller", "skyhoook"], "unknown controller"),
    (["--controller", "constant", "--voltage", "-1"], "voltage"),
    (["--param", "m2=-300"], "m2"),
    (["--param", "sigma_0=-1"], "sigma_0"),
    (["--param", "mass=3"], "unknown parameter"),
    (["--road", "{tmp}/header.csv"], "header.csv"),
    (["--road", "{tmp}/nan.csv"], "nan.csv"),
    (["--road", "{tmp}/order.csv"], "order.csv"),
    (["--road", "{tmp}/short.csv"], "short.csv"),
    (["--road", "{tmp}/missing.csv"], "missing.csv"),
    (["--dt", "abc"], "dt"),
    # nothing silently changed: each of these was once applied without a word
    (["--controller", "constant", "--voltage", "100"], "exceeds the damper's v_max = 5 V"),
    (["--controller", "constant", "--voltage", "6", "--param", "v_max=8"], None),  # allowed
    (["--controller", "skyhook", "--voltage", "3"], "voltage of --controller constant"),
    (["--record-dt", "0.5"], "longer than the run (0.2 s)"),
    (["--dt", "3e-4"], "0.2 s is not a whole number of steps dt = 0.0003 s (666.6666667 steps)"),
    (["--param", "m2=400", "--param", "m2=450"], "m2 is given twice (400 and 450)"),
    (["--tracks", "identical"], "--tracks is for the full car"),
    (["--vehicle", "half", "--tracks", "independent"], "the half car has one track"),
    (["--road", "{tmp}/negative.csv"], "negative.csv line 2: 2 row(s) at negative times"),
]


@pytest.mark.parametrize("args, needle", BAD)
def test_bad_input_exit_2_one_line_nothing_overwritten(tmp_path, capsys, args, needle):
    _bad_road_files(tmp_path)
    out = tmp_path / "out"
    sentinel = {n: f"previous {n}" for n in ("timeseries.csv", "metrics.json", "config.json")}
    with ResultFolder(out, "simulate") as folder:  # an earlier result
        for n, text in sentinel.items():
            folder.write_text(n, text)
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    code, stdout, err = run(capsys, "simulate", "--duration", "0.2", *args, "--out", str(out))
    if needle is None:  # the case next to a refused one that is fine
        assert code == 0, err
        cfg = json.loads((out / "config.json").read_text())
        assert cfg["controller"]["voltage"] == 6.0 and cfg["dampers"][0]["v_max"] == 8.0
        return
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("semiactive: error:")
    assert "Traceback" not in err
    for n, text in sentinel.items():
        assert (out / n).read_text() == text
    assert verify_result_folder(out) == []


def test_duration_beyond_road_file_rejected(tmp_path, capsys):
    (tmp_path / "r.csv").write_text("t,d\n0,0\n1,0.01\n2,0\n")
    code, _, err = run(capsys, "simulate", "--road", str(tmp_path / "r.csv"), "--duration", "5",
                       "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "ends at 2.0 s" in err
    code, *_ = run(capsys, "simulate", "--road", str(tmp_path / "r.csv"), "--out",
                   str(tmp_path / "o"))  # fmt: skip
    assert code == 0
    assert json.loads((tmp_path / "o" / "config.json").read_text())["duration"] == pytest.approx(2)


def test_console_script_bad_input_has_no_traceback():
    """Through a real process: exit status 2 and a single stderr line."""
    proc = subprocess.run([sys.executable, "-m", "semiactive.cli.main", "simulate", "--dt", "-1"],
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "dt must be > 0" in proc.stderr


# -- v2: vehicles, failures (exit 3), progress ------------------------------------------------
@pytest.mark.parametrize("dt", ["0.01", "0.1"])
def test_step_beyond_the_stable_range_exits_3_and_writes_nothing(tmp_path, capsys, dt):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "simulate", "--road", "bump", "--dt", dt, "--out", str(out))
    lines = err.strip().splitlines()
    assert code == 3, err
    assert lines[-1].startswith("semiactive: simulation failed")
    assert "needs dt <=" in lines[-1] and "Traceback" not in err
    assert not out.exists()


def test_paper_with_a_step_beyond_the_stable_range_exits_3_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "p"
    code, _, err = run(capsys, "paper", "--dt", "0.01", "--out", str(out))
    assert code == 3 and "needs dt <=" in err and not out.exists()


@pytest.mark.parametrize("param", ["m2=1e-9", "k1=1e12"])
def test_meaningless_parameters_exit_2(tmp_path, capsys, param):
    code, _, err = run(capsys, "simulate", "--param", param, "--out", str(tmp_path / "o"))
    assert code == 2 and "physically meaningful" in err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("vehicle, columns", [
    ("half", ["t[s]", "d_front[m]", "d_rear[m]", "heave[m]", "pitch[rad]", "x_front[m]"]),
    ("full", ["t[s]", "d_fl[m]", "d_fr[m]", "d_rl[m]", "d_rr[m]", "heave[m]", "pitch[rad]",
              "roll[rad]"]),
])  # fmt: skip
def test_simulate_half_and_full_car(tmp_path, capsys, vehicle, columns):
    out = tmp_path / vehicle
    code, stdout, _ = run(capsys, "simulate", "--vehicle", vehicle, "--road", "iso-C",
                          "--duration", "1", "--controller", "constant", "--param", "m_body=800",
                          "--out", str(out))  # fmt: skip
    assert code == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[: len(columns)] == columns and "pitch_ddot[rad/s^2]" in header
    config = json.loads((out / "config.json").read_text())
    assert config["vehicle"]["vehicle"] == vehicle and config["vehicle"]["m_body"] == 800.0
    assert len(config["dampers"]) == (2 if vehicle == "half" else 4)


def test_quarter_car_controllers_refuse_other_vehicles(tmp_path, capsys):
    code, _, err = run(capsys, "simulate", "--vehicle", "half", "--controller", "hinf",
                       "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "designed for the quarter car" in err


LONG_RUN = ["-m", "semiactive.cli.main", "simulate", "--road", "iso-B", "--duration", "4000",
            "--record-dt", "0.1"]  # fmt: skip
"""4e7 steps: about 4 s, long enough for a progress bar."""


@pytest.mark.slow
def test_progress_bar_only_when_stderr_is_a_terminal(tmp_path):
    """The same long run: a bar on a (pseudo-)terminal, nothing when stderr is a pipe."""
    import os
    import pty

    proc = subprocess.run([sys.executable, *LONG_RUN, "--out", str(tmp_path / "a")],
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0 and "step/s" not in proc.stderr and "%|" not in proc.stderr
    primary, secondary = pty.openpty()
    proc = subprocess.Popen([sys.executable, *LONG_RUN, "--out", str(tmp_path / "b")],
                            stdout=subprocess.DEVNULL, stderr=secondary)  # fmt: skip
    os.close(secondary)
    chunks = []
    while True:
        try:
            data = os.read(primary, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    assert proc.wait() == 0
    text = b"".join(chunks).decode(errors="replace")
    assert "iso-B" in text and "%|" in text and "step" in text


def test_progress_bar_on_a_terminal(capsys):
    import io

    from semiactive.cli.common import step_progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    bar = step_progress("passive", stream=stream, min_seconds=0.0)
    for done in (1000, 2000, 4000):
        bar(done, 4000 * 10)
    bar.close()
    assert "passive" in stream.getvalue() and "step" in stream.getvalue()
    quiet = io.StringIO()  # not a terminal
    bar = step_progress("passive", stream=quiet, min_seconds=0.0)
    bar(1000, 10_000)
    assert quiet.getvalue() == ""


def test_a_road_file_not_of_whole_steps_runs_its_last_whole_step(tmp_path, capsys):
    """The default duration of a road file is its span, down to a whole step: 0.20005 s at
    dt = 1e-4 runs 2000 steps, 0.2 s, stated in a note and in config.json."""
    (tmp_path / "r.csv").write_text("t,d\n0,0\n0.1,0.01\n0.20005,0\n")
    out = tmp_path / "o"
    code, _, err = run(capsys, "simulate", "--road", str(tmp_path / "r.csv"), "--no-plot",
                       "--out", str(out))  # fmt: skip
    assert code == 0, err
    assert "note: the run ends at 0.2 s, the last whole step of dt = 0.0001 s" in err
    assert json.loads((out / "config.json").read_text())["duration"] == pytest.approx(0.2, 1e-12)


def test_time_grid_notes_a_duration_that_is_not_whole_steps():
    """The library runs to the nearest whole step and says so (3.33 steps -> 3: 0.0009 s)."""
    from semiactive.sim.timegrid import check_whole_steps, time_grid, whole_steps

    n, stride, notes = time_grid(0.001, 3e-4)
    assert (n, stride) == (3, 1) and notes == [
        "the run is 3 whole steps of dt = 0.0003 s: 0.0009 s, not the 0.001 s asked for"
    ]
    assert time_grid(22.0, 1e-4)[2] == []  # 220000 steps within rounding: no note
    assert whole_steps(0.001, 3e-4) == pytest.approx(9e-4, abs=1e-15)
    assert whole_steps(22.0, 1e-4) == 22.0
    check_whole_steps("--duration", 0.3, 1e-4)  # 0.3 / 1e-4 = 2999.9999999999995: whole
    with pytest.raises(ValueError, match="choose 0.0009 s or 0.0012 s"):
        check_whole_steps("--duration", 0.001, 3e-4)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["paper", "--dt", "3e-4"], "the paper's 22 s timeline is not a whole number of steps"),
        (["benchmark", "--controllers", "passive", "--roads", "bump", "--duration", "0.12345",
          "--dt", "1e-4"], "(1234.5 steps): choose 0.1234 s or 0.1235 s"),
        (["benchmark", "--controllers", "passive", "--dt", "3e-4", "--duration", "0.3"],
         "the paper road's 22 s"),
        (["mismatch", "--controllers", "passive", "--roads", "bump", "--duration", "0.12345"],
         "0.12345 s is not a whole number of steps"),
        (["mismatch", "--controllers", "passive", "--roads", "{tmp}/r.csv", "--duration", "0.5"],
         "exceeds the road file r.csv, which ends at 0.2 s"),
        (["simulate", "--duration", "0.1", "--dt", "0.2"], "(0.5 steps): choose 0.2 s, or"),
        (["simulate", "--controller", "constant", "--param", "v_max=2"],
         "the default --voltage 2.5 V exceeds the damper's v_max = 2 V"),
    ],
)  # fmt: skip
def test_other_commands_refuse_what_they_would_change(tmp_path, capsys, args, needle):
    """A duration that is not whole steps, a road file too short: refused by every command (a
    22 s timeline at dt = 3e-4 once ended in a KeyError traceback)."""
    (tmp_path / "r.csv").write_text("t,d\n0,0\n0.2,0.01\n")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    code, _, err = run(capsys, *args, "--out", str(tmp_path / "o"))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and needle in lines[0], err
    assert not (tmp_path / "o").exists()


def test_semiactive_alone_prints_its_help(capsys):
    code, out, err = run(capsys)
    assert code == 0 and err == ""
    code_h, help_text, _ = run(capsys, "--help")
    assert out == help_text and out.startswith("Usage: semiactive") and "simulate" in out


def test_a_result_is_never_written_inside_another(tmp_path, capsys):
    """A result folder inside another is refused (the outer one would hold a file its manifest
    does not list); an outer folder that holds one, written before this was refused, can still
    be replaced."""
    import shutil

    outer = tmp_path / "outer"
    args = ("simulate", "--road", "bump", "--duration", "0.1", "--no-plot")
    assert run(capsys, *args, "--out", str(outer))[0] == 0
    code, _, err = run(capsys, *args, "--out", str(outer / "inner" / "deeper"))
    assert code == 2 and f"is inside the result folder {outer}" in err
    assert len(err.strip().splitlines()) == 1 and verify_result_folder(outer) == []
    assert not (outer / "inner").exists()
    rig = Path(__file__).parent / "data" / "25mm0x25Hz1A.txt"
    code, _, err = run(capsys, "identify", str(rig), "--out",
                       str(outer / "p.toml"))  # fmt: skip
    assert code == 2 and "is inside the result folder" in err and not (outer / "p.toml").exists()
    study = tmp_path / "s.toml"
    study.write_text('[sweep]\ncontrollers = ["passive"]\nroad = "bump"\nduration = 0.1\n'
                     "runs = 1\n")  # fmt: skip
    code, _, err = run(capsys, "sweep", str(study), "--out", str(outer / "sw"), "--scheduler",
                       "inline")  # fmt: skip
    assert code == 2 and len(err.strip().splitlines()) == 1 and "inside the result" in err
    assert run(capsys, "sweep", str(study), "--out", str(tmp_path / "sw"), "--scheduler",
               "inline")[0] == 0  # fmt: skip
    code, _, err = run(capsys, *args, "--out", str(tmp_path / "sw" / "inner"))
    assert code == 2 and f"inside the result folder {tmp_path / 'sw'}" in err
    shutil.copytree(outer, tmp_path / "copy")
    shutil.move(tmp_path / "copy", outer / "nested")  # as an earlier version allowed
    assert verify_result_folder(outer) == [
        f"{outer / 'nested'}: not in the manifest (a result folder nested in this one)"
    ]
    code, _, err = run(capsys, *args, "--out", str(outer))
    assert code == 0, err
    assert verify_result_folder(outer) == [] and not (outer / "nested").exists()


# -- your damper everywhere: --damper FILE.toml -------------------------------------------------
SHIPPED_TESTS = ("25mm0x25Hz0A.txt", "25mm0x25Hz0x5A.txt", "25mm0x25Hz1A.txt")
"""Three of the shipped UTFSM tests (0, 0.5 and 1 A): a LuGre fit in about 2 s."""
SHORT = ["--road", "bump", "--duration", "2", "--dt", "2e-4", "--no-plot"]


def _package_file(name: str) -> Path:
    from importlib.resources import files

    return Path(str(files("semiactive") / "data" / name))


def _lugre_force(p: dict, ts: dict) -> np.ndarray:
    """Equation (2) with z' from (3), by hand, from a run's recorded signals."""
    xd, z, v = ts["x2_dot[m/s]"] - ts["x1_dot[m/s]"], ts["z[m]"], ts["v[V]"]
    return (p["sigma_a"] * z + p["sigma_0"] * z * v + p["sigma_1"] * (xd - p["a0"] * abs(xd) * z)
            + p["sigma_2"] * xd + p["sigma_b"] * xd * v)  # fmt: skip


def _series(folder: Path) -> dict:
    lines = (folder / "timeseries.csv").read_text().splitlines()
    data = np.loadtxt(lines[1:], delimiter=",")
    return dict(zip(lines[0].split(","), data.T, strict=True))


def test_identify_then_simulate_with_the_identified_damper(tmp_path, capsys):
    """`identify` on three of the shipped tests, then `simulate --damper` with its file:
    config.json records the file and its parameters, the recorded force is equation (2) with
    the file's parameters (and not the default's), the run differs from the default damper's,
    and a passive run with it is finite."""
    from semiactive.ident.datasets import utfsm_files

    shipped = utfsm_files()
    for name in SHIPPED_TESTS:
        (tmp_path / name).write_text(shipped[name])
    params = tmp_path / "params.toml"
    params.write_text("an older file, replaced")
    code, _, err = run(capsys, "identify", *(str(tmp_path / n) for n in SHIPPED_TESTS), "--out",
                       str(params))  # fmt: skip
    assert code == 0, err
    assert not list(tmp_path.glob(".params.toml*"))  # no probe or partial file left
    mine = tomllib.loads(params.read_text())["lugre"]
    default = tomllib.loads(_package_file("utfsm_lugre.toml").read_text())["lugre"]
    assert mine["sigma_b"] != pytest.approx(default["sigma_b"], rel=0.05)  # 3 tests, not 20

    runs = {}
    for label, extra in (("mine", ["--damper", str(params)]), ("default", [])):
        code, _, err = run(capsys, "simulate", "--controller", "constant", "--voltage", "2",
                           *SHORT, *extra, "--out", str(tmp_path / label))  # fmt: skip
        assert code == 0, err
        runs[label] = json.loads((tmp_path / label / "metrics.json").read_text())
    config = json.loads((tmp_path / "mine" / "config.json").read_text())
    assert config["damper"] == {"file": str(params.resolve()), "model": "lugre", **mine}
    assert all(config["dampers"][0][k] == v for k, v in mine.items())
    assert json.loads((tmp_path / "default" / "config.json").read_text())["damper"]["file"] is None
    ts = _series(tmp_path / "mine")
    f, scale = ts["f[N]"], np.max(np.abs(ts["f[N]"]))
    assert scale > 500.0  # the bump drives the damper
    assert np.max(np.abs(f - _lugre_force(mine, ts))) < 1e-6 * scale
    assert np.max(np.abs(f - _lugre_force(default, ts))) > 0.1 * scale
    for j in ("J4", "J5"):  # body acceleration and peak force: another damper, another ride
        assert runs["mine"][j] != pytest.approx(runs["default"][j], rel=0.05), j

    code, _, err = run(capsys, "simulate", "--controller", "passive", *SHORT, "--damper",
                       str(params), "--out", str(tmp_path / "passive"))  # fmt: skip
    metrics = json.loads((tmp_path / "passive" / "metrics.json").read_text())
    assert code == 0 and all(math.isfinite(metrics[f"J{i}"]) for i in (1, 2, 3, 4, 5)), metrics


def test_simulate_with_another_model_and_params_on_top(tmp_path, capsys):
    """The shipped Bouc-Wen file (identify --model all's pick) drives simulate; --param values
    of its model apply on top of the file, and both are recorded."""
    best = _package_file("utfsm_best.toml")
    values = tomllib.loads(best.read_text())["bouc-wen"]
    code, _, err = run(capsys, "simulate", "--controller", "constant", "--voltage", "2", *SHORT,
                       "--damper", str(best), "--param", "c1_a=20000", "--out",
                       str(tmp_path / "o"))  # fmt: skip
    assert code == 0, err
    config = json.loads((tmp_path / "o" / "config.json").read_text())
    assert config["damper"] == {"file": str(best.resolve()), "model": "bouc-wen",
                                **{**values, "c1_a": 20000.0}}  # fmt: skip
    assert config["dampers"][0]["model"] == "bouc-wen"
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert all(math.isfinite(metrics[f"J{i}"]) for i in range(1, 7))


def _damper_refusals(tmp_path) -> list[tuple[str, str, str]]:
    """(file, what the error says, extra option) for every refusal of a damper file."""
    bw = str(_package_file("utfsm_best.toml"))
    for name, text in (("syntax.toml", "[lugre\n"), ("empty.toml", "[other]\nx = 1\n"),
                       ("negative.toml", "[lugre]\nsigma_a = -1.0\nsigma_0 = 1.0\nsigma_1 = 1.0\n"
                        "sigma_2 = 1.0\nsigma_b = 1.0\na0 = 1.0\n")):  # fmt: skip
        (tmp_path / name).write_text(text)
    return [
        (str(tmp_path / "missing.toml"), "missing.toml: no such file", ""),
        (str(tmp_path / "syntax.toml"), "syntax.toml: not valid TOML", ""),
        (str(tmp_path / "empty.toml"), "empty.toml: no model table", ""),
        (str(tmp_path / "negative.toml"), "sigma_a must be >= 0", ""),
        (bw, "the modified LuGre damper model (lugre), not bouc-wen", "hinf"),
    ]


@pytest.mark.parametrize("command", ["simulate", "paper", "benchmark", "mismatch"])
def test_a_bad_damper_file_is_refused_before_any_run(tmp_path, capsys, monkeypatch, command):
    """Every refusal is exit 2 and one line naming the file and the reason, found before the
    command runs anything (its run is replaced by one that fails the test) and writes
    nothing. paper takes only lugre (the experiment is built on it)."""
    import semiactive.sim.engine
    import semiactive.studies.benchmark
    import semiactive.studies.mismatch
    import semiactive.studies.paper

    def ran(*args, **kwargs):
        raise AssertionError(f"{command} ran before refusing the damper file")

    for module, name in ((semiactive.sim.engine, "simulate"),
                         (semiactive.studies.paper, "run_paper"),
                         (semiactive.studies.benchmark, "run_benchmark"),
                         (semiactive.studies.mismatch, "run_mismatch")):  # fmt: skip
        monkeypatch.setattr(module, name, ran)
    out = tmp_path / "out"
    for file, needle, controller in _damper_refusals(tmp_path):
        args = [command, "--damper", file, "--out", str(out)]
        if controller and command == "simulate":
            args += ["--controller", controller]
        if controller:  # the default controllers of paper, benchmark and mismatch need lugre
            needle = ("the paper's experiment" if command == "paper" else "controller '", needle)
        code, _, err = run(capsys, *args)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, (file, err)
        assert lines[0].startswith("semiactive: error: ")
        assert all(n in lines[0] for n in np.atleast_1d(needle)), (file, err)
        assert Path(file).name in lines[0] and "Traceback" not in err
        assert not out.exists()


def test_the_damper_of_param_must_be_the_files_model(tmp_path, capsys):
    best = str(_package_file("utfsm_best.toml"))
    code, _, err = run(capsys, "simulate", "--damper", best, "--param", "sigma_a=1",
                       "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "unknown parameter 'sigma_a'" in err and "c0_a" in err
    code, _, err = run(capsys, "simulate", "--damper", best, "--param", "c0_a=-1",
                       "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and err.count("\n") == 1 and "c0_a must be" in err
    code, _, err = run(capsys, "simulate", "--param", "coil_tau=0.01", "--controller",
                       "optimal-preview", "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "optimal-preview needs a damper without coil lag" in err
    assert not (tmp_path / "o").exists()
