"""numba helpers shared by the compiled kernels: fast-math flags, stack arrays, kernel types.

The simulation engine keeps its per-step working vectors (the state, the Runge-Kutta stages,
the damper states) in *stack* arrays whose length is fixed when the engine is compiled. LLVM
then keeps them in registers, which the heap arrays of ``np.empty`` do not allow: for the quarter
car that is the difference between 90 and 145 ns per step.

Damper and controller kernels are inlined into the engine, which numba compiles once per
combination of their *types* and caches on disk (one cache index per combination). Each kernel
is therefore known by a named-tuple type (:func:`kernel_type`) whose name carries a fingerprint
of the source it comes from, so a changed kernel compiles a fresh engine instead of reusing a
stale cached one (numba itself only watches the engine's own file). Nothing here knows about
vehicles, dampers or controllers.
"""

from __future__ import annotations

import collections
import functools
import hashlib
import sys
from pathlib import Path

import llvmlite.ir as llvm_ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = ["FASTMATH", "stack_like", "kernel_type", "cacheable"]

FASTMATH = {"reassoc", "contract", "arcp", "nsz"}
"""LLVM fast-math flags of the engine: reassociation and fused multiply-add shorten the
Runge-Kutta stages' dependency chains (about 25 % faster). ``nnan``/``ninf`` are *not* among
them, so NaN and infinity keep their IEEE semantics and the engine's finiteness checks hold."""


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


# -- fingerprinted kernel types -----------------------------------------------------------------
@functools.cache
def _package_digest() -> bytes:
    """sha1 of every source file of the semiactive package (kernels call across modules)."""
    h = hashlib.sha1()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.read_bytes())
    return h.digest()


def kernel_type(name: str, fields: tuple[str, ...], module: str) -> type:
    """A named-tuple type that identifies a kernel to the engine, defined in ``module``.

    Its class name is ``name`` plus a fingerprint of the semiactive package's sources and of
    ``module``'s file, so an engine compiled for an earlier version of the kernel is never
    loaded from numba's cache. Call it at module level (the class is bound in ``module`` so
    that numba's cache index can pickle it by reference).
    """
    mod = sys.modules[module]
    h = hashlib.sha1(_package_digest())
    source = getattr(mod, "__file__", None)
    if source:
        h.update(Path(source).read_bytes())
    key = (module, f"{name}_{h.hexdigest()[:10]}", tuple(fields))
    cls = _TYPES.get(key)
    if cls is None:  # a module imported again with the same source keeps its kernel's type
        cls = _TYPES[key] = collections.namedtuple(key[1], fields, module=module)
    setattr(mod, cls.__name__, cls)
    return cls


_TYPES: dict[tuple, type] = {}


def cacheable(cls: type) -> bool:
    """Whether an engine specialised on the kernel type ``cls`` can be cached on disk: its
    module is a file another process can import (not ``__main__`` or a notebook)."""
    mod = cls.__module__
    return mod != "__main__" and getattr(sys.modules.get(mod), "__file__", None) is not None
