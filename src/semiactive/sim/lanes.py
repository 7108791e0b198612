"""What the two batch engines share: the lanes, a ``z`` decay that vectorises, and J1-J6 from
the lanes' segment sums.

Both batch engines (:mod:`semiactive.sim.batch` for the quarter car,
:mod:`semiactive.sim.vehicle_batch` for the half and the full car) integrate :data:`LANES` runs
side by side: every per-run quantity is a row of ``LANES`` numbers in one work vector, so that
LLVM turns each loop over the lanes into SIMD instructions. ``exp`` has no SIMD form in numba,
so the damper state's decay ``exp(-a0 |x'| dt / 2)`` (the exact half step of (3)) uses its
Taylor polynomial of degree 15 wherever every lane's exponent is at most :data:`EXP_POLY_MAX`
(error below 1e-18) and ``math.exp`` otherwise (:func:`decay_rows`).

The index channels are those of the engine's loop (:data:`~semiactive.sim.loop.ACC`: ``d^2``,
the body's, the strokes', the wheels', the body acceleration's and the voltages' squares, the
step count, the largest ``|f| / weight``), summed per lane over each segment between two window
boundaries and kept at each boundary step; :func:`lane_indices` turns them into J1-J6 as the
engine's :func:`~semiactive.sim.results.window_indices` does (trapezoid norms, RMS values).
"""

from __future__ import annotations

import math
from typing import Literal, TypedDict

from numba import njit

from semiactive.core.jit import FASTMATH
from semiactive.sim.loop import ACC, TRAPEZOID

__all__ = [
    "EXP_POLY_MAX",
    "KERNEL_OPTIONS",
    "LANES",
    "LANE_CHANNELS",
    "N_CHANNELS",
    "KernelOptions",
    "close_segment",
    "decay_rows",
    "exp_neg",
    "keep_boundary",
    "lane_indices",
]


class KernelOptions(TypedDict):
    """The numba options of the batch engines' kernels (typed, so that ``**KERNEL_OPTIONS``
    matches ``njit``)."""

    fastmath: set[str]
    error_model: Literal["numpy"]


KERNEL_OPTIONS: KernelOptions = {"fastmath": FASTMATH, "error_model": "numpy"}

LANES = 32
"""Runs integrated side by side in one block (the SIMD loop's length; 16 is 20 % slower)."""
EXP_POLY_MAX = 0.5
"""Largest exponent ``a0 |x'| dt / 2`` of the ``z`` half step evaluated by the polynomial
(about 2.5 m/s of stroke velocity at dt = 1e-4 s with the identified ``a0``)."""
N_CHANNELS = ACC.size
"""Index channels per segment and lane (:data:`~semiactive.sim.loop.ACC`)."""
_COUNT, _FMAX = ACC.offset("count"), ACC.offset("force_ratio_max")
_D2, _BODY2, _STROKE2, _WHEEL2 = (ACC.offset(k) for k in ("d2", "body2", "stroke2", "wheel2"))
_ACC2, _V2 = ACC.offset("acc2"), ACC.offset("v2")
LANE_CHANNELS = (_BODY2, _STROKE2, _WHEEL2, _ACC2, _V2, _FMAX)
"""The segment channel of each of the six per-lane index channels (the body's, the strokes',
the wheels', the body acceleration's and the voltages' squares, the largest ``|f| / weight``),
which a block keeps as six rows of lanes: their sums over the current segment and their values
at this step."""


@njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def exp_neg(x):
    """``exp(-x)`` for ``0 <= x <=`` :data:`EXP_POLY_MAX`: Taylor to degree 15 by Horner
    (truncation below 0.5^16/16! = 7e-19), written out so that the lane loop vectorises."""
    y = -x
    p = 1.0 + y * (1.0 / 15.0)
    p = 1.0 + y * (1.0 / 14.0) * p
    p = 1.0 + y * (1.0 / 13.0) * p
    p = 1.0 + y * (1.0 / 12.0) * p
    p = 1.0 + y * (1.0 / 11.0) * p
    p = 1.0 + y * (1.0 / 10.0) * p
    p = 1.0 + y * (1.0 / 9.0) * p
    p = 1.0 + y * (1.0 / 8.0) * p
    p = 1.0 + y * (1.0 / 7.0) * p
    p = 1.0 + y * (1.0 / 6.0) * p
    p = 1.0 + y * (1.0 / 5.0) * p
    p = 1.0 + y * (1.0 / 4.0) * p
    p = 1.0 + y * (1.0 / 3.0) * p
    p = 1.0 + y * (1.0 / 2.0) * p
    return 1.0 + y * p


@njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def decay_rows(w, arg, dec, size):
    """``w[dec + i] = exp(-w[arg + i])`` for ``i < size`` (whole rows of lanes): the polynomial
    if no exponent is beyond its range (a test that vectorises, where a running maximum would
    not: without ``nnan`` a ``max`` cannot be reordered; a NaN exponent, a failed lane's, passes
    it, so that it does not change the other lanes' last bits), else ``math.exp``."""
    small = True
    for i in range(size):
        x = w[arg + i]
        small &= (x <= EXP_POLY_MAX) | (x != x)
    if small:
        for i in range(size):
            w[dec + i] = exp_neg(w[arg + i])
    else:
        for i in range(size):
            w[dec + i] = math.exp(-w[arg + i])


@njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def close_segment(seg, cur, d2, count, w, sums):
    """Store segment ``cur``'s sums: the road's ``d2`` and step ``count`` (the same in every
    lane) and the per-lane channels, whose six rows of sums start at ``w[sums]``."""
    for j in range(LANES):
        seg[cur, _D2, j] = d2
        seg[cur, _COUNT, j] = count
        for c in range(6):
            seg[cur, LANE_CHANNELS[c], j] = w[sums + c * LANES + j]


@njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def keep_boundary(pt, b, d2, w, values):
    """Keep boundary step ``b``'s channels: the road's ``d2``, a count of 1 and the per-lane
    channels' values at this step, six rows starting at ``w[values]``."""
    for j in range(LANES):
        pt[b, _D2, j], pt[b, _COUNT, j] = d2, 1.0
        for c in range(6):
            pt[b, LANE_CHANNELS[c], j] = w[values + c * LANES + j]


@njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def lane_indices(seg, pt, wi, runs, dt, out):
    """J1-J6 of the first ``runs`` lanes in every window: ``seg[s, c, j]`` = channel ``c`` of
    lane ``j`` summed over segment ``s`` (its largest value for the last channel), ``pt[b, c,
    j]`` its value at boundary step ``b``, ``wi[w] = (b0, b1)`` window ``w``'s first and last
    boundary; ``out[j, w] = J1..J6``. A window's sums are its segments' plus its last step's; its
    trapezoid norms subtract half of its two end steps."""
    tot = seg[0, :, 0].copy()
    for j in range(runs):
        for iw in range(wi.shape[0]):
            i0, i1 = wi[iw, 0], wi[iw, 1]
            for c in range(N_CHANNELS):
                tot[c] = pt[i1, c, j]
            for sgi in range(i0, i1):
                for c in range(N_CHANNELS - 1):
                    tot[c] += seg[sgi, c, j]
                tot[_FMAX] = max(tot[_FMAX], seg[sgi, _FMAX, j])
            for c in range(TRAPEZOID):  # trapezoid: the two end steps count half
                tot[c] -= 0.5 * (pt[i0, c, j] + pt[i1, c, j])
            nd = math.sqrt(tot[_D2] * dt)
            out[j, iw, 0] = math.sqrt(tot[_BODY2] * dt) / nd
            out[j, iw, 1] = math.sqrt(tot[_STROKE2] * dt) / nd
            out[j, iw, 2] = math.sqrt(tot[_WHEEL2] * dt) / nd
            out[j, iw, 3] = math.sqrt(tot[_ACC2] / tot[_COUNT])
            out[j, iw, 4] = tot[_FMAX]
            out[j, iw, 5] = math.sqrt(tot[_V2] / tot[_COUNT])
