"""Fuzzing the command line: random flags, values and road files give exit status 0, 2 or 3,
at most one error line, never a traceback, and never a partly written result folder (a
failed run leaves the previous result exactly as it was)."""

import contextlib
import io
import itertools

import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from semiactive.cli.main import main
from semiactive.io.files import ResultFolder, verify_result_folder

# per flag: (values that are fine, values that are not); a bad one is drawn one time in six
VALUES = {
    "--controller": (["passive", "constant", "hinf", "adaptive-composite",
                      "semiactive.control.controllers:Passive"],
                     ["nope", "x:", "semiactive.control.controllers:Controller",
                      "no_such_module:C"]),
    "--voltage": (["0", "2.5", "9"], ["-1", "nan", "abc"]),
    "--vehicle": (["quarter", "quarter", "half"], ["truck"]),
    "--road": (["bump", "sine", "paper", "iso-C", "ROADFILE", "ROADFILE"],
               ["gravel", "missing.csv"]),
    "--tracks": (["independent", "identical"], ["both"]),
    "--dt": (["1e-4", "2e-4", "5e-4", "5e-3", "0.05"], ["-1", "0", "nan", "abc"]),
    "--record-dt": (["2e-4", "1e-3"], ["1.5e-4", "-1", "abc"]),
    "--seed": (["0", "3"], ["-1", "abc"]),
    "--param": (["m2=350", "sigma_b=10", "m_body=1200", "k1=3e5"],
                ["m2=1e-9", "k1=1e12", "sigma_0=-1", "mass=3", "m2", "a0=0", "sigma_b=nan"]),
    "--format": (["csv", "npz", "parquet"], ["xlsx"]),
    "--duration": (["0.02", "0.05", "0.1", "1"], ["-1", "0", "nan", "inf", "abc", "1e-9"]),
    "--bogus": ([], ["1"]),
}  # fmt: skip
HEADERS = ["t,d", "t[s],d[mm]", "t [s], d [m], extra", "t[s],d[N]", "time,disp", "\ufefft,d",
           "# a comment\nt,d", "", "t;d"]  # fmt: skip
NUMBERS = st.one_of(st.floats(-0.05, 0.05), st.sampled_from([float("nan"), float("inf")]))


@st.composite
def road_files(draw):
    header = draw(st.sampled_from(HEADERS))
    n = draw(st.integers(0, 6))
    times = sorted(draw(st.lists(st.floats(0, 2), min_size=n, max_size=n)))
    if draw(st.booleans()):
        times = draw(st.permutations(times))
    sep = ";" if ";" in header else ","
    rows = [f"{t!r}{sep}{draw(NUMBERS)!r}" for t in times]
    if rows and draw(st.integers(0, 5)) == 0:
        rows[-1] += sep + "1"  # a row with one value too many
    return header + "\n" + "\n".join(rows) + "\n"


def value(draw, flag):
    good, bad = VALUES[flag]
    if not good or (bad and draw(st.integers(0, 5)) == 0):
        return draw(st.sampled_from(bad))
    return draw(st.sampled_from(good))


@st.composite
def command_lines(draw):
    args = ["simulate", "--duration", value(draw, "--duration")]  # never the 22 s default
    flags = sorted(set(VALUES) - {"--duration"})
    for flag in draw(st.lists(st.sampled_from(flags), max_size=5, unique=True)):
        args += [flag, value(draw, flag)]
    args.append(draw(st.sampled_from(["--no-plot", "--no-plot", "--no-plot", "--plot"])))
    return args, draw(road_files())


_counter = itertools.count()


def _run(argv, command):
    """Exit status, stderr and its ``semiactive:`` lines (but the one-line warnings, e.g. of a
    damper driven outside its fit envelope) of ``main(argv)``, which must be 0, 2 or 3 and
    print no traceback (an exception escaping ``main`` is one for the user)."""
    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        code = main(argv)
    text = err.getvalue()
    event(f"{command}: exit {code}")
    assert code in (0, 2, 3), (argv, text)
    assert "Traceback" not in text + std.getvalue(), (argv, text)
    lines = [ln for ln in text.splitlines() if ln.startswith("semiactive:")]
    envelope = "semiactive: warning: simulate: the damper is driven outside the range it was"
    return code, text, [ln for ln in lines if not ln.startswith(envelope)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=command_lines())
@example(case=(["simulate", "--duration", "0.1", "--dt", "0.05", "--no-plot"], "t,d\n"))  # exit 3
@example(case=(["simulate", "--duration", "0.1", "--road", "ROADFILE", "--format", "parquet",
                "--plot"], "t[s],d[mm]\n0,0\n0.05,1\n0.1,0\n"))  # fmt: skip
def test_random_command_lines(tmp_path_factory, case):
    args, road_text = case
    work = tmp_path_factory.mktemp(f"fuzz{next(_counter)}")
    (work / "road.csv").write_text(road_text, encoding="utf-8")
    out = work / "out"
    with ResultFolder(out, "simulate") as folder:  # an earlier result, to be kept on failure
        folder.write_text("timeseries.csv", "t[s],d[m]\n0,0\n")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    argv = [a.replace("ROADFILE", str(work / "road.csv")) for a in args] + ["--out", str(out)]
    code, text, lines = _run(argv, "simulate")
    assert len(lines) == (0 if code == 0 else 1), (argv, text)
    others = [ln for ln in text.splitlines() if not ln.startswith("semiactive:")]
    assert all(ln.startswith(("simulating ", "note: ")) for ln in others), (argv, text)
    assert verify_result_folder(out) == [], argv  # whole: the old one or the new one
    if code != 0:
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before, argv
    assert not [p for p in work.iterdir() if ".partial-" in p.name or ".probe-" in p.name]


