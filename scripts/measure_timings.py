"""Measure the timings and counts the documentation quotes, and write docs/timings.md.

Every other page links to that page instead of quoting a time. Run from the repository root::

    python scripts/measure_timings.py              # the commands (a few minutes)
    python scripts/measure_timings.py --tests      # and the test suites (quick and whole)

Each command runs in a fresh process, as a user would run it, with this checkout's package
(``src`` first on ``PYTHONPATH``). ``semiactive paper`` is timed twice: first with an empty
numba cache (a fresh install: every kernel compiled), then with the cache that run left (warm).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "timings.md"


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), *filter(None, [env.get("PYTHONPATH")])])
    env.update(extra)
    return env


def wall(args: list[str], cwd: Path, env: dict[str, str] | None = None,
         expect: int = 0) -> float:  # fmt: skip
    """Wall time [s] of one process ``args`` (it must exit with ``expect``)."""
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=cwd, env=env or _env(), capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if proc.returncode != expect:
        sys.exit(f"{' '.join(args)} exited {proc.returncode} (expected {expect}):\n"
                 f"{proc.stderr[-2000:]}")  # fmt: skip
    return seconds


def semiactive(*args: str) -> list[str]:
    # main()'s return value is the exit status (``python -m semiactive.cli`` discards it)
    return [
        sys.executable,
        "-c",
        "import sys; from semiactive.cli.main import main; sys.exit(main())",
        *args,
    ]


def median_wall(args: list[str], cwd: Path, n: int = 5, **kw) -> float:
    return statistics.median(wall(args, cwd, **kw) for _ in range(n))


def engine_times() -> dict[str, float]:
    """Warm time [s] of the paper's 22 s timeline at dt = 1e-4 s, passive, per vehicle (best
    of 5 in one process, after a first call that loads or compiles the engine)."""
    code = """
import json, time
from semiactive import FullCar, HalfCar, QuarterCar, simulate
from semiactive.models.roads import PaperRoad
out = {}
for name, car in (("quarter", QuarterCar()), ("half", HalfCar()), ("full", FullCar())):
    simulate(PaperRoad(seed=0), duration=22.0, dt=1e-4, vehicle=car)
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        simulate(PaperRoad(seed=0), duration=22.0, dt=1e-4, vehicle=car)
        best = min(best, time.perf_counter() - t0)
    out[name] = best
print(json.dumps(out))
"""
    import json

    proc = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True,
                          text=True, check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def counts() -> dict[str, int]:
    sys.path.insert(0, str(ROOT / "src"))
    from semiactive.control.registry import BOUND, CONTROLLERS
    from semiactive.ident.datasets import utfsm
    from semiactive.studies.benchmark import default_controllers

    bench = default_controllers()
    return {
        "registered controllers": len(CONTROLLERS.names()),
        "benchmark controllers (default run, besides the bound)": len(
            [n for n in bench if n != BOUND]
        ),
        "UTFSM rig tests shipped": len(utfsm()),
    }


def fmt(seconds: float) -> str:
    if seconds >= 120:
        return f"{seconds / 60:.1f} min ({seconds:.0f} s)"
    return f"{seconds:.2f} s" if seconds < 10 else f"{seconds:.0f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tests", action="store_true",
                    help="also time `pytest -m 'not slow'` and the whole `pytest`")  # fmt: skip
    ap.add_argument("--out", type=Path, default=PAGE, help="the page to write")
    opts = ap.parse_args()

    rows: list[tuple[str, str, str]] = []
    with tempfile.TemporaryDirectory(prefix="semiactive-timings-") as tmp:
        work = Path(tmp)
        cache = work / "numba-cache"
        cache.mkdir()
        cold_env = _env(NUMBA_CACHE_DIR=str(cache))
        print("semiactive --help ...", flush=True)
        rows.append(("`semiactive --help`", fmt(median_wall(semiactive("--help"), work)),
                     "median of 5 processes"))  # fmt: skip
        rows.append(("a bad input: `semiactive simulate --dt -1`",
                     fmt(median_wall(semiactive("simulate", "--dt", "-1", "--out", "o"), work,
                                     expect=2)),
                     "median of 5; exit status 2"))  # fmt: skip
        print("semiactive paper, empty numba cache ...", flush=True)
        cold = wall(semiactive("paper", "--out", "cold"), work, env=cold_env)
        print("semiactive paper, warm cache ...", flush=True)
        warm = wall(semiactive("paper", "--out", "warm"), work, env=cold_env)
        rows.append(("`semiactive paper`, fresh install (empty numba cache)", fmt(cold),
                     "one run: compiles every kernel"))  # fmt: skip
        rows.append(("`semiactive paper`, warm cache", fmt(warm), "one run, right after"))
        print("semiactive simulate --duration 1 ...", flush=True)
        rows.append(("`semiactive simulate --duration 1 --no-plot`, warm",
                     fmt(median_wall(semiactive("simulate", "--duration", "1", "--no-plot",
                                                "--out", "sim"), work, n=3, env=cold_env)),
                     "median of 3"))  # fmt: skip
        rows.append(("`semiactive simulate --duration 1` (with the plot), warm",
                     fmt(median_wall(semiactive("simulate", "--duration", "1", "--out", "simp"),
                                     work, n=3, env=cold_env)),
                     "median of 3"))  # fmt: skip
        print("the engine ...", flush=True)
        eng = engine_times()
        for name, seconds in eng.items():
            rows.append((f"the engine: 22 s paper road, passive, {name} car (220 000 steps)",
                         f"{seconds * 1e3:.1f} ms ({seconds / 220_000 * 1e9:.0f} ns/step)",
                         "warm, best of 5, in one process"))  # fmt: skip
        if opts.tests:
            for label, args in (
                ('`pytest -m "not slow"` (the quick subset)', ["-m", "not slow"]),
                ("`pytest` (the whole suite)", []),
            ):
                print(f"{label} ...", flush=True)
                t = wall([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          *args], ROOT)  # fmt: skip
                rows.append((label, fmt(t), "every core (pytest-xdist), numba's cache warm"))

    n = counts()
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                             capture_output=True, check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        rev = "unknown"
    lines = [
        "# Timings",
        "",
        "<!-- written by scripts/measure_timings.py: edit the script, not this page -->",
        "",
        "Every time and count the documentation relies on, measured by",
        "`python scripts/measure_timings.py` (add `--tests` to time the test suites). The other",
        "pages link here instead of quoting times. Times are wall times of whole processes, as a",
        "user runs them.",
        "",
        f"Measured on {now}, commit `{rev}`: {os.cpu_count()} CPUs "
        f"({platform.processor() or platform.machine()}), Python {platform.python_version()}, "
        f"{platform.system()} {platform.release()}.",
        "",
        "A machine shared with other work varies by a factor of about 2 from hour to hour:",
        "compare times measured in one run of the script, not across runs.",
        "",
        "## Commands",
        "",
        "| what | time | how |",
        "|---|---|---|",
        *(f"| {a} | {b} | {c} |" for a, b, c in rows),
        "",
    ]
    if not opts.tests:
        lines += ["The test suites were not timed in this run (`--tests` times them; they take",
                  "minutes).", ""]  # fmt: skip
    lines += ["## Counts", "", "| what | count |", "|---|---|",
              *(f"| {k} | {v} |" for k, v in n.items()), ""]  # fmt: skip
    opts.out.write_text("\n".join(lines))
    print(f"wrote {opts.out}")


if __name__ == "__main__":
    main()
