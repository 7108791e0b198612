"""numba helpers shared by the compiled kernels: fast-math flags, stack arrays, kernel types, and
an on-disk cache keyed on the content of what each kernel compiles with.

Stack arrays
------------
The simulation engine keeps its per-step working vectors (the state, the Runge-Kutta stages,
the damper states) in *stack* arrays whose length is fixed when the engine is compiled. LLVM
then keeps them in registers, which the heap arrays of ``np.empty`` do not allow: for the quarter
car that is the difference between 90 and 145 ns per step.

Kernel types
------------
Damper and controller kernels are inlined into the engine, which numba compiles once per
combination of their *types*. Each kernel is known by a named-tuple type (:func:`kernel_type`)
to which its functions are bound (:func:`bind_kernel`), so that the engine can find them and
the cache can fingerprint them.

The cache
---------
numba's own cache (``cache=True``) checks only the source file of the function it compiles: a
constant read from another module (``STROKE_BOUND`` of :mod:`semiactive.models.vehicles` in the
batch
engine) or a kernel inlined from another module can change without the cached machine code
noticing. :func:`njit_cached` and :func:`compile_cached` replace it by a cache whose key is a
:func:`fingerprint` of the dispatcher (its options: ``fastmath``, ``error_model``, ...) and of
the function: its byte code and constants, the value of every global it reads (numbers,
arrays, enum members, named tuples, numba types, attributes of this package's modules) and,
recursively, the fingerprints of the functions it calls or inlines (overloads and the kernels
bound to the types it is specialised on included), with numba's version. So

* a changed constant, option or kernel is always seen, wherever it is defined;
* an edit recompiles only the functions that reach what was edited (a comment in ``cli.py``
  recompiles nothing; a docstring is not part of a fingerprint);
* the same sources recompile nothing whenever they were written: reinstalled in place, or moved
  with their ``__pycache__`` (no file times, no line numbers in the key or the file names;
  with ``NUMBA_CACHE_DIR`` or numba's user-wide folder the cache folder is named after the
  source folder's path, so a package moved elsewhere starts a new one).

The files are numba's (an index per function, one data file per signature) in numba's cache
directory (``NUMBA_CACHE_DIR`` as numba read it, else the package's ``__pycache__``, else a
user-wide one), named ``<module>.<function>-sa.pyXY.nbi`` and ``...-sa.pyXY.<key digest>.nbc``.
A data file carries the checksum of its payload, its fingerprint and its key, all checked
before it is used, so a damaged file, or two processes writing the same function's cache at
once, cannot make a process load the wrong code. A cache that cannot be read or written is a
:class:`~semiactive.core.errors.CacheWarning` and the function is compiled in memory; code compiled
after a global it reads was changed while the program ran is not saved. Data files the index
no longer lists are removed when it is written (once :data:`ORPHAN_SECONDS` old: another
process may be writing its index), and a cache file not used for :data:`CACHE_KEEP_DAYS` days
(or beyond the newest :data:`CACHE_KEEP_FILES` indices) is removed the first time a process
writes the directory, so old files do not pile up.
"""

from __future__ import annotations

import collections
import functools
import glob
import hashlib
import os
import pickle
import sys
import time
import types as pytypes
import warnings
from enum import Enum

import llvmlite.ir as llvm_ir
import numpy as np
from numba import __version__ as numba_version
from numba import njit, types
from numba.core import cgutils
from numba.core.caching import CompileResultCacheImpl, FunctionCache, IndexDataCacheFile
from numba.core.dispatcher import Dispatcher
from numba.core.types import Type as NumbaType
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from semiactive.core.errors import CacheWarning

__all__ = [
    "CACHE_KEEP_DAYS",
    "CACHE_KEEP_FILES",
    "ORPHAN_SECONDS",
    "FASTMATH",
    "bind_kernel",
    "bound_kernels",
    "cache_stats",
    "cacheable",
    "compile_cached",
    "fingerprint",
    "kernel_type",
    "njit_cached",
    "overloads_of",
    "stack_like",
]

FASTMATH = {"reassoc", "contract", "arcp", "nsz"}
"""LLVM fast-math flags of the engine: reassociation and fused multiply-add shorten the
Runge-Kutta stages' dependency chains (about 25 % faster). ``nnan``/``ninf`` are *not* among
them, so NaN and infinity keep their IEEE semantics and the engine's finiteness checks hold."""