# -- the other commands: sweep, benchmark, mismatch, identify ----------------------------------
RIG_FILE = str(__import__("pathlib").Path(__file__).parent / "data" / "25mm0x25Hz1A.txt")
STUDIES = {
    "good": '[sweep]\ncontrollers = ["passive"]\nroad = "bump"\nduration = 0.05\nruns = 2\n'
    "chunk = 2\n[vary]\nm2 = { uniform = [300.0, 400.0] }\n",
    "empty": "",
    "keyless": "[sweep]\n",
    "unknown": "[sweep]\nrunz = 3\n",
    "broken": "not = toml = at all\n",
}
OTHER = {  # per command: its fixed light arguments, and per flag (fine values, bad values)
    "sweep": (["STUDY", "--scheduler", "inline"], {
        "STUDY": (["good", "good", "good"], ["empty", "keyless", "unknown", "broken", "missing"]),
        "--workers": (["1"], ["0", "abc"]),
        "--resume": ([], [""]),
    }),
    "benchmark": (["--controllers", "passive", "--roads", "bump", "--freqs", "0", "--seeds", "1",
                   "--duration", "0.05"], {  # (the bound left out: minutes per solve)
        "--controllers": (["passive", "passive,skyhook"], ["nope", ",", "optimal-preview:"]),
        "--roads": (["bump", "bump,iso-C"], ["gravel", ""]),
        "--seeds": (["1"], ["0", "-1", "abc"]),
        "--duration": (["0.05"], ["-1", "nan", "abc"]),
        "--freqs": (["0", "2"], ["-1", "abc"]),
        "--dt": (["1e-4"], ["0", "abc"]),
    }),
    "mismatch": (["--controllers", "passive", "--roads", "bump", "--duration", "0.05"], {
        "--controllers": (["passive"], ["nope"]),
        "--roads": (["bump"], ["gravel"]),
        "--seed": (["0", "2"], ["-1", "abc"]),
        "--duration": (["0.05"], ["0", "nan"]),
        "--coil-lag": (["0.005", "0"], ["-1", "abc"]),
        "--plant": ([], ["missing.toml", "STUDYFILE"]),
    }),
    "identify": (["RIGFILE", "--model", "tanh", "--out", "PARAMS"], {
        "--model": (["tanh"], ["nope"]),
        "--current": (["1.0"], ["abc"]),
        "--resistance": (["5"], ["0", "-1", "abc"]),
        "--offset": ([], [""]),
        "--out": (["PARAMS"], ["DIR", "NODIR/params.toml"]),
        "RIGFILE": (["RIGFILE"], ["missing.txt", "STUDYFILE"]),
    }),
}  # fmt: skip


@st.composite
def other_command_lines(draw):
    command = draw(st.sampled_from(sorted(OTHER)))
    fixed, flags = OTHER[command]
    args = list(fixed)
    for flag in draw(st.lists(st.sampled_from(sorted(flags)), max_size=3, unique=True)):
        good, bad = flags[flag]
        val = draw(st.sampled_from(bad)) if not good or draw(st.integers(0, 2)) == 0 else (
            draw(st.sampled_from(good)))  # fmt: skip
        if flag in ("STUDY", "RIGFILE"):
            args[args.index(flag)] = val
        elif val == "":
            args.append(flag)  # a flag without a value
        else:
            if flag in args:
                i = args.index(flag)
                del args[i : i + 2]
            args += [flag, val]
    return [command, *args]


@pytest.mark.slow  # 20-35 s: four commands' engines compiled, 30 examples
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(argv=other_command_lines())
@example(argv=["sweep", "empty", "--scheduler", "inline"])
@example(argv=["benchmark", "--controllers", "passive", "--roads", "bump", "--freqs", "0",
               "--seeds", "1", "--duration", "0.05"])  # fmt: skip
@example(argv=["identify", "RIGFILE", "--model", "tanh", "--out", "NODIR/params.toml"])
def test_random_command_lines_of_the_other_commands(tmp_path_factory, argv):
    """sweep, benchmark (light), mismatch and identify: exit 0, 2 or 3, one error line at most,
    never a traceback, and an earlier result folder untouched by a failed run."""
    work = tmp_path_factory.mktemp(f"other{next(_counter)}")
    command = argv[0]
    for name, text in STUDIES.items():
        (work / f"{name}.toml").write_text(text, encoding="utf-8")
    (work / "DIR").mkdir()
    out = work / "out"
    if command in ("benchmark", "mismatch"):
        with ResultFolder(out, command) as folder:  # an earlier result, to be kept on failure
            folder.write_text("ranking.md", "previous\n")
    before = {p.name: p.read_bytes() for p in out.iterdir()} if out.exists() else None
    subst = {"RIGFILE": RIG_FILE, "PARAMS": str(work / "params.toml"), "DIR": str(work / "DIR"),
             "NODIR/params.toml": str(work / "nodir" / "params.toml"),
             "STUDYFILE": str(work / "broken.toml"), "missing.toml": str(work / "missing.toml"),
             "missing.txt": str(work / "missing.txt"), "missing": str(work / "missing.toml"),
             **{k: str(work / f"{k}.toml") for k in STUDIES}}  # fmt: skip
    args = [subst.get(a, a) for a in argv]
    if command != "identify":
        args += ["--out", str(out)]
    code, text, lines = _run(args, command)
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("semiactive: error: "), (args, text)
    elif code == 0:
        assert lines == [], (args, text)
    if before is not None and code != 0:
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before, args
    if before is not None:
        assert verify_result_folder(out) == [], args
    assert not [p for p in work.rglob("*") if ".partial-" in p.name or ".probe-" in p.name]
