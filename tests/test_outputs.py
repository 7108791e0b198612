"""Outputs you can trust: strict JSON, result folders replaced whole or not at all (also when
the writing process is interrupted or killed), one CSV reader, the time-series formats."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semiactive import InputError, simulate
from semiactive.cli.main import main
from semiactive.control.adaptive import ESTIMATE_NAMES
from semiactive.io.csvtable import Column, read_csv_table
from semiactive.io.files import (
    MANIFEST,
    ResultFolder,
    check_output_dir,
    strict_json,
    verify_result_folder,
    write_json_atomic,
)
from semiactive.models.roads import BumpRoad, CsvRoad
from semiactive.studies.benchmark import BOUND, BenchmarkConfig, BenchmarkResults
from semiactive.studies.frequency import FrequencyResponse


def strict_load(text: str):
    """A strict parser: NaN, Infinity and -Infinity are not JSON."""

    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


# -- strict JSON ----------------------------------------------------------------------------------
def test_strict_json_has_no_nan_or_infinity_and_says_why():
    doc = {"J1": math.nan, "a": {"b": [1.0, math.inf, -math.inf]}, "n": np.float64(2.5),
           "ok": 1}  # fmt: skip
    text = strict_json(doc, reasons=lambda place: "road is zero" if place == "J1" else None)
    back = strict_load(text)
    assert back["J1"] is None and back["a"]["b"] == [1.0, None, None] and back["n"] == 2.5
    assert back["undefined"] == {"J1": "road is zero", "a.b[1]": "inf (overflow)",
                                 "a.b[2]": "-inf (overflow)"}  # fmt: skip
    assert "undefined" not in strict_load(strict_json({"x": 1.0}))
    with pytest.raises(ValueError):  # the standard library would write a NaN token
        strict_load(json.dumps({"x": math.nan}))


def test_metrics_json_of_a_zero_road_is_strict_with_reasons(tmp_path, capsys):
    """J1-J3 are ratios to ||d||: on a road that is zero they are undefined; metrics.json says
    so with null and a reason, and parses with a strict parser."""
    road = tmp_path / "flat.csv"
    road.write_text("t,d\n0,0\n1,0\n")
    code, *_ = run(capsys, "simulate", "--road", str(road), "--no-plot", "--out",
                   str(tmp_path / "o"))  # fmt: skip
    assert code == 0
    metrics = strict_load((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["J1"] is None and metrics["J4"] == 0.0
    assert "ratio to the road's L2 norm" in metrics["undefined"]["J1"]
    for name in ("config.json", MANIFEST):
        strict_load((tmp_path / "o" / name).read_text())


# -- result folders ------------------------------------------------------------------------------
def _result(path, text="old"):
    with ResultFolder(path, "test") as folder:
        folder.write_text("a.txt", text)
        folder.write_json("b.json", {"x": 1.0})


def test_result_folder_is_replaced_whole(tmp_path):
    out = tmp_path / "r"
    _result(out, "old")
    assert verify_result_folder(out) == [] and (out / "a.txt").read_text() == "old"
    with ResultFolder(out, "test") as folder:
        folder.write_text("c.txt", "new")
    assert sorted(p.name for p in out.iterdir()) == ["c.txt", MANIFEST]  # a.txt, b.json gone
    assert verify_result_folder(out) == []
    assert [p.name for p in tmp_path.iterdir()] == ["r"]  # no temporary left behind


def test_an_error_while_writing_leaves_the_old_folder(tmp_path):
    out = tmp_path / "r"
    _result(out, "old")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(RuntimeError, match="boom"), ResultFolder(out, "test") as folder:
        folder.write_text("a.txt", "half of the new result")
        raise RuntimeError("boom")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def test_a_folder_with_other_files_is_refused(tmp_path):
    """Replacing a folder whole must lose nothing that semiactive did not write."""
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    with pytest.raises(InputError, match="holds files semiactive did not write .thesis.tex."):
        ResultFolder(tmp_path / "mine", "test")
    out = tmp_path / "r"
    _result(out)
    (out / "notes.txt").write_text("added by the user")
    with pytest.raises(InputError, match="notes.txt"):
        check_output_dir(out)
    check_output_dir(tmp_path / "new" / "deep")  # does not exist yet: fine
    (tmp_path / "empty").mkdir()
    check_output_dir(tmp_path / "empty")


def test_out_on_a_file_says_a_directory_is_expected(tmp_path, capsys):
    f = tmp_path / "afile.txt"
    f.write_text("keep")
    code, _, err = run(capsys, "simulate", "--duration", "0.1", "--out", str(f))
    assert code == 2 and err.strip() == f"semiactive: error: --out {f}: is a file; a directory " \
        "is expected"  # fmt: skip
    assert f.read_text() == "keep"


def test_write_errors_name_the_users_path_not_a_temporary_one(tmp_path, capsys):
    """A folder that cannot be created (here under /sys, which refuses even root; or a
    read-only folder for other users) gives one line naming the user's path."""
    target = Path("/sys/semiactive-test-out")
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        target = ro / "o"
    code, _, err = run(capsys, "simulate", "--duration", "0.1", "--no-plot", "--out",
                       str(target))  # fmt: skip
    assert code == 2 and err.startswith(f"semiactive: error: cannot write {target} ("), err
    assert "partial" not in err and err.count("\n") == 1


