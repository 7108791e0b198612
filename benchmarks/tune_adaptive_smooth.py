"""How ``adaptive-smooth``'s voltage penalty ``delta`` (``AdaptiveGains.beta_layer``) was chosen.

Runs passive, hinf and ``adaptive-smooth`` for each ``delta`` of a grid on the *tuning* seeds
only (:data:`semiactive.studies.paper.TUNING_SEEDS`) and prints, per ``delta``, the mean J4 / J1 /
J6
and how many seeds meet each target of :data:`semiactive.studies.paper.TARGETS`, plus the chattering
measure (voltage total variation per second on the bump). The held-out seeds are not touched
here; ``semiactive paper`` reports them.

Rule (fixed before the held-out seeds were run): the ``delta`` of the grid that meets the most
(target, seed) pairs on the tuning seeds (ties: the larger ``delta``). J4 falls as ``delta``
grows and J1 rises, so no ``delta`` meets every target.

Run: ``python benchmarks/tune_adaptive_smooth.py [--deltas 150,200,300,400,600,1000]
[--config FILE]`` (``--config``: a ``semiactive paper --config`` file, e.g. another damper).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from semiactive.studies.paper import TARGETS, TUNING_SEEDS, PaperConfig, evaluate_targets, run_paper


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--deltas", default="150,200,300,400,600,1000")
    ap.add_argument("--seeds", default=",".join(map(str, TUNING_SEEDS)))
    ap.add_argument("--config", default=None, help="a semiactive paper --config file")
    args = ap.parse_args()
    deltas = [float(x) for x in args.deltas.split(",")]
    seeds = [int(x) for x in args.seeds.split(",")]
    ids = [t[0] for t in TARGETS]
    print(
        "delta [N/V] | mean J4 bump/sine/cgrade | mean J1 bump/sine/cgrade | mean J6 bump/cgrade"
        " | TV bump [V/s] | met | seeds meeting " + " ".join(ids)
    )
    for delta in deltas:
        # the tuning seeds only: no held-out seeds, no step check, no settled repeat
        only = {"controllers": ("passive", "hinf", "adaptive-smooth"), "heldout_seeds": (),
                "step_check": False, "settle": 0.0}  # fmt: skip
        base = (PaperConfig(**only) if args.config is None
                else PaperConfig.from_toml(args.config, **only))  # fmt: skip
        counts = dict.fromkeys(ids, 0)
        rows = []
        for seed in seeds:
            cfg = replace(base, seed=seed, gains=replace(base.gains, beta_layer=delta))
            res = run_paper(cfg)
            for t in evaluate_targets(res.table, res.estimates, "adaptive-smooth"):
                counts[t["id"]] += t["holds"]
            tab = res.table["adaptive-smooth"]
            run = res.runs["adaptive-smooth"]
            m = (run.t >= 11.0) & (run.t <= 14.0)
            tv = np.sum(np.abs(np.diff(run.v[m]))) / 3.0
            rows.append([tab["bump"]["J4"], tab["sine"]["J4"], tab["cgrade"]["J4"],
                         tab["bump"]["J1"], tab["sine"]["J1"], tab["cgrade"]["J1"],
                         tab["bump"]["J6"], tab["cgrade"]["J6"], tv])  # fmt: skip
        mean = np.mean(rows, axis=0)
        print(f"{delta:7.0f} | {mean[0]:.3f}/{mean[1]:.3f}/{mean[2]:.3f} | "
              f"{mean[3]:.3f}/{mean[4]:.3f}/{mean[5]:.3f} | {mean[6]:.3f}/{mean[7]:.3f} | "
              f"{mean[8]:.1f} | {sum(counts.values())} | "
              + " ".join(f"{counts[i]}/{len(seeds)}" for i in ids), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