CACHE_KEEP_DAYS = 30
"""A cache file of this package's not used for this many days is removed."""
CACHE_KEEP_FILES = 400
"""At most this many cache indices are kept per directory (the least recently used go first)."""


@intrinsic
def stack_like(typingctx, shape):
    """A ``float64[::1]`` on the caller's stack with one element per item of the tuple ``shape``.

    ``stack_like((0.0, 0.0, 0.0))`` is an uninitialised array of length 3. The length comes from
    the tuple's *type*, so it is a compile-time constant and every loop over the array can be
    unrolled. The array lives until the calling function returns; it must not be returned or
    stored (it has no memory-info block, so numba does not reference-count it).
    """
    if not isinstance(shape, types.BaseTuple):
        return None
    size = len(shape)
    arrty = types.Array(types.float64, 1, "C")

    def codegen(context, builder, sig, args):
        f64 = context.get_value_type(types.float64)
        intp = context.get_value_type(types.intp)
        buf = cgutils.alloca_once(builder, llvm_ir.ArrayType(f64, max(size, 1)))
        ary = make_array(arrty)(context, builder)
        populate_array(
            ary,
            data=builder.bitcast(buf, f64.as_pointer()),
            shape=[llvm_ir.Constant(intp, size)],
            strides=[llvm_ir.Constant(intp, 8)],
            itemsize=llvm_ir.Constant(intp, 8),
            meminfo=None,
        )
        return ary._getvalue()

    return arrty(shape), codegen


# -- kernel types -------------------------------------------------------------------------------
_TYPES: dict[tuple, type] = {}
_BOUND: dict[type, tuple] = {}


def kernel_type(name: str, fields: tuple[str, ...], module: str) -> type:
    """A named-tuple type ``name`` that identifies a kernel to the engine, defined in ``module``.

    Call it at module level: the class is bound in ``module`` under ``name``, so that numba's
    cache index can pickle it by reference. A module imported again gets the same class.
    """
    mod = sys.modules[module]
    key = (module, name, tuple(fields))
    cls = _TYPES.get(key)
    if cls is None:
        cls = _TYPES[key] = collections.namedtuple(name, fields, module=module)
    setattr(mod, name, cls)
    return cls


def bind_kernel(cls: type, *functions) -> None:
    """Bind the compiled ``functions`` a kernel type stands for (a damper's force and update, a
    controller's kernel): an engine specialised on ``cls`` inlines them, so they are part of
    its :func:`fingerprint`."""
    _BOUND[cls] = tuple(functions)


def bound_kernels(cls: type) -> tuple:
    """The functions bound to ``cls`` by :func:`bind_kernel` (``()`` if none)."""
    return _BOUND.get(cls, ())


def cacheable(cls: type) -> bool:
    """Whether an engine specialised on the kernel type ``cls`` can be cached on disk: its
    module is a file another process can import (not ``__main__`` or a notebook)."""
    mod = cls.__module__
    return mod != "__main__" and getattr(sys.modules.get(mod), "__file__", None) is not None


# -- fingerprints -------------------------------------------------------------------------------
_LIBRARIES = frozenset({"numpy", "numba", "llvmlite", "math", "cmath", "builtins", "operator",
                        "scipy", "functools", "collections", "typing"})  # fmt: skip
"""Top-level modules whose functions are fingerprinted by name only (numba compiles its own
implementation of what a kernel calls from them)."""


def fingerprint(*objects) -> str:
    """sha256 (hex) of what compiled code made from ``objects`` depends on.

    ``objects`` are Python functions, numba dispatchers (their options included), or kernel
    types (:func:`kernel_type`, standing for their :func:`bind_kernel` functions). A function's
    fingerprint covers its byte code and constants (not its docstring or line numbers), its
    defaults and closure, the value of every global name it reads (numbers, strings, tuples and
    named tuples, arrays, enum members, numba types, attributes of this package's modules) and,
    recursively, every function it calls or inlines that is not a library's (numba
    dispatchers, intrinsics, the implementations numba has for an overloaded stub).
    Memoised on the objects (and the functions bound to the types among them).
    """
    return _fingerprint(*_with_bound(objects))


def _with_bound(objects: tuple) -> tuple:
    """``objects`` and the functions bound to the kernel types among them (the memo's key)."""
    return (*objects, *(fn for obj in objects for fn in _BOUND.get(obj, ())))