def test_write_json_atomic_names_the_path(tmp_path):
    with pytest.raises(InputError, match=r"cannot write .*nowhere.*b\.json \(No such file"):
        write_json_atomic(tmp_path / "nowhere" / "b.json", {"x": 1})
    with pytest.raises(InputError, match="is a directory; a file is expected"):
        write_json_atomic(tmp_path, {"x": 1})


def _start_long_simulate(out: Path, duration: float = 40.0) -> subprocess.Popen:
    """A run whose CSV takes seconds to write (40 s at dt = 1e-4: 400 001 rows)."""
    cmd = [sys.executable, "-m", "semiactive.cli.main", "simulate", "--road", "bump", "--duration",
           str(duration), "--no-plot", "--out", str(out)]  # fmt: skip
    # Ctrl-C as on a terminal: a process started in the background by a shell without job
    # control inherits SIGINT ignored, and Python then leaves it ignored
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for_partial(out: Path, proc: subprocess.Popen, timeout: float = 300.0) -> Path | None:
    """The temporary folder once its time series is being written (None if the run ended)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        for p in out.parent.glob(f".{out.name}.partial-*"):
            csv = p / "timeseries.csv"
            if csv.is_file() and csv.stat().st_size > 100_000:
                return p
        time.sleep(0.005)
    return None


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_or_killed_while_writing_leaves_the_previous_result(tmp_path, capsys, sig):
    out = tmp_path / "o"
    code, *_ = run(capsys, "simulate", "--road", "bump", "--duration", "0.2", "--no-plot",
                   "--out", str(out))  # fmt: skip
    assert code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # the signal must reach the run while it writes: if it wrote its series faster than the
    # poll could see it (a fast disk), it is tried again with a run twice as long
    for duration in (40.0, 80.0, 160.0):
        proc = _start_long_simulate(out, duration)
        partial = _wait_for_partial(out, proc)
        if partial is not None:
            break
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err  # it ended on its own, whole: replace the reference
        before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert partial is not None, "three runs wrote their series faster than the poll looked"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL), err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # untouched, whole
    assert verify_result_folder(out) == []
    if sig == signal.SIGINT:
        assert "interrupted" in err and "Traceback" not in err
        assert not partial.exists()  # cleaned up on the way out
    else:
        assert partial.exists()  # a killed process cannot clean up ...
        code, *_ = run(capsys, "simulate", "--road", "bump", "--duration", "0.2", "--no-plot",
                       "--out", str(out))  # fmt: skip
        assert code == 0 and not partial.exists()  # ... the next write to the folder does
    assert verify_result_folder(out) == []


# -- one CSV reader ------------------------------------------------------------------------------
def test_road_file_units_bom_comments_and_extra_columns(tmp_path):
    t = np.array([0.0, 0.5, 1.0, 2.0])
    d = np.array([0.0, 1.5, -2.0, 0.25])  # mm
    rows = "".join(f"{a},{b},7\n" for a, b in zip(t, d, strict=True))
    text = "\ufeff# a road measured in millimetres\nt [s], d [mm], other\n\n" + rows
    (tmp_path / "r.csv").write_text(text, encoding="utf-8")
    road = CsvRoad.from_file(tmp_path / "r.csv")
    np.testing.assert_allclose(road.profile(t), d * 1e-3, rtol=1e-15)
    (tmp_path / "ms.csv").write_text("t(ms);d(cm)\n0;0\n500;1\n1000;0\n")
    road = CsvRoad.from_file(tmp_path / "ms.csv")
    assert road.t_end == 1.0 and road.profile([0.5])[0] == pytest.approx(0.01, rel=1e-15)


def test_the_tools_own_timeseries_is_a_road_file(tmp_path, capsys):
    out = tmp_path / "a"
    code, *_ = run(capsys, "simulate", "--road", "bump", "--duration", "1", "--no-plot",
                   "--out", str(out))  # fmt: skip
    assert code == 0
    road = CsvRoad.from_file(out / "timeseries.csv")
    ref = simulate(BumpRoad(), duration=1.0)
    np.testing.assert_allclose(road.profile(ref.t), ref.d, rtol=1e-9, atol=1e-15)
    code, *_ = run(capsys, "simulate", "--road", str(out / "timeseries.csv"), "--no-plot",
                   "--out", str(tmp_path / "b"))  # fmt: skip
    assert code == 0
    again = json.loads((tmp_path / "b" / "metrics.json").read_text())
    first = json.loads((out / "metrics.json").read_text())
    assert again["J1"] == pytest.approx(first["J1"], rel=1e-6)  # the same road, read back


def test_rig_and_road_files_share_the_reader(tmp_path):
    """The same header conventions in both: units converted, none = SI, BOM, comments."""
    from semiactive.ident.rigdata import load_csv

    n = 50
    t = np.arange(n) * 0.01
    x = 0.01 * np.sin(2 * np.pi * t)
    lines = ["\ufeff# rig test", "time[ms],x[mm],x_dot[mm/s],force[kN],i[mA]"]
    lines += [f"{1e3 * a},{1e3 * b},{1e3 * c},{0.5},{500}" for a, b, c in
              zip(t, x, 0.02 * np.pi * np.cos(2 * np.pi * t), strict=True)]  # fmt: skip
    (tmp_path / "rig.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    test = load_csv(tmp_path / "rig.csv")
    np.testing.assert_allclose(test.t, t, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(test.x, x, rtol=1e-9, atol=1e-15)
    assert np.all(test.force == 500.0) and np.allclose(test.voltage, 2.5)  # 0.5 kN; 0.5 A * 5 ohm


def test_reader_keeps_clear_errors_and_line_numbers(tmp_path):
    wanted = (Column("t", "time"), Column("d", "length"))
    cases = {
        "t,d\n0,0\n1,abc\n": "line 3: d is not a finite number: 'abc'",
        "t,d\n# c\n0,0\n\n1,nan\n": "line 5: d is not a finite number: 'nan'",
        "t,d\n0,0\n1,0,2\n": "line 3: expected 2 values like the header, got 3",
        "t[s],d[kg]\n0,0\n": "line 1: column 'd[kg]' is a length; 'kg' is not a unit of it",
    }
    for i, (text, needle) in enumerate(cases.items()):
        path = tmp_path / f"f{i}.csv"
        path.write_text(text)
        with pytest.raises(InputError) as info:
            read_csv_table(path, wanted, "road file")
        assert str(info.value).startswith(str(path)) and needle in str(info.value)


# -- formats -------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["csv", "npz", "parquet"])
def test_time_series_formats_hold_the_same_numbers_and_units(tmp_path, capsys, fmt):
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    out = tmp_path / fmt
    code, *_ = run(capsys, "simulate", "--controller", "hinf", "--road", "bump", "--duration",
                   "0.5", "--no-plot", "--format", fmt, "--out", str(out))  # fmt: skip
    assert code == 0 and verify_result_folder(out) == []
    ref = simulate(BumpRoad(), _hinf(), duration=0.5)
    units = ref.column_units()
    assert units["f_c"] == "N" and units["z_hat"] == "m" and units["x2_ddot"] == "m/s^2"
    path = out / f"timeseries.{fmt}"
    if fmt == "csv":
        header = path.read_text().splitlines()[0].split(",")
        assert header[-2:] == ["f_c[N]", "z_hat[m]"] and header[0] == "t[s]"
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        cols = {h.split("[")[0]: data[:, i] for i, h in enumerate(header)}
        rtol = 1e-9  # 10 significant digits
    elif fmt == "npz":
        with np.load(path, allow_pickle=False) as z:
            cols = {k: z[k] for k in z.files if k != "units"}
            assert json.loads(str(z["units"])) == units
        rtol = 0.0
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        cols = {n: table.column(n).to_numpy() for n in table.column_names}
        meta = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
        assert meta == units
        cfg = json.loads(table.schema.metadata[b"semiactive.config"])
        assert cfg["controller"]["controller"] == "hinf"
        rtol = 0.0
    assert set(cols) == set(ref.all_signals())
    for name, values in ref.all_signals().items():
        np.testing.assert_allclose(cols[name], values, rtol=rtol, atol=1e-300, err_msg=name)


def _hinf():
    from semiactive.control.registry import make_controller

    return make_controller("hinf")


def test_parquet_without_pyarrow_says_what_to_install(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))  # fmt: skip
    code, _, err = run(capsys, "simulate", "--format", "parquet", "--out", str(tmp_path / "o"))
    assert code == 2 and "pip install 'semiactive[parquet]'" in err
    assert not (tmp_path / "o").exists()


@settings(max_examples=200, deadline=None)
@given(text=st.text(alphabet=st.sampled_from(list("td[]sm, ;#\n\t0123456789.-+eNnaif\ufeff")),
                    max_size=80))  # fmt: skip
def test_reader_never_fails_other_than_with_input_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("csv") / "r.csv"
    path.write_text(text, encoding="utf-8")
    try:
        road = CsvRoad.from_file(path)
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(str(path))
    else:
        assert road.t.size >= 2 and np.all(np.diff(road.t) > 0) and np.all(np.isfinite(road.d))


def test_a_result_written_before_manifests_is_still_replaced(tmp_path, capsys):
    """A folder of an earlier version (only the files simulate writes, no manifest) is ours."""
    old = tmp_path / "o"
    old.mkdir()
    for name in ("timeseries.csv", "metrics.json", "config.json", "signals.png"):
        (old / name).write_text("from an earlier version")
    code, *_ = run(capsys, "simulate", "--duration", "0.1", "--no-plot", "--out", str(old))
    assert code == 0 and verify_result_folder(old) == []
    assert not (old / "signals.png").exists()  # replaced whole (this run drew no plot)
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "fig3.png").write_text("x")
    (tmp_path / "p" / "mine.txt").write_text("x")
    code, _, err = run(capsys, "paper", "--out", str(tmp_path / "p"))
    assert code == 2 and "mine.txt" in err


def test_identify_checks_every_output_before_it_computes(tmp_path, capsys):
    keep = tmp_path / "keep.toml"
    keep.write_text("previous")
    existing = tmp_path / "afile"
    existing.write_text("x")
    rig = Path(__file__).parent / "data" / "25mm0x25Hz0A.txt"
    code, _, err = run(capsys, "identify", str(rig), "--out", str(keep), "--plots", str(existing))
    assert code == 2 and f"--plots {existing}: is a file; a directory is expected" in err
    assert keep.read_text() == "previous"
    code, _, err = run(capsys, "identify", str(rig), "--out", str(tmp_path))
    assert code == 2 and "is a directory; a file is expected" in err
    code, _, err = run(capsys, "identify", str(rig), "--out", str(tmp_path / "no" / "p.toml"))
    assert code == 2 and "does not exist" in err


def test_envelope_keeps_every_peak():
    from semiactive.io.plotting import MAX_LINE_POINTS, envelope

    t = np.linspace(0.0, 10.0, 1_000_001)
    y = np.sin(t)
    y[123_457], y[777_777] = 5.0, -7.0  # two one-sample spikes
    te, ye = envelope(t, y)
    assert te.size <= MAX_LINE_POINTS and ye.max() == 5.0 and ye.min() == -7.0
    assert np.all(np.diff(te) >= 0) and te[0] == t[0]
    short = np.arange(10.0)
    assert envelope(short, short)[1] is short or np.array_equal(envelope(short, short)[1], short)


def test_the_current_folder_and_links_are_never_result_folders(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for spec in (".", "..", str(tmp_path), "./", str(tmp_path.parent)):
        with pytest.raises(InputError, match="cannot be a result folder"):
            check_output_dir(spec)
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with pytest.raises(InputError, match="symbolic link"):
        check_output_dir("link")


def test_only_a_real_semiactive_result_is_replaced(tmp_path, capsys):
    """A manifest not written by semiactive, or part of an old result, is not enough."""
    foreign = tmp_path / "f"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    (foreign / MANIFEST).write_text(json.dumps({"files": {"notes.txt": {}}}))
    with pytest.raises(InputError, match="holds files semiactive did not write"):
        check_output_dir(foreign)
    part = tmp_path / "p"
    part.mkdir()
    (part / "config.json").write_text("{}")  # one of the four files simulate once wrote
    code, _, err = run(capsys, "simulate", "--duration", "0.1", "--out", str(part))
    assert code == 2 and "config.json" in err and (part / "config.json").read_text() == "{}"
    _result(tmp_path / "r")
    (tmp_path / "r" / ".DS_Store").write_text("junk a file browser left")
    check_output_dir(tmp_path / "r")  # junk is no reason to refuse


def test_without_an_atomic_exchange_the_old_result_survives_an_interrupt(tmp_path, monkeypatch):
    """Where renameat2 exchange is missing the old folder is set aside, then the new one is
    renamed in; Ctrl-C between the two renames puts the old one back."""
    import semiactive.io.files as sio

    out = tmp_path / "r"
    _result(out, "old")
    monkeypatch.setattr(sio, "_exchange", lambda a, b: False)
    _result(out, "new")  # the fallback works
    assert (out / "a.txt").read_text() == "new" and verify_result_folder(out) == []
    real, calls = os.rename, []

    def interrupted(a, b):
        calls.append((a, b))
        if len(calls) == 2:  # the new result's rename
            raise KeyboardInterrupt
        real(a, b)

    monkeypatch.setattr(sio.os, "rename", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _result(out, "newer")
    monkeypatch.setattr(sio.os, "rename", real)
    assert (out / "a.txt").read_text() == "new" and verify_result_folder(out) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_result_set_aside_by_a_killed_run_is_put_back(tmp_path):
    """A kill between the two renames leaves no folder and the old result aside under a
    temporary name: the next write to the folder puts it back before anything else."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "r"
    _result(out, "old")
    aside = tmp_path / f".r.old-{dead.pid}-123"
    out.rename(aside)
    (tmp_path / f".r.partial-{dead.pid}-124").mkdir()  # the killed run's new result
    check_output_dir(out)  # nothing seen yet: the folder does not exist
    with ResultFolder(out, "test") as folder:
        assert (out / "a.txt").read_text() == "old"  # restored when the write began
        folder.write_text("a.txt", "new")
    assert (out / "a.txt").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_write_errors_hide_temporary_names():
    from semiactive.io.files import _write_error  # noqa: PLC2701 - the message helper itself

    stage = Path("/x/.o.partial-1-2")
    err = _write_error(Path("/x/o/ts.parquet"), OSError(f"Failed to open {stage}/ts.parquet"),
                       stage, Path("/x/o"))  # fmt: skip
    assert "partial" not in str(err) and "/x/o/ts.parquet" in str(err)
    assert str(_write_error(Path("p"), OSError(28, "x"))) == "cannot write p (No space left " \
        "on device)"  # fmt: skip


