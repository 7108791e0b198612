"""How much can previewing the rear dampers gain at best? The half car's bound with the front
dampers held at a causal law's voltages and only the rear ones optimised (knowing the road).

For each road and seed: ``wheelbase-preview`` runs as the benchmark runs it; its front voltage
(averaged over each 2 ms interval of the bound) is held fixed, the rear voltage is optimised by
:func:`~semiactive.control.optimal.optimal_preview` (``fixed={"front": ...}``; starts 0 V,
``v_max / 2`` and the law's own rear voltage), and the result is replayed in the engine. Prints,
per road and seed, the driver's seat's ``a_v`` of passive, the law, the rear-only bound and, if
a ``benchmark.json`` of ``semiactive benchmark --vehicle half`` is given, the free bound and the
best other causal law of that run. Run from the repository root::

    python scripts/rear_bound.py [--benchmark OUT/benchmark.json] [--seeds 3]
"""

from __future__ import annotations

import argparse
import json
import time

from semiactive import simulate
from semiactive.control.optimal import (
    VoltageSchedule,
    bound_cost,
    optimal_preview,
    voltage_per_interval,
)
from semiactive.control.registry import make_controller
from semiactive.models.roads import make_road
from semiactive.models.vehicles import HalfCar
from semiactive.studies.benchmark import DEFAULT_CONTROL_DT, DEFAULT_DT

LAW = "wheelbase-preview"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmark", help="benchmark.json of a half-car benchmark")
    parser.add_argument("--seeds", type=int, default=3, help="ISO C seeds 0 .. N-1")
    parser.add_argument("--duration", type=float, default=2.0, help="[s]")
    args = parser.parse_args()
    car, T = HalfCar(), args.duration
    free = {}
    if args.benchmark:
        doc = json.load(open(args.benchmark))
        free = {
            (s["road"], s["seed"]): (s["cost_replayed"], s["best_causal"], s["best_causal_cost"])
            for s in doc["bound"]["solves"]
        }
    loop = {"dt": DEFAULT_DT, "control_dt": DEFAULT_CONTROL_DT}
    print(
        "| road | seed | passive | wheelbase-preview | rear-only bound | bound | best other "
        "causal | IPOPT [s] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for spec, seed in [("iso-C", s) for s in range(args.seeds)] + [("bump", 0)]:
        road = make_road(spec, seed=seed)
        law = make_controller(LAW, vehicle=car, dt=DEFAULT_CONTROL_DT)
        run = simulate(road, law, duration=T, vehicle=car, **loop)
        passive = simulate(road, duration=T, vehicle=car, **loop)
        v = voltage_per_interval(run.t[:-1], run.voltages[:-1], T)
        start = time.perf_counter()
        bound = optimal_preview(
            road,
            T,
            vehicle=car,
            fixed={"front": v[:, 0]},
            starts={"passive": 0.0, "half": "half", LAW: v},
        )
        seconds = time.perf_counter() - start
        replay = simulate(
            road,
            VoltageSchedule(tuple(bound.v.ravel()), bound.interval, tuple(car.damper_names)),
            duration=T,
            vehicle=car,
            dt=DEFAULT_DT,
        )
        rear_only = bound_cost(replay)
        whole, best, best_cost = free.get((spec, seed), (float("nan"), "?", float("nan")))
        print(
            f"| {spec} | {seed} | {bound_cost(passive):.4f} | {bound_cost(run):.4f} | "
            f"{rear_only:.4f} (model {bound.cost:.4f}) | {whole:.4f} | {best} {best_cost:.4f} "
            f"| {seconds:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