@functools.lru_cache(maxsize=4096)
def _fingerprint(*objects) -> str:
    h = hashlib.sha256()
    seen: set = set()
    for obj in objects:
        _feed_value("", obj, h, seen, frozenset())
    return h.hexdigest()


fingerprint.cache_clear = _fingerprint.cache_clear  # type: ignore[attr-defined]


def overloads_of(fn) -> list:
    """The implementations ``numba.extending.overload`` registered for the stub ``fn`` (numba's
    typing registry holds them)."""
    from numba.core.typing.templates import builtin_registry

    impls: list = []
    for key, typ in builtin_registry.globals:
        if key is fn:
            for template in getattr(typ, "templates", ()):
                impl = getattr(template, "_overload_func", None)
                if impl is not None and impl not in impls:
                    impls.append(impl)
    return impls


def _feed_function(fn, h, seen: set) -> None:
    h.update(f"def {fn.__module__}.{fn.__qualname__}".encode())
    if id(fn) in seen:  # a recursion: the name is enough
        return
    seen.add(id(fn))
    names: set[str] = set()
    _feed_code(fn.__code__, h, names, doc=fn.__doc__)
    _feed_value("<defaults>", fn.__defaults__, h, seen, frozenset())
    glob_ns = fn.__globals__
    for name in sorted(names):
        if name in glob_ns:
            _feed_value(name, glob_ns[name], h, seen, names)
    for name, cell in zip(fn.__code__.co_freevars, fn.__closure__ or (), strict=True):
        try:
            value = cell.cell_contents
        except ValueError:  # an empty cell
            continue
        _feed_value(name, value, h, seen, names)
    for impl in overloads_of(fn):
        _feed_function(impl, h, seen)


def _feed_code(co: pytypes.CodeType, h, names: set[str], doc=None) -> None:
    h.update(co.co_code)
    h.update(getattr(co, "co_exceptiontable", b""))
    shape = (co.co_argcount, co.co_posonlyargcount, co.co_kwonlyargcount, co.co_flags,
             co.co_names, co.co_varnames, co.co_freevars, co.co_cellvars)  # fmt: skip
    h.update(repr(shape).encode())
    for i, const in enumerate(co.co_consts):
        if isinstance(const, pytypes.CodeType):
            _feed_code(const, h, names)
        elif not (i == 0 and doc is not None and const is doc):
            h.update(_const_repr(const).encode())
    names.update(co.co_names)


def _const_repr(value) -> str:
    if isinstance(value, frozenset | set):
        return "{" + ",".join(sorted(_const_repr(v) for v in value)) + "}"
    if isinstance(value, tuple | list):
        return "(" + ",".join(_const_repr(v) for v in value) + ")"
    return repr(value)


def _ours(module: str | None) -> bool:
    return module is not None and module.partition(".")[0] not in _LIBRARIES


_SCALARS = (bool, int, float, complex, str, bytes, np.generic)