def test_reader_units_are_exact_quotes_and_brackets(tmp_path):
    wanted = (Column("t", "time"), Column("d", "length"))
    ok = {'"t [s]","d [mm]"\n0,1\n1,2\n': 1e-3, "t,d[\u00b5m]\n0,1\n1,2\n": 1e-6,
          "t (s), d (cm)\n0,1\n1,2\n": 1e-2}  # fmt: skip
    for i, (text, scale) in enumerate(ok.items()):
        (tmp_path / f"ok{i}.csv").write_text(text, encoding="utf-8")
        table = read_csv_table(tmp_path / f"ok{i}.csv", wanted)
        np.testing.assert_allclose(table.columns["d"], [scale, 2 * scale], rtol=1e-15)
    bad = {"t,d[MM]\n0,1\n": "'MM' is not a unit of it", "t(s],d\n0,1\n": "no column t [s]",
           "t,d\n0,1_0\n": "line 2: d is not a finite number: '1_0'"}  # fmt: skip
    for i, (text, needle) in enumerate(bad.items()):
        (tmp_path / f"bad{i}.csv").write_text(text)
        with pytest.raises(InputError, match=re.escape(needle)):
            read_csv_table(tmp_path / f"bad{i}.csv", wanted)


def test_a_misspelt_rig_column_is_an_error_not_dropped(tmp_path):
    from semiactive.ident.rigdata import load_csv

    (tmp_path / "rig.csv").write_text("t[s],x[mm],F[N],curent[A]\n0,0,0,1\n1,0,0,1\n2,0,0,1\n")
    with pytest.raises(InputError, match=r"line 1: unknown column 'curent\[A\]'"):
        load_csv(tmp_path / "rig.csv", current=0.5)


