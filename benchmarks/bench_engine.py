"""Benchmark: the paper's 22 s timeline at dt = 1e-4 s, passive controller.

Times the compiled engine (cold = first call in this process, including loading numba's cache or
compiling; warm = best of several further calls) and, in the same run, a straightforward SciPy
implementation of the same model: the five-state ODE (1)-(3) in a Python right-hand side, the
same road (sampled from the same PaperRoad), ``solve_ivp`` (RK45, rtol=1e-6, atol=1e-9, output
on the same 1e-4 s grid). Prints both, their ratio and how far the two solutions are apart.

``--before REV`` also times the engine of git revision ``REV`` of this repository side by side
(the two ``simulate`` calls alternate, so a busy machine slows both alike) and prints the median
ratio of their times: how much faster or slower the current engine is. Each revision runs in a
process of its own (this script's ``--worker`` mode), its source tree first on ``PYTHONPATH``;
``REV`` is extracted into a temporary folder (``--tree DIR``: that folder, kept, so that its
numba cache, ``DIR/numba-cache``, is reused by the next run). The worker uses only names both
the flat layout and the subpackages have at the top level (``semiactive.simulate``,
``QuarterCar``, ``default_damper``, ``roads``, ``registry``), so ``REV`` may be either.

``--controllers a,b,...`` times those registered controllers side by side instead of passive.

``--instructions`` also counts the instructions of one warm ``simulate`` of each controller
(``valgrind --tool=callgrind``; with ``--before``, of both revisions): repeatable on a busy
machine, unlike wall time. Method: the worker first builds each controller and runs it once
(compilation or cache load, not counted), then runs each counted call as the comparison
callback of libc's ``lfind`` over one element, called through ``ctypes``; callgrind collects
only inside CPython's ``_CallPythonObject`` (which runs a ``ctypes`` callback:
``--collect-atstart=no --toggle-collect=_CallPythonObject``) and writes one profile per callback
(``--dump-after=...``); the worker names the profile of each counted call (numba runs ctypes
callbacks of its own while it loads its cache: their profiles are left out). An empty
callback is counted too (the call's overhead, a few thousand instructions) and subtracted.
``--pairs 0`` skips the wall times. Under valgrind, LLVM sees another CPU
than the real one, so for these runs numba compiles for the CPU valgrind reports
(``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES``: same code for both revisions), first natively,
so that the counted processes load it from the cache.

Run: ``python benchmarks/bench_engine.py [--repeat N] [--before 169694f] [--controllers
passive,skyhook,adaptive-composite] [--instructions] [--no-scipy]``.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
NOW = "now"
CALLGRIND_DIR = "BENCH_ENGINE_CALLGRIND_DIR"  # where the worker finds callgrind's profiles
#: Prints LLVM's name and features of the host CPU (run under valgrind: the CPU it emulates).
CPU_PROBE = "import llvmlite.binding as ll; print(ll.get_host_cpu_name()); " \
            "print(ll.get_host_cpu_features().flatten())"  # fmt: skip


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


# -- the worker: one revision's engine in a process of its own ----------------------------------
def serve(dt: float) -> None:
    """Answer one line of JSON per command line read from stdin, with the ``semiactive`` found
    first on ``sys.path``:

    ``where -``: the package's folder; ``warm NAME``: build the registered controller ``NAME``
    and run it once (compilation or cache load), its time [s] and a digest of ``x2``; ``time
    NAME``: the time [s] of one more run; ``count NAME``: one run inside ``lfind`` (see the
    module docstring; ``-``: none)."""
    import semiactive as sa

    road = sa.roads.PaperRoad(seed=0)
    duration = road.PAPER_DURATION
    ctrls = {}
    cmp_type = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    key, one, size = ctypes.c_char(), (ctypes.c_char * 1)(), ctypes.c_size_t(1)

    def run(name: str):
        return sa.simulate(road, ctrls[name], duration=duration, dt=dt)

    def _parts() -> int:
        """The number of the last profile callgrind wrote (0: none yet)."""
        if CALLGRIND_DIR not in os.environ:
            return 0
        found = Path(os.environ[CALLGRIND_DIR]).glob("callgrind.out.*")
        return max((int(p.suffix[1:]) for p in found), default=0)

    for line in sys.stdin:
        cmd, name = line.split()
        if cmd == "where":
            out = str(Path(sa.__file__).parent)
        elif cmd == "warm":
            reg = sa.registry
            setup = reg.ControllerSetup(name, sa.QuarterCar(), sa.default_damper(), dt, {})
            ctrls[name] = reg.CONTROLLERS.build(setup)
            t0 = time.perf_counter()
            x2 = np.ascontiguousarray(run(name).x2)
            out = {"seconds": time.perf_counter() - t0,
                   "x2_sha1": hashlib.sha1(x2.tobytes()).hexdigest(),
                   "x2_max": float(np.max(np.abs(x2)))}  # fmt: skip
        elif cmd == "time":
            t0 = time.perf_counter()
            run(name)
            out = time.perf_counter() - t0
        elif cmd == "count":
            done = []

            def once(_a, _b, name=name, done=done) -> int:
                if not done:  # lfind over one element compares once; never run twice
                    done.append(name == "-" or run(name))
                return 0

            before = _parts()
            libc.lfind(ctypes.byref(key), one, ctypes.byref(size), 1, cmp_type(once))
            after = _parts()
            if CALLGRIND_DIR in os.environ and after != before + 1:  # another callback inside
                raise SystemExit(f"bench_engine worker: {after - before} profiles of one call")
            out = after
        else:
            raise SystemExit(f"bench_engine worker: unknown command {line!r}")
        print(json.dumps(out), flush=True)


def worker_env(src: Path | None, cache: Path | None, extra: dict | None = None) -> dict:
    """The environment of a worker: ``src`` (None: this tree's ``src``) first on
    ``PYTHONPATH``, numba's cache in ``cache`` (None: the package's ``__pycache__``)."""
    env = {**os.environ, **(extra or {})}
    src = src if src is not None else ROOT / "src"
    env["PYTHONPATH"] = os.pathsep.join([str(src), *filter(None, [env.get("PYTHONPATH")])])
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def worker_command(dt: float) -> list[str]:
    return [sys.executable, str(Path(__file__).resolve()), "--worker", "--dt", repr(dt)]


class Worker:
    """A worker process (:func:`serve`) answering one command at a time."""

    def __init__(self, env: dict, dt: float) -> None:
        self.proc = subprocess.Popen(worker_command(dt), env=env, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)  # fmt: skip

    def ask(self, cmd: str, name: str = "-"):
        self.proc.stdin.write(f"{cmd} {name}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"bench_engine: the worker died on {cmd} {name}")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def side_by_side(old: Worker, new: Worker, pairs: int, name: str) -> dict:
    """Alternating timed runs (before, now) of the controller ``name`` in the two workers
    (warmed up first): their times [s] and the ratios now / before."""
    w_old, w_new = old.ask("warm", name), new.ask("warm", name)
    t_old, t_new = [], []
    for _ in range(pairs):
        t_old.append(old.ask("time", name))
        t_new.append(new.ask("time", name))
    t_old, t_new = np.array(t_old), np.array(t_new)
    return {"old": t_old, "new": t_new, "ratio": t_new / t_old,
            "same_x2": w_old["x2_sha1"] == w_new["x2_sha1"],
            "x2_max": (w_old["x2_max"], w_new["x2_max"])}  # fmt: skip


# -- instruction counts ---------------------------------------------------------------------------
def valgrind_cpu(env: dict) -> dict:
    """``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES`` of the CPU LLVM sees under valgrind."""
    proc = subprocess.run(["valgrind", "--tool=none", "-q", sys.executable, "-c", CPU_PROBE],
                          env=env, capture_output=True, text=True, check=True)  # fmt: skip
    name, features = proc.stdout.split()
    return {"NUMBA_CPU_NAME": name, "NUMBA_CPU_FEATURES": features}


def count_instructions(env: dict, dt: float, names: list[str], repeat: int, out: Path) -> dict:
    """``{name: [instructions of each of repeat warm runs]}`` of one worker under callgrind,
    the empty callback's count subtracted."""
    native = Worker(env, dt)  # compile (or load) natively first: slow under valgrind
    for name in names:
        native.ask("warm", name)
    native.close()
    order = ["-"] + [n for n in names for _ in range(repeat)]
    script = "".join(f"warm {n}\n" for n in names) + "".join(f"count {n}\n" for n in order)
    out.mkdir(parents=True, exist_ok=True)
    prefix = out / "callgrind.out"
    cmd = ["valgrind", "--tool=callgrind", "-q", f"--callgrind-out-file={prefix}",
           "--collect-atstart=no", "--toggle-collect=_CallPythonObject",
           "--dump-after=_CallPythonObject",
           *worker_command(dt)]  # fmt: skip
    proc = subprocess.run(cmd, env={**env, CALLGRIND_DIR: str(out)}, input=script, text=True,
                          check=True, stdout=subprocess.PIPE)  # fmt: skip
    numbers = [json.loads(line) for line in proc.stdout.splitlines()[len(names) :]]
    counts = []
    for number in numbers:
        part = prefix.with_name(f"{prefix.name}.{number}")
        found = re.search(r"^(?:summary|totals):\s*(\d+)", part.read_text(), re.MULTILINE)
        counts.append(int(found.group(1)))
    base, result = counts[0], {}
    for name, n in zip(order[1:], counts[1:], strict=True):
        result.setdefault(name, []).append(n - base)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--before", default=None, help="git revision to time side by side")
    ap.add_argument("--pairs", type=int, default=40, help="alternating runs for --before")
    ap.add_argument("--controllers", default="passive",
                    help="controllers timed side by side with --before: a,b,...")  # fmt: skip
    ap.add_argument("--tree", type=Path, default=None,
                    help="folder to extract --before into, kept (numba cache reused)")  # fmt: skip
    ap.add_argument("--instructions", action="store_true",
                    help="instructions of a warm run of each controller (callgrind)")  # fmt: skip
    ap.add_argument("--instruction-repeat", type=int, default=2,
                    help="counted runs per controller and revision")  # fmt: skip
    ap.add_argument("--no-scipy", action="store_true",
                    help="skip the in-process timing of the engine against SciPy")  # fmt: skip
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        serve(args.dt)
        return
    if not args.no_scipy:
        against_scipy(args)
    names = args.controllers.split(",")
    if not (args.before or args.instructions):
        return
    if args.instructions and shutil.which("valgrind") is None:
        raise SystemExit("bench_engine: --instructions needs valgrind")
    with tempfile.TemporaryDirectory() as tmp:
        trees: dict[str, tuple[Path | None, Path | None]] = {NOW: (None, None)}
        if args.before:
            into = args.tree if args.tree is not None else Path(tmp) / "before"
            trees = {args.before: (extract_revision(args.before, into), into / "numba-cache"),
                     **trees}  # fmt: skip
        envs = {rev: worker_env(src, cache) for rev, (src, cache) in trees.items()}
        walls = {}
        if args.before and args.pairs > 0:
            old, new = Worker(envs[args.before], args.dt), Worker(envs[NOW], args.dt)
            print(f"before ({args.before}): {old.ask('where')}\nnow: {new.ask('where')}")
            for name in names:
                r = side_by_side(old, new, args.pairs, name)
                walls[name] = r
                p25, med, p75 = np.percentile(r["ratio"], [25, 50, 75])
                print(f"{name}, side by side with {args.before} ({args.pairs} pairs):")
                print(f"  {args.before}: best {r['old'].min() * 1e3:.1f} ms, median "
                      f"{np.median(r['old']) * 1e3:.1f} ms; now: best {r['new'].min() * 1e3:.1f}"
                      f" ms, median {np.median(r['new']) * 1e3:.1f} ms")  # fmt: skip
                print(f"  median ratio now / {args.before}: {med:.3f} "
                      f"(quartiles {p25:.3f}, {p75:.3f})")  # fmt: skip
                print(f"  same x2 (bit for bit): {'yes' if r['same_x2'] else 'no'}"
                      f" (max |x2| {r['x2_max'][0]:.6g} m, {r['x2_max'][1]:.6g} m)")  # fmt: skip
            old.close()
            new.close()
        counts = {}
        if args.instructions:
            cpu = valgrind_cpu(envs[NOW])
            print(f"instructions: numba compiled for {cpu['NUMBA_CPU_NAME']} (valgrind's CPU)")
            for rev, env in envs.items():
                env = {**env, **cpu}
                counts[rev] = count_instructions(env, args.dt, names, args.instruction_repeat,
                                                 Path(tmp) / f"callgrind-{rev}")  # fmt: skip
        summary(args, names, walls, counts)