def _feed_value(name: str, value, h, seen: set, names) -> None:
    h.update(f"|{name}:".encode())
    if isinstance(value, Enum):  # its class, name and value
        h.update(f"{type(value).__module__}.{type(value).__qualname__}.{value.name}=".encode())
        _feed_value("", value.value, h, seen, frozenset())
    elif value is None or isinstance(value, _SCALARS):
        h.update(repr(value).encode())
    elif isinstance(value, NumbaType):  # e.g. types.float64 as a global
        h.update(f"numba.{value}".encode())
    elif isinstance(value, np.ndarray):
        h.update(f"{value.dtype.str}{value.shape}".encode())
        h.update(hashlib.sha256(np.ascontiguousarray(value).tobytes()).digest())
    elif isinstance(value, tuple | list | frozenset | set):
        if type(value) not in (tuple, list, frozenset, set):  # a named tuple: its type too
            _feed_value("", type(value), h, seen, frozenset())
        if isinstance(value, frozenset | set):
            value = sorted(value, key=_const_repr)
        for item in value:
            _feed_value("", item, h, seen, frozenset())
    elif isinstance(value, pytypes.ModuleType):
        h.update(value.__name__.encode())
        if _ours(value.__name__):  # the attributes it may read: module.NAME (no lazy imports)
            for attr in sorted(names):
                if attr in vars(value) and (id(value), attr) not in seen:  # modules import
                    seen.add((id(value), attr))  # each other: each attribute once
                    _feed_value(f"{value.__name__}.{attr}", vars(value)[attr], h, seen, names)
    elif isinstance(value, type):
        h.update(f"{value.__module__}.{value.__qualname__}".encode())
        if issubclass(value, Enum):
            h.update(repr([(m.name, m.value) for m in value]).encode())
        if issubclass(value, tuple) and hasattr(value, "_fields"):
            h.update(repr(value._fields).encode())
        for fn in _BOUND.get(value, ()):
            _feed_value("", fn, h, seen, frozenset())
    elif isinstance(value, Dispatcher):
        h.update(repr(sorted((k, _const_repr(v)) for k, v in value.targetoptions.items()))
                 .encode())  # fmt: skip
        _feed_function(value.py_func, h, seen)
    elif isinstance(value, pytypes.FunctionType):
        if _ours(value.__module__):
            _feed_function(value, h, seen)
        else:
            h.update(f"{value.__module__}.{value.__qualname__}".encode())
    elif isinstance(getattr(value, "__wrapped__", None), pytypes.FunctionType):  # an intrinsic
        _feed_function(value.__wrapped__, h, seen)
    else:  # an object numba cannot freeze as a constant (a registry dict the typing of an
        # overload reads, whose entries are bound to the types): its type is what matters
        h.update(f"{type(value).__module__}.{type(value).__qualname__}".encode())


# -- the cache ----------------------------------------------------------------------------------
_UNPICKLING_ERRORS = (pickle.UnpicklingError, EOFError, AttributeError, ImportError,
                      IndexError, KeyError, TypeError, ValueError, MemoryError, OverflowError,
                      RecursionError)  # fmt: skip
"""What unpickling a damaged index may raise (the ``pickle`` documentation names the first five;
a truncated tuple or a wrong type adds three more; a damaged length or nesting the last three,
as fuzzing the files showed). A data file is checked by its checksum before it is unpickled."""
ORPHAN_SECONDS = 3600
"""A data file no index lists is removed only once it is this old [s]: another process may
have written it and not yet its index."""
_CACHED: list[Dispatcher] = []
_WARNED: set[str] = set()
_PRUNED: set[str] = set()


class _Unreadable(Exception):
    """A cache file exists but cannot be read or decoded."""


def _warn(message: str, once: str | None = None) -> None:
    """A :class:`CacheWarning`, once per process per message (or per ``once`` key)."""
    key = message if once is None else once
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(message, CacheWarning, stacklevel=3)


class _Impl(CompileResultCacheImpl):
    """numba's compile-result cache, with file names that carry no line number."""

    def get_filename_base(self, fullname: str, abiflags: str) -> str:
        fixed = fullname.replace("<", "").replace(">", "")
        return f"{fixed}-sa.py{sys.version_info[0]}{sys.version_info[1]}{abiflags}"


