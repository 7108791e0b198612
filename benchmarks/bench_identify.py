"""Wall time of ``semiactive identify --dataset utfsm --model all`` (every model fitted on the
20 UTFSM tests and in the five cross-validation folds), this version against git revision
``--before``, side by side, and how far each model's fit on all tests moved.

Each version runs in its own process (``git archive`` of the revision into a temporary
folder, with its own numba cache, warmed by a first short fit so that compilation is not
timed), one after the other on the whole machine.

    python benchmarks/bench_identify.py --before 1edc1e2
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
import json, time
from semiactive.ident.datasets import load_dataset
from semiactive.ident.identification import DamperIdentifier
from semiactive.ident.model_selection import select_model
from semiactive.models.dampers import DAMPER_MODELS
tests = load_dataset("utfsm", 5.0)
for m in DAMPER_MODELS:  # compile (or load) every kernel first
    DamperIdentifier(m).fit([t for t in tests if t.name.startswith("10mm")][:2] + tests[-1:])
t0 = time.perf_counter()
scores, folds = select_model(tests, list(DAMPER_MODELS))
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "fits": {s.model: {"params": s.fit.params_.to_dict(),
    "nrmse": s.fit.mean_nrmse_, "sse": s.fit.sse_, "heldout": s.heldout} for s in scores}}))
"""


def run(src: Path, cache: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", CASE], env=env, check=True, capture_output=True,
                         text=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="git revision to time side by side")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        before = run(extract_revision(args.before, Path(tmp) / "before"), Path(tmp) / "c0")
        now = run(ROOT / "src", Path(tmp) / "c1")
    print(f"select_model over every model: {args.before} {before['wall']:.0f} s, now "
          f"{now['wall']:.0f} s, {before['wall'] / now['wall']:.1f}x\n")  # fmt: skip
    print("| model | mean NRMSE before | now | sum of squares now / before - 1 | largest "
          "relative change of a parameter off 0 | held-out before | now |\n"
          "|---|---|---|---|---|---|---|")  # fmt: skip
    for m, b in before["fits"].items():
        n = now["fits"][m]
        moved = max(abs(n["params"][k] / v - 1) for k, v in b["params"].items()
                    if isinstance(v, float) and abs(v) > 1e-6)  # fmt: skip
        print(f"| {m} | {b['nrmse']:.9f} | {n['nrmse']:.9f} | {n['sse'] / b['sse'] - 1:+.1e} | "
              f"{moved:.1e} | {b['heldout']:.6f} | {n['heldout']:.6f} |")  # fmt: skip


if __name__ == "__main__":
    main()
