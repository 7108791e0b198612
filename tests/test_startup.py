"""Fast start: the command line imports what a command uses, and no more.

Startup *times* are measured by ``benchmarks/bench_startup.py`` (not in timed unit tests);
here is what makes them short, checked deterministically in fresh processes: ``--help`` and
every bad-input error are reached without numba, SciPy, matplotlib, python-control or
pyarrow."""

import subprocess
import sys

import pytest

HEAVY = ("numba", "scipy", "matplotlib", "control", "pyarrow")

PROBE = """
import sys
from semiactive.cli.main import main
code = main({argv!r})
heavy = sorted(m for m in {heavy!r} if m in sys.modules)
print("HEAVY=" + ",".join(heavy))
sys.exit(code)
"""


def imported(argv, tmp_path):
    proc = subprocess.run([sys.executable, "-c", PROBE.format(argv=argv, heavy=HEAVY)],
                          capture_output=True, text=True, cwd=tmp_path)  # fmt: skip
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("HEAVY=")][-1]
    return proc.returncode, [m for m in line[6:].split(",") if m], proc.stderr


def test_importing_the_package_and_the_cli_imports_nothing_heavy(tmp_path):
    code = ("import sys, semiactive, semiactive.cli.main, semiactive.models.roads, "
            "semiactive.models.vehicles, semiactive.models.dampers, semiactive.control.registry, "
            "semiactive.io.files, semiactive.io.csvtable; "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    assert out.strip() == "[]"


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["simulate", "--help"],
        ["controllers"],
        ["simulate", "--dt", "-1"],
        ["simulate", "--duration", "0"],
        ["simulate", "--controller", "nope"],
        ["simulate", "--road", "gravel"],
        ["simulate", "--road", "missing.csv"],
        ["simulate", "--road", "bad.csv"],
        ["simulate", "--param", "m2=1e-9"],
        ["simulate", "--param", "sigma_0=-1"],
        ["simulate", "--vehicle", "truck"],
        ["simulate", "--voltage", "-1", "--controller", "constant"],
        ["simulate", "--out", "afile.txt"],
        ["simulate", "--record-dt", "1.5e-4"],
        ["simulate", "--duration", "1e-9"],
        ["simulate", "--controller", "hinf", "--vehicle", "half"],
        ["simulate", "--format", "xlsx"],
        ["paper", "--dt", "0"],
        ["paper", "--seed", "-1"],
        ["paper", "--controllers", "passive,nope"],
        ["paper", "--config", "missing.toml"],
        ["paper", "--config", "bad.csv"],
        ["identify", "--out", "p.toml"],
        ["benchmark", "--help"],
        ["benchmark", "--seeds", "0"],
        ["benchmark", "--roads", "gravel"],
        ["mismatch", "--help"],
        ["mismatch", "--coil-lag", "-1"],
        ["mismatch", "--seed", "-1"],
        ["mismatch", "--controllers", "passive,nope"],
        ["identify", "--dataset", "utfsm", "--model", "spring", "--out", "p.toml"],
        ["front", "--help"],
        ["front", "--seed", "-1"],
        ["front", "--roads", "paper-adaptation"],
        ["front", "--factors", "1,0"],
        ["front", "--controllers", "passive,nope"],
        ["maps", "--help"],
        ["maps", "--maps", "speed"],
        ["maps", "--damper-scales", "0,1"],
        ["maps", "--controllers", "adaptive"],
        ["sweep", "--help"],
        ["sweep", "missing.toml", "--out", "o"],
        ["sweep", "bad.csv", "--out", "o"],
        ["sweep", "study.toml", "--out", "o", "--scheduler", "nowhere"],
        ["sweep", "study.toml", "--out", "o", "--workers", "0"],
    ],
    ids=lambda a: " ".join(a),
)
def test_help_and_bad_input_never_load_the_heavy_libraries(tmp_path, argv):
    (tmp_path / "bad.csv").write_text("t,d\n0,0\n1,nan\n")
    (tmp_path / "afile.txt").write_text("x")
    (tmp_path / "study.toml").write_text("[sweep]\nruns = 3\n")
    code, heavy, err = imported(argv, tmp_path)
    assert code in (0, 2), err
    assert heavy == [], f"{argv} imported {heavy}"
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("semiactive: error:")