def test_identify_refuses_clashing_outputs_and_duplicate_tests(tmp_path, capsys):
    rig = Path(__file__).parent / "data" / "25mm0x25Hz0A.txt"
    (tmp_path / "pl").mkdir()  # an (empty) plots folder from before
    code, _, err = run(capsys, "identify", str(rig), "--plots", str(tmp_path / "pl"), "--out",
                       str(tmp_path / "pl" / "p.toml"))  # fmt: skip
    assert code == 2 and "is inside --plots" in err
    (tmp_path / "copy").mkdir()
    (tmp_path / "copy" / rig.name).write_bytes(rig.read_bytes())
    code, _, err = run(capsys, "identify", str(rig), str(tmp_path / "copy" / rig.name), "--out",
                       str(tmp_path / "p.toml"))  # fmt: skip
    assert code == 2 and f"two tests are named {rig.name!r}" in err


# -- figures and reports ---------------------------------------------------------------------
# The figures are checked on the matplotlib objects the plotting functions return (their axes,
# lines, labels and, after a layout, their places in display pixels), built from hand-made
# results so that no simulation runs.
LAWS = ("passive", "constant", "hinf", "hinf-offset", "adaptive", "adaptive-body",
        "adaptive-composite", "adaptive-smooth", "skyhook-onoff", "skyhook", "groundhook",
        "hybrid", "add", "sh-add", "lqr-clipped")  # fmt: skip