class _IndexFile(IndexDataCacheFile):
    """numba's index and data files with a content stamp (computed on first use), data files
    named by their key, carrying their stamp, key and the checksum of their payload (all
    checked before the payload is unpickled), and pruning.

    ``stamp()`` is the stamp (memoised fingerprints), ``fresh()`` the same computed anew: a
    global changed while the program ran makes them differ, and nothing is then saved."""

    def __init__(self, cache_path: str, filename_base: str, stamp, fresh, package: bool) -> None:
        self._stamp_of, self._fresh = stamp, fresh
        super().__init__(cache_path, filename_base, None)
        self._base = filename_base
        self._package = package

    @property
    def _source_stamp(self):
        if self._stamp is None:
            self._stamp = self._stamp_of()
        return self._stamp

    @_source_stamp.setter
    def _source_stamp(self, value) -> None:
        self._stamp = value

    def _data_name_of(self, key) -> str:
        return f"{self._base}.{hashlib.sha256(repr(key).encode()).hexdigest()[:16]}.nbc"

    def _load_index(self) -> dict:
        try:
            with open(self._index_path, "rb") as f:
                version = pickle.load(f)
                data = f.read()
        except FileNotFoundError:
            return {}
        except OSError as e:
            raise _Unreadable(f"{self._index_path}: {e}") from None
        except _UNPICKLING_ERRORS as e:
            raise _Unreadable(f"{self._index_path}: {type(e).__name__}: {e}") from None
        if version != self._version:
            return {}
        try:
            stamp, overloads = pickle.loads(data)
        except _UNPICKLING_ERRORS as e:
            raise _Unreadable(f"{self._index_path}: {type(e).__name__}: {e}") from None
        return overloads if stamp == self._source_stamp and isinstance(overloads, dict) else {}

    def load(self, key):
        name = self._load_index().get(key)
        if name is None:
            return None
        path = self._data_path(name)
        try:
            with open(path, "rb") as f:
                raw = f.read()
        except FileNotFoundError:  # removed by another process since the index was read
            return None
        except OSError as e:
            raise _Unreadable(f"{path}: {e}") from None
        head, _, payload = raw.partition(b"\n")
        if head != hashlib.sha256(payload).hexdigest().encode():
            raise _Unreadable(f"{path}: damaged (its checksum does not match)")
        try:
            stamp, stored_key, data = pickle.loads(payload)
        except _UNPICKLING_ERRORS as e:
            raise _Unreadable(f"{path}: {type(e).__name__}: {e}") from None
        if stamp != self._source_stamp or stored_key != key:  # written by another version
            return None
        try:
            os.utime(self._index_path)  # used now (for pruning)
        except OSError:
            pass
        return data

    def _save_data(self, name: str, data) -> None:
        payload = self._dump(data)
        with self._open_for_write(self._data_path(name)) as f:
            f.write(hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload)

    def save(self, key, data) -> None:
        if self._fresh() != self._source_stamp:
            _warn(f"a global that {self._base} reads changed while the program ran: the code "
                  "compiled now is not cached")  # fmt: skip
            return
        name = self._data_name_of(key)
        self._save_data(name, (self._source_stamp, key, data))
        try:
            overloads = self._load_index()
        except _Unreadable:
            overloads = {}
        overloads[key] = name
        self._save_index(overloads)
        keep = set(overloads.values())
        for path in glob.glob(os.path.join(glob.escape(self._cache_path),
                                           glob.escape(self._base) + ".*.nbc")):  # fmt: skip
            if os.path.basename(path) not in keep and _older_than(path, ORPHAN_SECONDS):
                _remove(path)
        _prune_directory(self._cache_path, legacy=self._package)


def _older_than(path: str, seconds: float) -> bool:
    try:
        return time.time() - os.stat(path).st_mtime > seconds
    except OSError:
        return False


def _remove(path: str) -> None:
    try:
        os.remove(path)
    except FileNotFoundError:
        pass
    except OSError as e:
        _warn(f"could not remove the stale cache file {path}: {e}")


def _prune_directory(path: str, legacy: bool) -> None:
    """Once per process and directory: remove the cache files of this module's naming not used
    for :data:`CACHE_KEEP_DAYS` days or beyond the newest :data:`CACHE_KEEP_FILES` indices, the
    data files of no index, temporary files left by a killed writer, and (``legacy``: the
    directory is this package's) numba's own cache files, made by earlier versions."""
    if path in _PRUNED:
        return
    _PRUNED.add(path)
    try:
        entries = list(os.scandir(path))
    except OSError:
        return
    now = time.time()
    indices: list[tuple[float, str]] = []
    files: list[tuple[str, str, float]] = []
    for e in entries:
        try:
            mtime = e.stat().st_mtime
        except OSError:
            continue
        name = e.name
        if ".tmp." in name and (".nbi" in name or ".nbc" in name):
            if now - mtime > ORPHAN_SECONDS:
                _remove(e.path)
        elif name.endswith(".nbi") and "-sa.py" in name:
            indices.append((mtime, name[: -len(".nbi")]))
        elif name.endswith(".nbc") and "-sa.py" in name:
            files.append((e.path, name.rsplit(".", 2)[0], mtime))
        elif legacy and name.endswith((".nbi", ".nbc")):  # numba's naming: earlier versions
            _remove(e.path)
    indices.sort(reverse=True)
    keep = {base for i, (mtime, base) in enumerate(indices)
            if i < CACHE_KEEP_FILES and now - mtime < CACHE_KEEP_DAYS * 86400}  # fmt: skip
    for _, base in indices:
        if base not in keep:
            _remove(os.path.join(path, base + ".nbi"))
    indexed = {base for _, base in indices}
    for file, base, mtime in files:  # a stale index's, or no index's once it is old enough
        if base not in keep and (base in indexed or now - mtime > ORPHAN_SECONDS):
            _remove(file)


