"""Benchmark: the paper's 22 s timeline at dt = 1e-4 s, passive controller.

Times the compiled engine (cold = first call in this process, including loading numba's cache or
compiling; warm = best of several further calls) and, in the same run, a straightforward SciPy
implementation of the same model: the five-state ODE (1)-(3) in a Python right-hand side, the
same road (sampled from the same PaperRoad), ``solve_ivp`` (RK45, rtol=1e-6, atol=1e-9, output
on the same 1e-4 s grid). Prints both, their ratio and how far the two solutions are apart.

``--before REV`` also times the engine of git revision ``REV`` of this repository side by side
(the two ``simulate`` calls alternate, so a busy machine slows both alike) and prints the median
ratio of their times: how much faster or slower the current engine is.

``--controllers a,b,...`` times those registered controllers side by side instead of passive.

Run: ``python benchmarks/bench_engine.py [--repeat N] [--before 776516c] [--controllers
passive,skyhook,adaptive-composite]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]


def scipy_paper_run(road, car, damper, duration, dt, rtol=1e-6, atol=1e-9):
    """The same model as semiactive's engine, written the obvious SciPy way (passive, v = 0)."""
    m1, m2, c, k1, k2 = car.as_array()
    sa, s0, s1, s2, sb, a0 = damper.as_array()
    grid = np.arange(int(round(duration / dt)) + 1) * dt
    t_road = np.arange(2 * grid.size - 1) * (dt / 2)
    d_road = road.profile(t_road)

    def rhs(t, y):
        x1, x2, v1, v2, z = y
        xd = v2 - v1
        zd = xd - a0 * abs(xd) * z
        f = sa * z + s1 * zd + s2 * xd  # v = 0
        d = np.interp(t, t_road, d_road)
        a1 = (c * (v2 - v1) + k2 * (x2 - x1) + k1 * (d - x1) + f) / m1
        a2 = (c * (v1 - v2) + k2 * (x1 - x2) - f) / m2
        return [v1, v2, a1, a2, zd]

    sol = solve_ivp(rhs, (0.0, grid[-1]), np.zeros(5), t_eval=grid, rtol=rtol, atol=atol)
    return grid, sol