def summary(args, names: list[str], walls: dict, counts: dict) -> None:
    """The table: per controller, median wall times and instructions, before and now."""
    rev = args.before
    head = f"{'controller':20s}"
    if walls:
        head += f" {'wall ' + rev:>14s} {'wall now':>10s} {'ratio':>6s}"
    if counts:
        if rev:
            head += f" {'instr ' + rev:>15s}"
        head += f" {'instr now':>15s}"
        if rev:
            head += f" {'ratio':>8s}"
    what = ["wall: median ms"] if walls else []
    what += [f"instructions: min of {args.instruction_repeat} counted runs"] if counts else []
    print(f"\nwarm simulate of the paper road ({'; '.join(what)})")
    print(head)
    for name in names:
        row = f"{name:20s}"
        if walls:
            w = walls[name]
            row += (f" {np.median(w['old']) * 1e3:14.1f} {np.median(w['new']) * 1e3:10.1f}"
                    f" {np.median(w['ratio']):6.3f}")  # fmt: skip
        if counts:
            now = min(counts[NOW][name])
            if rev:
                then = min(counts[rev][name])
                row += f" {then:15,d}"
            row += f" {now:15,d}"
            if rev:
                row += f" {now / then:8.4f}"
        print(row)
    if counts:
        spread = max(max(v) / min(v) - 1 for c in counts.values() for v in c.values())
        print(f"(largest spread of the counted runs of one controller: {spread:.2e})")


def against_scipy(args) -> None:
    """The engine in this process, cold and warm, against SciPy's solve_ivp (passive)."""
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


if __name__ == "__main__":
    main()
