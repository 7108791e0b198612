"""Benchmark: how long the engine takes to compile, per combination of vehicle and controller.

Each combination of vehicle size, damper models and controller kernel is one compilation of the
engine (then cached on disk). This times the first ``simulate`` of each combination in a fresh
process with an empty cache (numba itself warmed up first by an unrelated run, so the first
combination is not charged for it), as wall and CPU time, repeated in several processes (best
of them: a busy machine only slows a run down). ``--before REV`` times the engine of git
revision ``REV`` of this repository the same way, the processes of the two alternating.

Run: ``python benchmarks/bench_compile.py [--repeat 3] [--before d026f15]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_engine import extract_revision

CASES = ("quarter/passive", "quarter/skyhook", "quarter/adaptive-composite", "half/passive",
         "full/passive")  # fmt: skip

WORKER = """
import json, sys, time
from semiactive import simulate
from semiactive.control.controllers import make_controller
from semiactive.models.dampers import LinearDamper
from semiactive.models.roads import BumpRoad
from semiactive.models.vehicles import make_vehicle
simulate(BumpRoad(), duration=0.01, damper=LinearDamper(1500.0))  # numba's own warm-up
out = {}
for case in sys.argv[1:]:
    car, name = case.split("/")
    vehicle = make_vehicle(car)
    ctrl = make_controller(name, vehicle=vehicle)
    w, c = time.perf_counter(), time.process_time()
    simulate(BumpRoad(), ctrl, duration=0.01, vehicle=vehicle)
    out[case] = (time.perf_counter() - w, time.process_time() - c)
print(json.dumps(out))
"""


def _source(rev: str | None, into: Path) -> Path | None:
    """A folder holding the ``semiactive`` package of ``rev`` (None: the installed one)."""
    return None if rev is None else extract_revision(rev, into)


def _time(src: Path | None, cache: Path) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    if src is not None:
        env["PYTHONPATH"] = str(src)
    proc = subprocess.run([sys.executable, "-c", WORKER, *CASES], env=env, capture_output=True,
                          text=True, check=True, cwd=cache)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--before", default=None, help="git revision to time the same way")
    args = ap.parse_args()
    revs = [None] if args.before is None else [args.before, None]
    best: dict = {rev: {} for rev in revs}
    with tempfile.TemporaryDirectory() as tmp:
        srcs = {rev: _source(rev, Path(tmp) / (rev or "now")) for rev in revs}
        for i in range(args.repeat):
            for rev in revs:
                cache = Path(tmp) / f"cache-{rev or 'now'}-{i}"
                cache.mkdir()
                for case, (wall, cpu) in _time(srcs[rev], cache).items():
                    w0, c0 = best[rev].get(case, (float("inf"), float("inf")))
                    best[rev][case] = (min(w0, wall), min(c0, cpu))
    print(f"first simulate of each combination, empty cache (best of {args.repeat} processes)")
    head = f"{'combination':28s} {'now wall':>9s} {'now cpu':>8s}"
    if args.before:
        head += f" {args.before + ' wall':>14s} {'ratio':>6s}"
    print(head)
    for case in CASES:
        wall, cpu = best[None][case]
        line = f"{case:28s} {wall:8.2f}s {cpu:7.2f}s"
        if args.before:
            w0, _ = best[args.before][case]
            line += f" {w0:13.2f}s {wall / w0:6.2f}"
        print(line)


if __name__ == "__main__":
    main()