def extract_revision(rev: str, into: Path) -> Path:
    """The folder ``into/src`` holding the ``semiactive`` package of git revision ``rev``."""
    into.mkdir(parents=True, exist_ok=True)
    archive = into / "src.tar"
    with open(archive, "wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/semiactive"], stdout=fh,
                       check=True)  # fmt: skip
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def load_revision(rev: str, into: Path):
    """Import the ``semiactive`` package of git revision ``rev`` as ``semiactive_before``."""
    pkg = extract_revision(rev, into) / "semiactive"
    spec = importlib.util.spec_from_file_location(
        "semiactive_before", pkg / "__init__.py", submodule_search_locations=[str(pkg)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["semiactive_before"] = module
    spec.loader.exec_module(module)
    import semiactive_before.roads as roads_before

    return module, roads_before


def _build_before(before, name: str, dt: float):
    """The registered controller ``name`` built by the revision ``before`` (its registry names
    builders as ``semiactive.module:attr``: resolved in ``semiactive_before``)."""
    entry = before.registry.CONTROLLERS.get(name)
    module, _, attr = entry.target.partition(":")
    obj = importlib.import_module(module.replace("semiactive", "semiactive_before", 1))
    for part in attr.split("."):
        obj = getattr(obj, part)
    setup = before.registry.ControllerSetup(name, before.vehicles.QuarterCar(),
                                            before.dampers.default_damper(), dt, {})  # fmt: skip
    return obj.from_setup(setup) if isinstance(obj, type) else obj(setup)


def side_by_side(before, roads_before, duration, dt, pairs, name="passive"):
    """Median ratio (current / before) of alternating timed runs of the controller ``name``
    (built by each revision's ``make_controller``), and both best times."""
    from semiactive import simulate
    from semiactive.control.registry import make_controller
    from semiactive.models.roads import PaperRoad

    now = PaperRoad(seed=0)
    then = roads_before.PaperRoad(seed=0)
    c_now = make_controller(name, dt=dt)
    c_then = _build_before(before, name, dt)
    cur = lambda: simulate(now, c_now, duration=duration, dt=dt)  # noqa: E731
    old = lambda: before.simulate(then, c_then, duration=duration, dt=dt)  # noqa: E731
    cur(), old()
    ratios, t_cur, t_old = [], [], []
    for _ in range(pairs):
        t0 = time.perf_counter()
        old()
        a = time.perf_counter() - t0
        t0 = time.perf_counter()
        cur()
        b = time.perf_counter() - t0
        ratios.append(b / a)
        t_old.append(a)
        t_cur.append(b)
    return float(np.median(ratios)), min(t_cur), min(t_old), np.percentile(ratios, [25, 75])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--before", default=None, help="git revision to time side by side")
    ap.add_argument("--pairs", type=int, default=40, help="alternating runs for --before")
    ap.add_argument("--controllers", default="passive",
                    help="controllers timed side by side with --before: a,b,...")  # fmt: skip
    args = ap.parse_args()

    t0 = time.perf_counter()
    from semiactive import Passive, QuarterCar, default_damper, simulate
    from semiactive.models.roads import PaperRoad

    t_import = time.perf_counter() - t0
    road, car, damper = PaperRoad(seed=0), QuarterCar(), default_damper()
    duration = PaperRoad.PAPER_DURATION

    t0 = time.perf_counter()
    res = simulate(road, Passive(), duration=duration, dt=args.dt, vehicle=car, damper=damper)
    cold = time.perf_counter() - t0
    warm_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        simulate(road, Passive(), duration=duration, dt=args.dt, vehicle=car, damper=damper)
        warm_times.append(time.perf_counter() - t0)
    warm = min(warm_times)

    t0 = time.perf_counter()
    grid, sol = scipy_paper_run(road, car, damper, duration, args.dt)
    t_scipy = time.perf_counter() - t0

    err = np.max(np.abs(sol.y[1] - res.x2)) / np.max(np.abs(res.x2))
    steps = res.t.size - 1
    print(f"paper timeline {duration} s, dt = {args.dt} s ({steps} steps), passive")
    print(f"import semiactive        : {t_import * 1e3:8.1f} ms")
    print(f"semiactive cold          : {cold * 1e3:8.1f} ms (first call: cache load or compile)")
    print(
        f"semiactive warm (best of {args.repeat}): {warm * 1e3:8.1f} ms"
        f"  ({warm / steps * 1e9:.0f} ns/step, median {np.median(warm_times) * 1e3:.1f} ms)"
    )
    print(
        f"scipy solve_ivp RK45     : {t_scipy * 1e3:8.1f} ms  ({sol.nfev} RHS evaluations,"
        f" status {sol.status})"
    )
    print(f"ratio scipy / warm       : {t_scipy / warm:8.0f} x")
    print(f"ratio scipy / cold       : {t_scipy / cold:8.1f} x")
    print(f"max |x2 difference| / max|x2| : {err:.2e}")
    if args.before:
        with tempfile.TemporaryDirectory() as tmp:
            before, roads_before = load_revision(args.before, Path(tmp))
            for name in args.controllers.split(","):
                med, best_cur, best_old, (p25, p75) = side_by_side(
                    before, roads_before, duration, args.dt, args.pairs, name
                )
                print(f"{name}, side by side with {args.before} ({args.pairs} pairs):")
                print(
                    f"  best {args.before}: {best_old * 1e3:.1f} ms, now: {best_cur * 1e3:.1f} ms"
                )
                print(f"  median ratio now / {args.before}: {med:.3f} "
                      f"(quartiles {p25:.3f}, {p75:.3f})")  # fmt: skip


if __name__ == "__main__":
    main()
