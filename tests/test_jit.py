"""Compiled code you can trust: the on-disk cache is keyed on the content of what each kernel
compiles with (:mod:`semiactive.core.jit`).

A changed constant is seen wherever it is defined, an edit recompiles only what reaches it, the
same sources recompile nothing wherever and whenever they were written, a cache that cannot be
read or written is a warning and never an error (also with two processes compiling at once), and
old files do not pile up.
"""

import importlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
import types
from pathlib import Path

import numpy as np
import pytest

import semiactive
from semiactive.control import adaptive
from semiactive.core import jit

TIMEOUT = 600


def _module(tmp_path, name, source):
    """A real module ``name`` (a file, imported) holding ``source``."""
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(source))
    mod = types.ModuleType(name)
    mod.__file__ = str(path)
    sys.modules[name] = mod
    exec(compile(path.read_text(), str(path), "exec"), mod.__dict__)
    return mod


SOURCE = """
    from semiactive.core.jit import njit_cached
    SCALE = {scale}

    @njit_cached(inline="always")
    def helper(x):
        return SCALE * x{tail}

    @njit_cached()
    def kernel(x):
        \"\"\"{doc}\"\"\"
        return helper(x) + 1.0
"""


def _kernel_fp(tmp_path, name, scale="2.0", tail="", doc="doc", lines=0):
    src = "\n" * lines + SOURCE.format(scale=scale, tail=tail, doc=doc)
    mod = _module(tmp_path, name, src)
    try:
        return jit.fingerprint(mod.kernel)
    finally:
        del sys.modules[name]


def test_fingerprint_sees_constants_and_callees_but_not_docstrings_or_line_numbers(tmp_path):
    base = _kernel_fp(tmp_path, "fp_a")
    assert _kernel_fp(tmp_path, "fp_a") == base  # the same source: the same key
    assert _kernel_fp(tmp_path, "fp_a", doc="another docstring") == base
    assert _kernel_fp(tmp_path, "fp_a", lines=7) == base  # moved down 7 lines
    assert _kernel_fp(tmp_path, "fp_a", scale="3.0") != base  # a global constant it reads
    assert _kernel_fp(tmp_path, "fp_a", tail=" * 1.0") != base  # a function it inlines
    assert _kernel_fp(tmp_path, "fp_b") != base  # another module: another function


def test_fingerprint_sees_the_values_read_from_other_modules(monkeypatch):
    """``adaptive_law`` reads the measurement offsets of ``controllers.py`` (imported by
    value): a changed offset is a new key; so is a changed bound read by the batch engine
    through the one failure classification."""
    from semiactive.sim import batch, failures

    before = jit.fingerprint(adaptive.adaptive_law)
    monkeypatch.setattr(adaptive, "M_X2D", adaptive.M_X2D + 1)
    jit.fingerprint.cache_clear()
    assert jit.fingerprint(adaptive.adaptive_law) != before
    before = jit.fingerprint(batch.run_batch_kernel)
    monkeypatch.setattr(failures, "STROKE_BOUND", 1e-9)
    jit.fingerprint.cache_clear()
    assert jit.fingerprint(batch.run_batch_kernel) != before
    monkeypatch.undo()
    jit.fingerprint.cache_clear()


def test_a_kernel_type_stands_for_its_bound_functions(tmp_path):
    """An engine specialised on a damper's parameters type is keyed on the damper's kernel:
    the type's fingerprint follows the functions bound to it."""
    from semiactive.models.damper_kernels import LUGRE_KERNEL, LuGreParams

    assert jit.bound_kernels(LuGreParams) == (LUGRE_KERNEL.force, LUGRE_KERNEL.update)
    # the engine's dispatch stubs: their overloads are found in numba's typing registry
    from semiactive.control.controllers import controller_step
    from semiactive.models.damper_kernels import damper_force, damper_update

    for stub in (damper_force, damper_update, controller_step):
        assert [f.__name__ for f in jit.overloads_of(stub)] == [f"_{stub.__name__}_impl"]
    mod = _module(tmp_path, "fp_bound", SOURCE.format(scale="2.0", tail="", doc=""))
    T = jit.kernel_type("T", ("a",), "fp_bound")
    jit.bind_kernel(T, mod.helper)
    first = jit.fingerprint(T)
    jit.bind_kernel(T, mod.kernel)
    assert jit.fingerprint(T) != first
    del sys.modules["fp_bound"]