class _ContentCache(FunctionCache):
    """numba's per-function cache keyed on the :func:`fingerprint` of the dispatcher (its
    function and its target options) and of ``deps``, and numba's version (see the module
    docstring). Set up on first use, when the whole module is defined: the cache folder is
    numba's setting then (``NUMBA_CACHE_DIR`` is read by numba when it is imported, or by
    ``numba.config.reload_config()``, as the sweep's workers call it)."""

    def __init__(self, dispatcher: Dispatcher, deps: tuple) -> None:
        self._name = repr(dispatcher.py_func)
        self._py_func = dispatcher.py_func
        self._objects = (dispatcher, *deps)
        self._impl = None
        self._cache_file = None
        self._enabled = True

    def _stamp(self, fresh: bool = False) -> tuple[str, str]:
        objects = _with_bound(self._objects)
        return (_fingerprint.__wrapped__ if fresh else _fingerprint)(*objects), numba_version

    def _ready(self) -> bool:
        if self._enabled and self._impl is None:
            try:
                self._impl = _Impl(self._py_func)
            except RuntimeError as e:  # numba: "cannot cache function ...: no locator available"
                _warn(f"compiled code is not cached on disk ({e}); set NUMBA_CACHE_DIR to a "
                      "writable directory to keep it between runs", once="no-locator")  # fmt: skip
                self._enabled = False
                return False
            self._cache_path = self._impl.locator.get_cache_path()
            package = self._py_func.__module__.partition(".")[0] == __name__.partition(".")[0]
            self._cache_file = _IndexFile(self._cache_path, self._impl.filename_base,
                                          self._stamp, lambda: self._stamp(fresh=True),
                                          package)  # fmt: skip
        return self._enabled

    @property
    def cache_path(self):
        return self._cache_path if self._ready() else None

    def flush(self) -> None:
        if self._ready():
            self._cache_file.flush()

    def load_overload(self, sig, target_context):
        if not self._ready():
            return None
        target_context.refresh()
        try:
            return self._load_overload(sig, target_context)
        except _Unreadable as e:
            _warn(f"a compiled-code cache file cannot be read ({e}); compiling instead")
            return None

    def save_overload(self, sig, data) -> None:
        if not self._ready():
            return
        try:
            self._save_overload(sig, data)
        except (OSError, pickle.PicklingError) as e:
            _warn(f"compiled code cannot be cached in {self._cache_path} ({e}); it is compiled "
                  "again in the next process")  # fmt: skip


def _attach(dispatcher: Dispatcher, deps: tuple) -> Dispatcher:
    dispatcher._cache = _ContentCache(dispatcher, tuple(deps))  # type: ignore[attr-defined] # numba's hook
    _CACHED.append(dispatcher)
    return dispatcher


def njit_cached(*, deps: tuple = (), **options):
    """``numba.njit(**options)`` with the on-disk cache of this module (keyed on the
    :func:`fingerprint` of the function and of ``deps``).

    Examples
    --------
    >>> @njit_cached()
    ... def twice(x):
    ...     return 2.0 * x
    >>> twice(1.5)
    3.0
    """

    def decorate(fn):
        return _attach(njit(**options)(fn), deps)

    return decorate


def compile_cached(fn, sig, *, deps: tuple = (), cache: bool = True, **options) -> Dispatcher:
    """``fn`` compiled now for the one signature ``sig`` (``numba.njit(sig, **options)``), from
    the on-disk cache when it holds it (``cache=False``: in memory only)."""
    dispatcher = njit(**options)(fn)
    if cache:
        _attach(dispatcher, deps)
    dispatcher.compile(sig)
    dispatcher.disable_compile()
    return dispatcher


def cache_stats() -> dict[str, tuple[int, int]]:
    """``{function: (loaded from the cache, compiled)}`` over this process's cached functions
    (signatures summed), for the functions used so far."""
    out: dict[str, tuple[int, int]] = {}
    for d in _CACHED:
        hits, misses = sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values())
        if hits or misses:
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
            h0, m0 = out.get(name, (0, 0))
            out[name] = (h0 + hits, m0 + misses)
    return out