UNIT = re.compile(r"\S.*\[[^\]]+\]")  # a name, then a unit in brackets


def _bench_results(points: dict, freqs: bool = True) -> BenchmarkResults:
    """Hand-made benchmark results: ``points[law] = (tyre load, a_w)`` on iso-C (one seed), the
    constant-voltage curve of passive from 0 V at passive's point, and frequency responses."""
    runs = {law: {"iso-C": [{"seed": 0, "a_w": aw, "vdv": 1.2 * aw, "J4": 1.1 * aw,
                             "tyre_load": tl, "susp_rms": 0.006, "susp_peak": 0.02,
                             "power": 0.1}]}
            for law, (tl, aw) in points.items()}  # fmt: skip
    tl0, aw0 = points["passive"]
    curve = {"iso-C": {float(v): [(aw0 * (1 + 0.35 * v), tl0 * (1 + 0.08 * v))]
                       for v in range(6)}}  # fmt: skip
    f = np.geomspace(0.5, 25.0, 5)
    freq = ({law: FrequencyResponse(f, 0.02 / (2 * np.pi * f), (1 + i / 20) * f**2, f + i)
             for i, law in enumerate(points) if law != BOUND} if freqs else {})  # fmt: skip
    cfg = BenchmarkConfig(controllers=tuple(points), roads=("iso-C",), seeds=1, duration=1.0,
                          n_freqs=len(f) if freqs else 0)  # fmt: skip
    return BenchmarkResults(cfg, runs=runs, curve=curve, frequency=freq, seconds=12.0)