VARIANTS = {
    "options": ("@njit_cached()", "@njit_cached(fastmath=True)"),
    "enum": ("DEFAULT = Mode.A", "DEFAULT = Mode.B"),
    "fields": ('P = collections.namedtuple("P", ("a", "b"))',
               'P = collections.namedtuple("P", ("b", "a"))'),
    "numba type": ("DT = types.float64", "DT = types.float32"),
    "overload": ("return lambda x: 2.0 * x", "return lambda x: 3.0 * x"),
    "module attribute": ("K = 1.0", "K = 2.0"),
}  # fmt: skip
VARIANT_SOURCE = """
import collections
from enum import Enum
from numba import types
from numba.extending import overload
from semiactive.core.jit import njit_cached
import {name}_b as other

class Mode(Enum):
    A = 1
    B = 2

DEFAULT = Mode.A
P = collections.namedtuple("P", ("a", "b"))
CONST = P(1.0, 2.0)
DT = types.float64
K = 1.0

def stub(x):
    raise NotImplementedError

@overload(stub)
def _stub_impl(x):
    return lambda x: 2.0 * x

@njit_cached()
def kernel(x):
    return stub(x) + CONST.a + (1.0 if DEFAULT == Mode.A else 0.0) + other.me.K + DT(1.0)
"""


@pytest.mark.parametrize("what", list(VARIANTS))
def test_fingerprint_sees_options_enums_tuples_numba_types_overloads_cycles(tmp_path, what):
    """Each edit changes what the kernel compiles to, so it must change the fingerprint: the
    decorator's options, a plain ``Enum`` member, a named tuple's fields, a numba type, an
    implementation registered by numba's plain ``overload``, and a constant read through two
    modules that import each other (which must not recurse without end)."""
    old, new = VARIANTS[what]
    name = f"variant_{what.replace(' ', '_')}"
    src = VARIANT_SOURCE.format(name=name)
    assert src.count(old) == 1
    prints = []
    for i, text in enumerate((old, old, new)):  # the same module, in three folders
        folder = tmp_path / str(i)
        folder.mkdir()
        (folder / f"{name}.py").write_text(src.replace(old, text))
        (folder / f"{name}_b.py").write_text(f"import {name} as me\n")
        sys.path.insert(0, str(folder))
        try:
            prints.append(jit.fingerprint(importlib.import_module(name).kernel))
        finally:
            sys.path.remove(str(folder))
            del sys.modules[name], sys.modules[f"{name}_b"]
    assert prints[0] == prints[1] != prints[2]


# -- a copy of the package: moved, rewritten, edited ----------------------------------------------
PROBE = """
import json, sys, warnings
from semiactive.core.errors import CacheWarning
warnings.simplefilter("error", category=CacheWarning)
import numpy as np
from semiactive import QuarterCar, SimulationError, simulate
from semiactive.core import jit
from semiactive.control.controllers import Passive
from semiactive.sim.batch import run_batch, run_row
from semiactive.models.dampers import default_damper
from semiactive.models.roads import PaperRoad
assert __import__("semiactive").__file__.startswith(sys.argv[1]), "not the copy"
road, dt, n = PaperRoad(seed=0), 1e-4, 500
x2_end = v_max = None
try:
    sim = simulate(road, duration=n * dt, dt=dt)
    engine, x2_end, v_max = "SUCCESS", float(sim.x2[-1]), float(sim.v.max())
except SimulationError as e:
    engine = e.outcome.name
car, d = QuarterCar(), default_damper()
row = run_row(car, d, Passive())
res = run_batch(row[None], road.profile(np.arange(2 * n + 1) * dt / 2), dt, {"all": (0, n)})
print(json.dumps({"engine": engine, "batch": int(res.outcome[0]), "stats": jit.cache_stats(),
                  "x2_end": x2_end, "v_max": v_max}))
"""


