"""Startup and writing times of the command line, now and (``--before REV``) at a git revision
of this repository, run alternately so that both see the same machine load.

Times are wall-clock seconds of a whole ``python -m semiactive.cli.main ...`` process (interpreter
start to exit), the median of ``--repeat`` alternating runs, after one warm-up run of each
(numba's cache filled). A revision is unpacked with ``git archive`` into a temporary folder
and run with that folder first on ``PYTHONPATH``.

Then, in this process, the parts of a 61 s simulation's outputs: the time series in each
format, against NumPy's ``savetxt`` (the straightforward CSV writer), and the plot.

Run: ``python benchmarks/bench_startup.py [--repeat 5] [--before 4458ea8]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

COMMANDS = {
    "--help": ["--help"],
    "bad input: --dt -1": ["simulate", "--dt", "-1"],
    "bad input: --param m2=1e-9": ["simulate", "--param", "m2=1e-9"],
    "bad input: a road file with NaN": ["simulate", "--road", "{bad}"],
    "simulate --duration 1 (warm)": ["simulate", "--duration", "1", "--out", "{out}"],
    "simulate --duration 1 --no-plot (warm)": [
        "simulate",
        "--duration",
        "1",
        "--no-plot",
        "--out",
        "{out}",
    ],  # fmt: skip
    "simulate --duration 61 --road iso-C (warm)": [
        "simulate",
        "--duration",
        "61",
        "--road",
        "iso-C",
        "--out",
        "{out}",
    ],  # fmt: skip
}


NEW_ONLY = {"simulate --duration 1 --no-plot (warm)"}
"""Commands with options an older revision may not have (not timed there)."""


def unpack(rev: str, into: Path) -> Path:
    archive = into / "src.tar"
    with open(archive, "wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=fh, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def wall(src: Path, args: list[str], work: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "semiactive.cli.main", *args], cwd=work, env=env,
                          capture_output=True, text=True)  # fmt: skip
    dt = time.perf_counter() - t0
    if proc.returncode not in (0, 2):
        raise RuntimeError(f"{args}: exit {proc.returncode}: {proc.stderr[-300:]}")
    return dt


def command_times(trees: dict[str, Path], repeat: int) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "bad.csv").write_text("t,d\n0,0\n1,nan\n")
        for label, template in COMMANDS.items():
            times: dict[str, list[float]] = {name: [] for name in trees}
            for i in range(repeat + 1):  # the first round warms numba's caches
                for name, src in trees.items():
                    if name != "now" and label in NEW_ONLY:
                        times[name].append(float("nan"))
                        continue
                    args = [a.format(bad=work / "bad.csv", out=work / f"o-{name}") for a in
                            template]  # fmt: skip
                    t = wall(src, args, work)
                    if i:
                        times[name].append(t)
            out[label] = {name: statistics.median(v) for name, v in times.items()}
            row = "  ".join(f"{n} {t:6.2f} s" if t == t else f"{n}    n/a" for n, t in
                            out[label].items())  # fmt: skip
            print(f"  {label:44s} {row}", flush=True)
    return out


def write_times() -> None:
    from semiactive import simulate
    from semiactive.io.plotting import signals_png
    from semiactive.models.roads import ISO8608Road

    res = simulate(ISO8608Road("C", seed=0), duration=61.0)
    n = res.t.size
    print(f"\nwriting a 61 s run ({n} rows x {len(res.all_signals())} columns), best of 3:")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)

        def savetxt(path):  # the straightforward writer (the one before this change)
            block = np.column_stack(list(res.all_signals().values()))
            np.savetxt(path, block, delimiter=",", fmt="%.10g", header=res.csv_header(),
                       comments="")  # fmt: skip

        writers = {"csv (numpy.savetxt)": savetxt, "csv": res.to_csv, "npz": res.to_npz}
        try:
            import pyarrow  # noqa: F401

            writers["parquet"] = res.to_parquet
        except ImportError:
            print("  (pyarrow not installed: no parquet)")
        for name, fn in writers.items():
            best = float("inf")
            for _ in range(3):
                path = d / f"ts.{name.split()[0]}"
                t0 = time.perf_counter()
                fn(path)
                best = min(best, time.perf_counter() - t0)
            print(f"  {name:22s} {best:6.2f} s  {path.stat().st_size / 1e6:6.1f} MB")
        t0 = time.perf_counter()
        signals_png(res.vehicle, res.t, res.signals, "61 s")
        print(f"  {'signals.png':22s} {time.perf_counter() - t0:6.2f} s (first in a process)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--before", default=None, help="git revision to time side by side")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"now": ROOT / "src"}
        if args.before:
            trees[args.before] = unpack(args.before, Path(tmp))
        print(f"wall time of a whole process, median of {args.repeat} alternating runs:")
        command_times(trees, args.repeat)
    write_times()


if __name__ == "__main__":
    main()
