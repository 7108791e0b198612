"""Runs per second of the batch engine (``semiactive.sim.batch``) on 1 and 2 cores, against the
engine run by run (``semiactive.simulate``) and a straightforward SciPy integration.

The issue-12 workload: the paper's 22 s timeline at dt = 1e-4 s, half the runs passive and half
``skyhook-onoff``, the sprung mass drawn uniformly in [250, 450] kg; J1-J6 in the paper's
windows.

    python benchmarks/bench_batch.py [--runs 10000] [--dask]
    python benchmarks/bench_batch.py --laws all [--runs 2000]
    python benchmarks/bench_batch.py --laws skyhook,hinf
    python benchmarks/bench_batch.py --vehicle half [--runs 256] [--laws passive,skyhook]

``--laws`` prints, per law (every run that law, as the registry builds it), the batch's runs/s
on 1 and 2 cores and ``simulate``'s run by run on 1 core, measured side by side in one process,
and their ratio per core.

``--vehicle half|full`` times the vehicle batch engine (``semiactive.sim.vehicle_batch``) the
same way on that car (the body mass drawn within +-20 %; default the issue-12 mix of passive
and ``skyhook-onoff``; ``--laws all``: every law it runs), side by side with ``simulate`` run by
run (2 cars) in one process, per core.

``--dask`` also runs the same workload as a study (``semiactive.studies.sweep``: chunks of 64 runs
on an
embedded LocalCluster of 2 single-threaded workers, each chunk written to Parquet) and prints
its overhead against the bare batch.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

from semiactive import QuarterCar, default_damper, simulate
from semiactive.control.controllers import Passive
from semiactive.control.laws import SkyhookOnOff
from semiactive.models.roads import PaperRoad
from semiactive.sim.batch import run_batch, run_row

DT, DURATION = 1e-4, 22.0


def workload(runs: int, seed: int = 0):
    d = default_damper()
    rng = np.random.default_rng(seed)
    rows = [run_row(QuarterCar(m2=float(m2)), d, Passive() if i % 2 == 0 else SkyhookOnOff())
            for i, m2 in enumerate(rng.uniform(250.0, 450.0, runs))]  # fmt: skip
    return np.array(rows)


LAWS = ("passive", "constant", "skyhook-onoff", "add", "sh-add", "skyhook", "groundhook",
        "hybrid", "lqr-clipped", "hinf")  # fmt: skip
"""The laws of the table by default: every standard law of the registry and ``hinf``."""


def law_table(names, runs: int, road, samples, windows, rounds: int = 5) -> None:
    """Per law: the batch on 1 and 2 cores and ``simulate`` run by run (6 cars), runs/s, in
    ``rounds`` interleaved rounds: best of each, and the median over the rounds of the per-core
    ratio measured within one round (this machine's speed swings by tens of per cent within a
    minute; a ratio of two measurements a second apart is steadier than either)."""
    from semiactive.control.registry import make_controller

    d = default_damper()
    rng = np.random.default_rng(1)
    cars = [QuarterCar(m2=float(m2)) for m2 in rng.uniform(250.0, 450.0, runs)]
    print("| law | batch, 1 core [runs/s] | batch, 2 cores | simulate, 1 core | batch / simulate "
          "per core (median of rounds) |\n|---|---|---|---|---|")  # fmt: skip
    for name in names:
        ctrl = make_controller(name, dt=DT)
        params = np.array([run_row(c, d, ctrl) for c in cars])
        run_batch(params[:2], samples, DT, windows)  # compile
        simulate(road, ctrl, duration=1.0, dt=DT)
        rate: dict = {1: [], 2: [], "sim": []}
        for _ in range(rounds):
            for key in (1, "sim", 2):
                t0 = time.perf_counter()
                if key == "sim":
                    for car in cars[:6]:
                        simulate(road, ctrl, duration=DURATION, dt=DT, vehicle=car,
                                 record_dt=0.01)  # fmt: skip
                    rate[key].append(6 / (time.perf_counter() - t0))
                else:
                    numba.set_num_threads(key)
                    run_batch(params, samples, DT, windows)
                    rate[key].append(runs / (time.perf_counter() - t0))
        ratio = np.median(np.array(rate[1]) / np.array(rate["sim"]))
        print(f"| {name} | {max(rate[1]):.0f} | {max(rate[2]):.0f} | {max(rate['sim']):.1f} | "
              f"{ratio:.1f} |", flush=True)  # fmt: skip


VEHICLE_LAWS = ("passive", "constant", "skyhook-onoff", "add", "sh-add", "skyhook", "groundhook",
                "hybrid", "modal-skyhook", "lqr-clipped")  # fmt: skip


def vehicle_table(kind: str, names, runs: int, road) -> None:
    """Per law (or the passive/skyhook-onoff mix): the vehicle batch engine on 1 and 2 cores and
    ``simulate`` run by run on 1 core, runs/s, and their ratio per core."""
    from semiactive.control.registry import ControllerSetup
    from semiactive.models.roads import road_inputs_at, vehicle_roads
    from semiactive.models.vehicles import make_vehicle
    from semiactive.sim.vehicle_batch import run_vehicle_batch, vehicle_run_row
    from semiactive.studies.frequency import build_controller

    car, d = make_vehicle(kind), default_damper()
    n = round(DURATION / DT)
    samples = road_inputs_at(car, vehicle_roads(road, car), np.arange(2 * n + 1) * DT / 2)
    rng = np.random.default_rng(0)
    cars = [type(car)(m_body=float(m)) for m in rng.uniform(0.8, 1.2, runs) * car.m_body]
    print(f"| {kind} car, law | batch, 1 core [runs/s] | batch, 2 cores | simulate, 1 core | "
          "batch / simulate per core |\n|---|---|---|---|---|")  # fmt: skip
    for group in names:
        ctrls = [build_controller(ControllerSetup(x, car, d, DT, {})) for x in group.split("+")]
        rows = np.array([vehicle_run_row(c, d, ctrls[i % len(ctrls)]) for i, c in enumerate(cars)])
        run_vehicle_batch(car, rows[:2], samples[:, :201], DT, {"all": (0, 100)})  # compile
        rate = {}
        for threads in (1, 2):
            numba.set_num_threads(threads)
            t0 = time.perf_counter()
            run_vehicle_batch(car, rows, samples, DT, {"all": (0, n)})
            rate[threads] = runs / (time.perf_counter() - t0)
        simulate(road, ctrls[0], duration=0.1, dt=DT, vehicle=car)  # compile
        t0 = time.perf_counter()
        for i in range(2):
            simulate(road, ctrls[i % len(ctrls)], duration=DURATION, dt=DT, vehicle=cars[i],
                     record_dt=DURATION / 2)  # fmt: skip
        sim = 2 / (time.perf_counter() - t0)
        print(f"| {group} | {rate[1]:.0f} | {rate[2]:.0f} | {sim:.1f} | {rate[1] / sim:.0f} |",
              flush=True)  # fmt: skip


def scipy_run(road, car, d, duration):
    """One passive run by ``solve_ivp`` (RK45, rtol 1e-6) of (1)-(3): the straightforward way."""
    m1, m2, c, k1, k2 = car.m1, car.m2, car.c, car.k1, car.k2

    def rhs(t, y):
        x1, x2, u1, u2, z = y
        xd = u2 - u1
        zd = xd - d.a0 * abs(xd) * z
        f = d.sigma_a * z + d.sigma_1 * zd + d.sigma_2 * xd
        fs = c * (u1 - u2) + k2 * (x1 - x2)
        return [u1, u2, (-k1 * (x1 - float(road.profile(np.array([t]))[0])) - fs + f) / m1,
                (fs - f) / m2, zd]  # fmt: skip

    return solve_ivp(rhs, (0.0, duration), np.zeros(5), rtol=1e-6, atol=1e-9, max_step=1e-3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--dask", action="store_true", help="also time the sweep on a LocalCluster")
    ap.add_argument("--laws", default=None, metavar="A,B,...|all",
                    help=f"a table per law instead (all: {', '.join(LAWS)})")  # fmt: skip
    ap.add_argument("--vehicle", choices=("half", "full"), default=None,
                    help="time the vehicle batch engine on this car instead")  # fmt: skip
    args = ap.parse_args()
    road = PaperRoad(seed=0)
    if args.vehicle:
        names = VEHICLE_LAWS if args.laws == "all" else (
            args.laws.split(",") if args.laws else ["passive+skyhook-onoff"])  # fmt: skip
        vehicle_table(args.vehicle, names, min(args.runs, 10_000), road)
        return
    n = round(DURATION / DT)
    t0 = time.perf_counter()
    samples = road.profile(np.arange(2 * n + 1) * DT / 2)
    t_road = time.perf_counter() - t0
    windows = {"all": (0, n), **{k: (round(a / DT), round(b / DT))
                                 for k, (a, b) in road.stages().items()}}  # fmt: skip
    if args.laws:
        names = LAWS if args.laws == "all" else [x.strip() for x in args.laws.split(",")]
        law_table(names, args.runs, road, samples, windows)
        return
    params = workload(args.runs)
    run_batch(params[:2], samples, DT, windows)  # compile
    rates = {}
    for threads in (1, 2):
        numba.set_num_threads(threads)
        t0 = time.perf_counter()
        res = run_batch(params, samples, DT, windows)
        wall = time.perf_counter() - t0
        rates[threads] = args.runs / wall
        print(f"batch, {threads} core(s): {args.runs} runs in {wall:.1f} s = "
              f"{rates[threads]:.0f} runs/s ({(res.outcome == 0).sum()} succeeded)")  # fmt: skip
    print(f"(sampling the road once: {t_road:.2f} s)")
    car, d = QuarterCar(), default_damper()
    simulate(road, SkyhookOnOff(), duration=1.0, dt=DT, vehicle=car)  # compile
    t0 = time.perf_counter()
    for ctrl in (SkyhookOnOff(), SkyhookOnOff()):
        simulate(road, ctrl, duration=DURATION, dt=DT, vehicle=car, record_dt=0.01)
    t_engine = (time.perf_counter() - t0) / 2
    print(f"engine (simulate), 1 core: {1 / t_engine:.1f} runs/s; the batch on 1 core is "
          f"{rates[1] * t_engine:.0f} x faster")  # fmt: skip
    t0 = time.perf_counter()
    scipy_run(road, car, d, 2.0)
    t_scipy = (time.perf_counter() - t0) * DURATION / 2.0
    print(f"SciPy solve_ivp (RK45, rtol 1e-6), 1 core: {1 / t_scipy:.3f} runs/s (from 2 s of "
          f"road); the batch on 1 core is {rates[1] * t_scipy:.0f} x faster")  # fmt: skip
    print(f"10 000 runs on 2 cores: {10_000 / rates[2]:.1f} s (target: 30 s)")
    if args.dask:
        import tempfile

        from semiactive.studies.sweep import Study, run_sweep

        study = Study(controllers=("passive", "skyhook-onoff"), runs=args.runs // 2,
                      vary={"m2": ("uniform", 250.0, 450.0)})  # fmt: skip
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rep = run_sweep(study, f"{tmp}/study", workers=2)
            wall = time.perf_counter() - t0
        print(f"sweep on a LocalCluster of 2 workers: {study.runs * 2} runs in {wall:.1f} s = "
              f"{study.runs * 2 / wall:.0f} runs/s, of which {rep.seconds:.1f} s for the chunks "
              f"(cluster start, warm-up, Parquet, summary, plots included); overhead against "
              f"the bare batch on 2 cores: "
              f"{wall * rates[2] / (study.runs * 2) - 1:+.0%}")  # fmt: skip


if __name__ == "__main__":
    main()