def _probe(root: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(root)
    proc = subprocess.run([sys.executable, "-c", PROBE, str(root)], capture_output=True,
                          text=True, env=env, timeout=TIMEOUT, cwd=root)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _cache_files(folder: Path) -> dict[str, bytes]:
    """Every cache file under ``folder`` (each subpackage caches in its own ``__pycache__``)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*.nb[ic]")}


@pytest.mark.slow
def test_a_copy_of_the_package_recompiles_only_what_an_edit_reaches(tmp_path):
    """A copy of the package in a new place, every file rewritten (new times, as a reinstall
    does), with the cache of this process's package copied beside it, compiles nothing. Then
    ``vehicles.STROKE_BOUND = 1e-9`` (a constant of another module than the kernels reading
    it) and a comment in ``cli.py``: the engine and the batch engine see the new bound (the run
    fails with ``STROKE_BOUND``), the kernels that do not read it (the road's) are loaded from
    the cache, and the cache holds the same files as before (replaced,
    none piled up); a cache file of numba's own naming (an earlier version's) is removed. Then
    the bound back and a literal of the passive controller's kernel edited (the engine inlines
    it through its token's type): the passive run commands 1 V; then the damper dispatch's
    overload edited (half the step for the damper state): the run moves differently."""
    from semiactive.control.controllers import Passive
    from semiactive.models.roads import PaperRoad
    from semiactive.sim.batch import run_batch, run_batch_kernel, run_row

    # warm this process's cache with the probe's kernels, then copy sources and cache
    car, d = semiactive.QuarterCar(), semiactive.default_damper()
    semiactive.simulate(PaperRoad(seed=0), duration=0.05, dt=1e-4)
    row = run_row(car, d, Passive())
    run_batch(row[None], np.zeros(11), 1e-4, {"all": (0, 5)})
    src = Path(semiactive.__file__).parent
    # each subpackage caches beside its sources (the batch engine's in sim/__pycache__)
    assert Path(run_batch_kernel.stats.cache_path) == src / "sim" / "__pycache__"
    root = tmp_path / "site"
    dst = root / "semiactive"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
    for cache in src.rglob("__pycache__"):
        (dst / cache.relative_to(src)).mkdir(exist_ok=True)
        for f in cache.glob("*-sa.py*"):
            if ".tmp." not in f.name:
                shutil.copy(f, dst / cache.relative_to(src) / f.name)
    later = time.time() + 3600
    for f in dst.rglob("*.py"):
        f.write_bytes(f.read_bytes())
        os.utime(f, (later, later))

    first = _probe(root)
    assert first["engine"] == "SUCCESS" and first["batch"] == 0
    compiled = {k: m for k, (h, m) in first["stats"].items() if m}
    assert not compiled, f"the same sources compiled again: {compiled}"
    before = _cache_files(dst)

    legacy = dst / "sim" / "__pycache__" / "loop._run_chunk-123.py311.nbi"
    legacy.write_bytes(b"numba's own naming")
    vehicles = dst / "models" / "vehicles.py"
    text = vehicles.read_text()
    assert "\nSTROKE_BOUND = 1.0\n" in text
    vehicles.write_text(text.replace("\nSTROKE_BOUND = 1.0\n", "\nSTROKE_BOUND = 1e-9\n"))
    with open(dst / "cli" / "main.py", "a") as f:
        f.write("# an edit that reaches no kernel\n")

    second = _probe(root)
    assert second["engine"] == "STROKE_BOUND" and second["batch"] == 1  # Outcome.STROKE_BOUND
    stats = second["stats"]
    recompiled = {k for k, (h, m) in stats.items() if m}
    assert any(k.startswith("semiactive.sim.loop._run_chunk_") for k in recompiled)
    assert "semiactive.sim.batch.run_batch_kernel" in recompiled
    for name in ("semiactive.models.roads.kernels._ou_filter",):
        assert stats[name][1] == 0 and stats[name][0] > 0, (name, stats[name])
    after = _cache_files(dst)
    assert not legacy.exists()
    assert sorted(after) == sorted(before)  # replaced in place: no file piled up
    assert any(after[k] != before[k] for k in after)

    vehicles.write_text(text)  # the bound back, and the passive kernel commands 1 V
    controllers = dst / "control" / "controllers.py"
    src_ctrl = controllers.read_text()
    edit = "def _passive_kernel(k, t, dt, meas, p, s, v, rec):\n    for j in range(v.shape[0]):\n"
    zero, one = edit + "        v[j] = 0.0\n", edit + "        v[j] = 1.0\n"
    assert src_ctrl.count(zero) == 1
    controllers.write_text(src_ctrl.replace(zero, one))
    third = _probe(root)
    assert third["engine"] == "SUCCESS" and third["v_max"] == 1.0 and first["v_max"] == 0.0
    kernels = dst / "models" / "damper_kernels.py"
    src_k = kernels.read_text()
    call = "            first(dampers[j], s, o, x, xd, v, h)\n"
    assert src_k.count(call) == 1
    kernels.write_text(src_k.replace(call, call.replace(", h)", ", 0.5 * h)")))
    fourth = _probe(root)
    assert fourth["engine"] == "SUCCESS" and fourth["x2_end"] != third["x2_end"]


# -- caches that cannot be read or written; two processes at once --------------------------------
RACE = """
import os, sys, time, warnings
from pathlib import Path
sys.path.insert(0, sys.argv[1])
start = Path(sys.argv[2])
deadline = time.monotonic() + 120
while not start.exists():  # both processes start compiling together
    if time.monotonic() > deadline:
        sys.exit("the start file never appeared")
    time.sleep(0.001)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import racer
    out = [getattr(racer, f"f{i}")(3.0) for i in range(racer.N)]
print(out, [str(w.message) for w in caught], racer.stats())
"""

RACER = (
    """
from semiactive.core.jit import njit_cached, cache_stats
N = {n}
"""
    + "".join(
        f"""
@njit_cached()
def f{i}(x):
    y = 0.0
    for k in range(100):
        y += (x + {i}) / (k + 1)
    return y
"""
        for i in range(6)
    )
    + """
def stats():
    return sorted(cache_stats().values())
"""
)


def _expected(i, x=3.0):
    return sum((x + i) / (k + 1) for k in range(100))


def _racers(tmp_path, env, n=6):
    (tmp_path / "racer.py").write_text(RACER.format(n=n))
    start = tmp_path / "start"
    start.unlink(missing_ok=True)
    procs = [subprocess.Popen([sys.executable, "-c", RACE, str(tmp_path), str(start)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]  # fmt: skip
    start.write_text("go")
    outs = []
    for p in procs:
        out, err = p.communicate(timeout=TIMEOUT)
        assert p.returncode == 0, err[-3000:]
        outs.append(out.strip().splitlines()[-1])
    return outs


def test_two_processes_compiling_the_same_kernels_at_once_then_a_third_loads_them(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    outs = _racers(tmp_path, env)
    want = repr([_expected(i) for i in range(6)])
    for out in outs:
        assert out.startswith(want), out
        assert "Warning" not in out
    third = _racers(tmp_path, env)
    for out in third:
        assert out.startswith(want) and out.endswith("[(1, 0), (1, 0), (1, 0), (1, 0), (1, 0), "
                                                     "(1, 0)]"), out  # fmt: skip


def _python(folder, code, env):
    """``code`` in a new Python with ``folder`` on its path and every warning shown: its
    stdout (stripped) and stderr, once it exits 0."""
    head = f"import sys, warnings; sys.path.insert(0, {str(folder)!r}); "
    head += "warnings.simplefilter('always'); "
    proc = subprocess.run([sys.executable, "-c", head + code], env=env, capture_output=True,
                          text=True, timeout=TIMEOUT)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout.strip(), proc.stderr


def _run_racer(tmp_path, env):
    (tmp_path / "racer.py").write_text(RACER.format(n=2))
    return _python(tmp_path, "import racer; print(racer.f0(3.0), racer.f1(3.0), racer.stats())",
                   env)  # fmt: skip


def test_damaged_or_unwritable_cache_files_are_a_warning_and_the_code_still_runs(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    want = f"{_expected(0)} {_expected(1)}"
    out, err = _run_racer(tmp_path, env)
    assert out == f"{want} [(0, 1), (0, 1)]" and "CacheWarning" not in err
    files = sorted(cache.rglob("racer.f0-sa.*"))
    assert [f.suffix for f in files] == [".nbc", ".nbi"]
    for f in files:  # damaged: garbage in the index and the data file of f0
        f.write_bytes(b"\x80\x04garbage")
    out, err = _run_racer(tmp_path, env)
    assert out == f"{want} [(0, 1), (1, 0)]"  # f0 compiled again, f1 loaded
    assert "CacheWarning" in err and "cannot be read" in err and err.count("\n") < 10
    out, err = _run_racer(tmp_path, env)  # f0's cache was written anew
    assert out == f"{want} [(1, 0), (1, 0)]" and "CacheWarning" not in err
    index = next(cache.rglob("racer.f1-sa.*.nbi"))
    index.unlink()
    index.mkdir()  # an index that is a folder: it can be neither read nor replaced
    out, err = _run_racer(tmp_path, env)
    assert out.startswith(want) and "cannot be read" in err and "cannot be cached" in err


SWAP = """from semiactive.core.jit import njit_cached, cache_stats
K = {k}


@njit_cached()
def f(x):
    return K * x
"""


def _swap_env(cache):
    return {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONDONTWRITEBYTECODE": "1"}


def _run_swap(tmp_path, k, cache):
    (tmp_path / "swap.py").write_text(SWAP.format(k=k))
    out, err = _python(tmp_path, "import swap; print(swap.f(3.0), *swap.cache_stats()['swap.f'])",
                       _swap_env(cache))  # fmt: skip
    return out.split(), err


def test_a_data_file_of_another_version_or_damaged_is_never_loaded(tmp_path):
    """A data file carries its stamp, key and checksum. One written for another version of the
    function and swapped in under the same name (numba's own key does not see a global's
    value, so the name is the same) is not loaded; one with a flipped byte is a warning; the
    code computes the right value each time."""
    assert _run_swap(tmp_path, 2.0, tmp_path / "x")[0] == ["6.0", "0", "1"]
    assert _run_swap(tmp_path, 3.0, tmp_path / "y")[0] == ["9.0", "0", "1"]
    (ours,), (theirs,) = (list((tmp_path / c).rglob("swap.f-sa.*.nbc")) for c in "xy")
    assert ours.name == theirs.name
    shutil.copy(theirs, ours)  # K = 3's code where K = 2's was
    out, err = _run_swap(tmp_path, 2.0, tmp_path / "x")
    assert out == ["6.0", "0", "1"] and "CacheWarning" not in err  # compiled, not loaded
    assert _run_swap(tmp_path, 2.0, tmp_path / "x")[0] == ["6.0", "1", "0"]  # written anew
    raw = bytearray(ours.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    ours.write_bytes(bytes(raw))
    out, err = _run_swap(tmp_path, 2.0, tmp_path / "x")
    assert out == ["6.0", "0", "1"] and "damaged (its checksum does not match)" in err


def test_code_compiled_after_a_global_changed_at_run_time_is_not_cached(tmp_path):
    """numba compiles a new signature with the global's value of the moment; cached under the
    source's fingerprint it would hand that value to the next process. It is not saved."""
    (tmp_path / "swap.py").write_text(SWAP.format(k=2.0))
    env = _swap_env(tmp_path / "c")
    out, err = _python(tmp_path, "import swap; a = swap.f(3.0); swap.K = 5.0; print(a, swap.f(3))",
                       env)  # fmt: skip
    assert out.split() == ["6.0", "15.0"] and "changed while the program ran" in err
    out, _ = _python(tmp_path, "import swap; print(swap.f(3))", env)
    assert out.split() == ["6.0"]  # K = 2 of the source, not the 5 of that run


def test_no_writable_cache_directory_is_a_warning(tmp_path):
    """Every place numba could cache in is blocked (each is below a regular file): one warning,
    the code runs."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    mod_dir = tmp_path / "mod"
    mod_dir.mkdir()
    (mod_dir / "__pycache__").write_text("a file, not a folder")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(blocker / "cache"),
           "XDG_CACHE_HOME": str(blocker / "xdg"), "HOME": str(blocker / "home")}  # fmt: skip
    out, err = _run_racer(mod_dir, env)
    assert out == f"{_expected(0)} {_expected(1)} [(0, 1), (0, 1)]"
    assert err.count("CacheWarning") == 1 and "not cached on disk" in err


def test_stale_cache_files_are_removed_and_others_kept(tmp_path):
    """A cache file of this naming unused for longer than CACHE_KEEP_DAYS, a data file of no
    index older than ORPHAN_SECONDS and a killed writer's temporary file go when the directory
    is next written; a fresh index, a fresh data file of no index (another process may be
    about to write its index) and numba's own files of a module outside the package stay."""
    (tmp_path / "racer.py").write_text(RACER.format(n=1))
    pyc = tmp_path / "__pycache__"
    pyc.mkdir()
    old = time.time() - (jit.CACHE_KEEP_DAYS + 1) * 86400
    names = {"stale": "gone.f-sa.py311.nbi", "stale_data": "gone.f-sa.py311.0123abcd.nbc",
             "orphan": "lost.f-sa.py311.0123abcd.nbc", "tmp": "x-sa.py311.nbi.tmp.0123",
             "fresh": "kept.f-sa.py311.nbi", "foreign": "other.g-12.py311.nbi",
             "new_orphan": "soon.f-sa.py311.0123abcd.nbc"}  # fmt: skip
    for key, name in names.items():
        (pyc / name).write_bytes(b"x")
        if key in ("stale", "stale_data", "tmp"):
            os.utime(pyc / name, (old, old))
        if key == "orphan":
            hour_ago = time.time() - jit.ORPHAN_SECONDS - 60
            os.utime(pyc / name, (hour_ago, hour_ago))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out, _ = _run_racer(tmp_path, env)
    left = {p.name for p in pyc.iterdir()}
    for key in ("stale", "stale_data", "orphan", "tmp"):
        assert names[key] not in left, key
    assert {names["fresh"], names["foreign"], names["new_orphan"]} <= left
    assert any(n.startswith("racer.f0-sa.") and n.endswith(".nbi") for n in left)