def _crowded_points() -> dict:
    """The benchmark's iso-C plane of a real run: six laws within 1.5 % of passive (a blob at
    0 V), two more pairs that touch, the rest spread out."""
    return {"passive": (0.21694, 1.2443), "constant": (0.28215, 2.2247),
            "hinf": (0.21494, 1.2578), "hinf-offset": (0.21473, 1.2604),
            "adaptive": (0.25631, 1.9395), "adaptive-body": (0.21989, 1.3824),
            "adaptive-composite": (0.21943, 1.3745), "adaptive-smooth": (0.21665, 1.3322),
            "skyhook-onoff": (0.25352, 1.7205), "skyhook": (0.21709, 1.2437),
            "groundhook": (0.23183, 1.653), "hybrid": (0.21724, 1.3347),
            "add": (0.21525, 1.2414), "sh-add": (0.21857, 1.328),
            "lqr-clipped": (0.21634, 1.2425)}  # fmt: skip


def _in_view(ax, p) -> bool:
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    return x0 <= p[0] <= x1 and y0 <= p[1] <= y1


def _markers(ax):
    """``(label, x px, y px, radius px)`` of every marker drawn on ``ax`` inside its view."""
    out = []
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for line in ax.get_lines():
        if line.get_marker() in (None, "None", "", " ") or not line.get_visible():
            continue
        xs, ys = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        r = 0.5 * line.get_markersize() * ax.figure.dpi / 72.0
        for x, y in zip(xs, ys, strict=True):
            if x0 <= x <= x1 and y0 <= y <= y1:
                px, py = ax.transData.transform((x, y))
                out.append((line, px, py, r))
    return out


def test_every_column_of_the_frequency_figures_shows_its_frequency_axis():
    """13 controllers on a 4 x 4 grid with shared x: the lowest used panel of every column
    has visible x tick labels and the labelled frequency axis; the 3 unused panels are
    hidden (the old figure hid the axis under columns 2 to 4)."""
    from semiactive.studies.benchmark_report import benchmark_figure_objects

    laws = LAWS[:14]  # passive + 13
    res = _bench_results({n: (0.2 + 0.001 * i, 1.2 + 0.05 * i) for i, n in enumerate(laws)})
    figs = benchmark_figure_objects(res)
    for name in ("frequency_acc.png", "frequency_tyre.png"):
        fig = figs[name]
        used = [a for a in fig.axes if a.get_visible()]
        assert len(used) == 13 and len(fig.axes) == 16
        lowest = {}
        for a in used:
            spec = a.get_subplotspec()
            col, row = spec.colspan.start, spec.rowspan.start
            if col not in lowest or row > lowest[col][0]:
                lowest[col] = (row, a)
        assert sorted(lowest) == [0, 1, 2, 3]
        assert [r for r, _ in lowest.values()] == [3, 2, 2, 2]  # 13 = 4 + 4 + 4 + 1
        for _, a in lowest.values():
            assert a.get_xlabel() == "road frequency [Hz]"
            shown = [t for t in a.get_xticklabels() if t.get_visible() and t.get_text()]
            assert shown, f"{a.get_title()}: no frequency tick labels"
        for a in used:
            if a.get_subplotspec().colspan.start == 0:
                assert UNIT.fullmatch(a.get_ylabel()), a.get_ylabel()


def test_plane_unique_styles_an_inset_for_the_blob_and_labels_off_markers():
    """The laws of a real iso-C plane: 15 laws with 15 colours and 15 colour-marker pairs
    (the old figure repeated C0-C4); every pair of markers that overlap on the panel (centres
    closer than one marker radius) is inside an inset that shows them apart (centres at
    least one radius apart); no voltage label covers a marker."""
    from matplotlib.colors import to_hex

    from semiactive.studies.benchmark_report import benchmark_figure_objects

    res = _bench_results(_crowded_points(), freqs=False)
    fig = benchmark_figure_objects(res)["plane.png"]
    fig.draw_without_rendering()
    (ax,) = [a for a in fig.axes if a.get_visible() and a.get_title() == "iso-C"]
    legend = fig.legends[0]
    styles = {t.get_text(): (to_hex(h.get_color()), h.get_marker())
              for t, h in zip(legend.get_texts(), legend.legend_handles, strict=True)}  # fmt: skip
    laws = {k: v for k, v in styles.items() if k in LAWS}
    assert set(laws) == set(LAWS)
    assert len(set(laws.values())) == len(LAWS)  # unique colour-marker pairs
    assert len({c for c, _ in laws.values()}) == len(LAWS)  # and unique colours
    drawn = {}  # each law's marker on the panel has its legend's style
    for line in ax.get_lines():
        key = (to_hex(line.get_color()), line.get_marker())
        for law, style in laws.items():
            if style == key:
                drawn[law] = (line.get_xdata()[0], line.get_ydata()[0])
    assert drawn == {law: pytest.approx(p) for law, p in _crowded_points().items()}

    insets = ax.child_axes
    assert insets, "no inset for the crowded corner"
    marks = [m for m in _markers(ax) if to_hex(m[0].get_color()) in {c for c, _ in
                                                                       laws.values()}]  # fmt: skip
    overlapping = [(a, b) for i, a in enumerate(marks) for b in marks[i + 1 :]
                   if math.hypot(a[1] - b[1], a[2] - b[2]) < a[3]]  # fmt: skip
    assert len(overlapping) >= 5  # the blob is real: the test has something to check
    for a, b in overlapping:
        pa = (a[0].get_xdata()[0], a[0].get_ydata()[0])
        pb = (b[0].get_xdata()[0], b[0].get_ydata()[0])
        homes = [i for i in insets if _in_view(i, pa) and _in_view(i, pb)]
        assert homes, f"{pa} and {pb} overlap and no inset shows them"  # fmt: skip
        ma = [m for m in _markers(homes[0]) if to_hex(m[0].get_color()) == to_hex(
            a[0].get_color()) and m[0].get_marker() == a[0].get_marker()]  # fmt: skip
        mb = [m for m in _markers(homes[0]) if to_hex(m[0].get_color()) == to_hex(
            b[0].get_color()) and m[0].get_marker() == b[0].get_marker()]  # fmt: skip
        assert math.hypot(ma[0][1] - mb[0][1], ma[0][2] - mb[0][2]) >= ma[0][3]
    renderer = fig.canvas.get_renderer()
    for a in (ax, *insets):
        ex = a.get_window_extent(renderer)
        for text in a.texts:
            if not text.get_visible() or not text.get_text().endswith(" V"):
                continue
            box = text.get_window_extent(renderer)
            assert ex.x0 <= box.x0 and box.x1 <= ex.x1 and ex.y0 <= box.y0 and box.y1 <= ex.y1
            for _, x, y, r in _markers(a):
                covers = box.x0 < x + r and x - r < box.x1 and box.y0 < y + r and y - r < box.y1
                assert not covers, f"label {text.get_text()!r} covers a marker"
    assert any(t.get_text() == "0 V" for a in (ax, *insets) for t in a.texts)


