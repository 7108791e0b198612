"""Wall time per window of the bound (``optimal_preview``), this version against git revision
``--before``, on the benchmark's starts, side by side, and how far the two optima are apart.

Each case is one 2 s window of the quarter car (ISO C seeds 0-2 and the bump, the benchmark's
roads) solved from the benchmark's starts: 0 V, ``v_max / 2`` and two-state skyhook's voltage
averaged over each interval. Each version runs in its own process (``git archive`` of the
revision into a temporary folder), one case after the other, on one core.

    python benchmarks/bench_bound.py --before 05b99de [--after REV] [--cases iso-C:0,bump:0]

``--after`` times a revision instead of the working tree (so that the tree can change while the
benchmark runs).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_engine import extract_revision  # (this folder is on the path of its scripts)

ROOT = Path(__file__).resolve().parents[1]
CASE = r"""
import json, sys, time, numpy as np
from semiactive import simulate
from semiactive.control.laws import SkyhookOnOff
from semiactive.control.optimal import optimal_preview, voltage_per_interval
from semiactive.models.roads import make_road
spec, seed, T = sys.argv[1], int(sys.argv[2]), 2.0
road = make_road(spec, seed=seed)
run = simulate(road, SkyhookOnOff(), duration=T, dt=1e-4)
sky = voltage_per_interval(run.t[:-1], run.signals["v"][:-1], T)
t0 = time.perf_counter()
b = optimal_preview(road, T, starts={"passive": 0.0, "half": "half", "skyhook-onoff": sky})
wall = time.perf_counter() - t0
(log,) = b.window_log
print(json.dumps({"wall": wall, "cost": b.cost, "iterations": log["iterations"],
                  "objective": log["objective"], "best": log["best"]}))
"""


def solve(src: Path, spec: str, seed: int, cache: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache),
           "OMP_NUM_THREADS": "1"}  # fmt: skip
    out = subprocess.run([sys.executable, "-c", CASE, spec, str(seed)], env=env, check=True,
                         capture_output=True, text=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="git revision to time side by side")
    ap.add_argument("--after", default=None, help="git revision to time instead of this tree")
    ap.add_argument("--cases", default="iso-C:0,iso-C:1,iso-C:2,bump:0")
    args = ap.parse_args()
    cases = [(c.split(":")[0], int(c.split(":")[1])) for c in args.cases.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        trees = {
            args.before: extract_revision(args.before, Path(tmp) / "before"),
            "now": (ROOT / "src" if args.after is None
                    else extract_revision(args.after, Path(tmp) / "after")),
        }  # fmt: skip
        print(f"| road | {args.before} [s] | now [s] | before / now | a_w before | a_w now | "
              "best start (before, now) |\n|---|---|---|---|---|---|---|")  # fmt: skip
        for spec, seed in cases:
            r = {k: solve(src, spec, seed, Path(tmp) / f"cache-{i}")
                 for i, (k, src) in enumerate(trees.items())}  # fmt: skip
            b, n = r[args.before], r["now"]
            print(f"| {spec} seed {seed} | {b['wall']:.1f} | {n['wall']:.1f} | "
                  f"{b['wall'] / n['wall']:.1f} | {b['cost']:.6f} | {n['cost']:.6f} | "
                  f"{b['best']}, {n['best']} |", flush=True)  # fmt: skip
            print(f"  iterations per start: before {b['iterations']}, now {n['iterations']}",
                  flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
