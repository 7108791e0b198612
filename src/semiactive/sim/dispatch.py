"""Compile dispatch of the engine's loop: :func:`~semiactive.sim.loop.run_chunk` specialised once
per combination of vehicle size, damper models and controller kernel, each with its own on-disk
cache index (:func:`semiactive.core.jit.compile_cached`)."""

from __future__ import annotations

import hashlib
import types

import numpy as np
from numba import typeof

from semiactive.core.jit import FASTMATH, bound_kernels, compile_cached, njit_cached
from semiactive.sim.loop import ChunkArgs, run_chunk

__all__ = ["compiled_chunk", "seed_noise"]

_COMPILED: dict = {}


@njit_cached()
def seed_noise(seed):
    """Seed the compiled code's random generator (the sensor noise of the next run)."""
    np.random.seed(seed)  # noqa: NPY002 (numba's generator, the one compiled code draws from)


def compiled_chunk(args: ChunkArgs, cache: bool):
    """:func:`~semiactive.sim.loop.run_chunk` compiled for the types of ``args`` (the sizes,
    damper models and controller kernel are in them), or loaded from the on-disk cache, once per
    process.

    Every other argument has a fixed type, so the sizes (``args.dims``), the damper parameters'
    types (``args.dampers``) and the controller's token type (``args.ctrl``) are the key; the
    cache is keyed on the content of the loop and of the kernels bound to those types
    (:func:`semiactive.core.jit.fingerprint`)."""
    sizes = tuple(len(d) for d in args.dims)
    kinds = (*(type(p) for p in args.dampers), type(args.ctrl))
    key = (sizes, kinds, tuple(bound_kernels(t) for t in kinds), cache)
    if key not in _COMPILED:
        # each combination gets its own copy of the function, hence its own cache index: an
        # index naming a kernel type that another process cannot import never gets in the way
        names = repr((sizes, tuple(f"{t.__module__}.{t.__qualname__}" for t in kinds)))
        name = "_run_chunk_" + hashlib.sha1(names.encode()).hexdigest()[:16]
        fn = types.FunctionType(run_chunk.__code__, run_chunk.__globals__, name)
        fn.__qualname__ = name
        sig = typeof(0)(*(typeof(a) for a in args))  # returns int64 (rows recorded)
        _COMPILED[key] = compile_cached(fn, sig, deps=kinds, cache=cache, error_model="numpy",
                                        fastmath=FASTMATH)  # fmt: skip
    return _COMPILED[key]