def _heading_levels(page: str) -> list[int]:
    return [int(n) for n in re.findall(r"<h([1-6])[ >]", page)]


def _never_skips(levels: list[int]) -> bool:
    steps = zip(levels, levels[1:], strict=False)
    return bool(levels) and levels[0] == 1 and all(b <= a + 1 for a, b in steps)


def test_benchmark_report_configuration_table_captions_and_headings():
    """The configuration is a table (setting, value, unit), never a Python dict; every
    figure has a caption that says what is plotted with units (not its file name); the
    headings go h1 > h2 > h3 without a skip (the old page went from h1 to h3)."""
    from semiactive.studies.benchmark_report import benchmark_html, ranking_markdown

    assert _never_skips([1, 2, 3, 2, 3, 3, 2]) and not _never_skips([1, 3])
    res = _bench_results({n: (0.2 + 0.001 * i, 1.2 + 0.05 * i) for i, n in enumerate(LAWS[:3])})
    res.failures = {"add": {"iso-C": ["seed 0: diverged"]}}
    figs = {"plane.png": b"png", "frequency_acc.png": b"png", "frequency_tyre.png": b"png"}
    page = benchmark_html(res, ranking_markdown(res), figs)
    body = page.split("<body>")[1]
    assert "{'" not in body and "{&#x27;" not in body and "[&#x27;" not in body
    assert "<tr><td>integration step dt</td><td>2.5e-05</td><td>s</td>" in body
    assert "<tr><td>control period</td><td>0.0001</td><td>s</td>" in body
    assert "<tr><td>duration</td><td>1</td><td>s</td>" in body
    assert "<td>controllers</td><td>passive, constant, hinf</td>" in body
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", body)
    assert len(captions) == 3
    for c in captions:
        assert not c.endswith(".png") and len(c) > 80 and re.search(r"\[[^\]]+\]", c), c
    assert "a_w [m/s^2]" in captions[0] and "[Hz]" in captions[1] and "[1/m]" in captions[2]
    levels = _heading_levels(body)
    assert _never_skips(levels), levels
    assert levels.count(1) == 1 and 3 in levels


def _paper_results(controllers=("passive", "hinf", "adaptive", "adaptive-body")):
    """Hand-made results of `semiactive paper`: 22 s of signals per controller and, for the
    adaptive ones, estimates that stay 15 % high (so m1 / true and m2 / true are the same
    line: the case that hid one of them)."""
    t = np.linspace(0.0, 22.0, 2201)
    rng = np.random.default_rng(1)
    runs, estimates = {}, {}
    for name in controllers:
        sig = {k: rng.normal(size=t.size) for k in ("x2_ddot", "x2", "v", "f")}
        record = {}
        if name.startswith("adaptive"):
            estimates[name] = {n: {"true": 1.0 + i, "initial": 1.15 * (1.0 + i),
                                   "final": 1.15 * (1.0 + i)}
                               for i, n in enumerate(ESTIMATE_NAMES)}  # fmt: skip
            record = {n: np.full(t.size, 1.15 * (1.0 + i)) for i, n in enumerate(ESTIMATE_NAMES)}
        runs[name] = SimpleNamespace(t=t, record=record, **sig)
    return SimpleNamespace(config=SimpleNamespace(adapt_until=11.0), runs=runs,
                           estimates=estimates)  # fmt: skip


def test_paper_figures_label_every_axis_and_keep_every_estimate_visible():
    """Figs 6-9: every panel's y axis has a label with its unit in brackets and its own tick
    labels, and each row names its controller; Figs 4-5: one estimate per panel, so two that
    are equal (m1 and m2 here) cannot hide each other."""
    from semiactive.studies.paper_report import paper_figure_objects

    res = _paper_results()
    figs = paper_figure_objects(res)
    assert sorted(figs) == [f"fig{n}.png" for n in range(4, 10)]
    for n in range(6, 10):
        fig = figs[f"fig{n}.png"]
        fig.draw_without_rendering()
        assert len(fig.axes) == 2 * len(res.runs)
        for a in fig.axes:
            assert UNIT.fullmatch(a.get_ylabel()), (n, a.get_ylabel())
            assert [t for t in a.get_yticklabels() if t.get_visible() and t.get_text()]
        names = [t.get_text() for a in fig.axes for t in a.texts]
        assert sorted(names) == sorted(res.runs), names
    for n, params in ((4, ESTIMATE_NAMES[:5]), (5, ESTIMATE_NAMES[5:])):
        fig = figs[f"fig{n}.png"]
        where = {}
        for a in fig.axes:
            shown = [ln.get_label() for ln in a.get_lines() if ln.get_label() in ESTIMATE_NAMES]
            assert len(shown) == 1, shown
            where.setdefault(shown[0], set()).add(a)
        assert set(where) == set(params)
        assert not where["m1" if n == 4 else "theta21"] & where["m2" if n == 4 else "theta22"]
        for a in fig.axes:
            if a.get_subplotspec().colspan.start == 0:
                (shown,) = [ln.get_label() for ln in a.get_lines() if ln.get_label() in params]
                assert a.get_ylabel() == f"{shown} / true [-]"


def _random_signals(veh, t, rng, voltage):
    """A result's signals for ``veh``: random positions, roads, accelerations and forces, and
    ``voltage(rng)`` per damper."""
    sig = {c: 1e-3 * rng.normal(size=t.size) for c in veh.coordinates}
    sig |= {ri.name: 1e-3 * rng.normal(size=t.size) for ri in veh.road_inputs()}
    sig |= {f"{veh.coordinates[b]}_ddot": rng.normal(size=t.size) for b in veh.body_coordinates}
    for j in range(veh.n_dampers):
        sig[veh.damper_signal("f", j)] = 100.0 * rng.normal(size=t.size)
        sig[veh.damper_signal("v", j)] = voltage(rng)
    return sig


def test_signals_name_lines_that_lie_on_each_other():
    """The full car at constant voltage: the four voltages are one line named 'fl = fr = rl
    = rr' (the old plot drew four and showed the last); distinct forces stay four lines, in
    the colours of their wheels."""
    from semiactive.io.plotting import plot_signals
    from semiactive.models.vehicles import FullCar

    veh = FullCar()
    t = np.linspace(0.0, 1.0, 501)
    sig = _random_signals(veh, t, np.random.default_rng(2), lambda rng: np.full(t.size, 2.5))
    fig = plot_signals(SimpleNamespace(vehicle=veh, t=t, signals=sig))
    panels = {a.get_ylabel(): a for a in fig.axes}
    volts, forces = panels["voltage [V]"], panels["damper force [N]"]
    assert [ln.get_label() for ln in volts.get_lines()] == ["fl = fr = rl = rr"]
    assert [ln.get_label() for ln in forces.get_lines()] == ["fl", "fr", "rl", "rr"]
    wheels = {ln.get_label(): ln.get_color() for ln in fig.axes[0].get_lines()}
    assert [wheels[f"wheel x_{n}"] for n in ("fl", "fr", "rl", "rr")] == [
        ln.get_color() for ln in forces.get_lines()]  # fmt: skip


def test_a_vehicles_signals_show_its_angles_and_seat_with_legends_off_the_data():
    """Half car: a pitch panel (no roll), the seat point's acceleration ``heave'' + x
    pitch''`` (the half car has no roll), and every legend right of its panel."""
    from semiactive.io.plotting import plot_signals
    from semiactive.models.vehicles import HalfCar

    veh = HalfCar()
    t = np.linspace(0.0, 1.0, 301)
    sig = _random_signals(veh, t, np.random.default_rng(5),
                          lambda rng: rng.uniform(0, 5, size=t.size))  # fmt: skip
    fig = plot_signals(SimpleNamespace(vehicle=veh, t=t, signals=sig), seat=(-0.3, 0.37))
    panels = {a.get_ylabel(): a for a in fig.axes}
    (pitch,) = panels["body angle [mrad]"].get_lines()
    np.testing.assert_allclose(pitch.get_ydata(), 1e3 * sig["pitch"])
    (seat,) = panels["vertical accel. [m/s$^2$]"].get_lines()
    np.testing.assert_allclose(seat.get_ydata(), sig["heave_ddot"] - 0.3 * sig["pitch_ddot"])
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    for a in fig.axes:
        legend = a.get_legend()
        if legend is not None:
            assert legend.get_window_extent(renderer).x0 >= a.get_window_extent(renderer).x1
