"""The compiled kernels of the random roads (:mod:`.random`): the Ornstein-Uhlenbeck filter and
the uniform-grid interpolation, compiled on first use (:func:`road_kernels`)."""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np


def _ou_filter(e: np.ndarray, phi: float, sigma: float, z_prev: float, out: np.ndarray) -> None:
    """``out[i] = sigma e[i] + phi out[i-1]``, starting from ``z_prev``: the exact
    Ornstein-Uhlenbeck transition, the same arithmetic as ``scipy.signal.lfilter([sigma],
    [1, -phi], e, zi=[phi z_prev])`` (bit for bit; the twin in ``tests/naive.py`` uses it)."""
    for i in range(e.shape[0]):
        z_prev = sigma * e[i] + phi * z_prev
        out[i] = z_prev


def _interp_uniform(z: np.ndarray, lo: int, t: np.ndarray, t_start: float,
                    dt_road: float) -> np.ndarray:  # fmt: skip
    """Linear interpolation of the grid values ``z[i] = zr(t_start + (lo + i) dt_road)`` at the
    times ``t`` (0 for ``t <= t_start``).

    Same as ``np.interp(s, lo + arange(len(z)), z, left=0)`` at the grid positions
    ``s = (t - t_start) / dt_road``, without the search (the grid is uniform).
    """
    out = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        si = (t[i] - t_start) / dt_road
        if si > 0.0:
            k = int(si)  # = floor(si) for si > 0
            frac = si - k
            out[i] = (1.0 - frac) * z[k - lo] + frac * z[k - lo + 1]
        else:
            out[i] = 0.0
    return out


@functools.cache
def road_kernels() -> SimpleNamespace:
    """The compiled road kernels, compiled (or loaded from numba's cache) on first use, so that
    importing this module (e.g. to check a road name) does not import numba."""
    from semiactive.core.jit import njit_cached

    return SimpleNamespace(ou_filter=njit_cached()(_ou_filter),
                           interp_uniform=njit_cached()(_interp_uniform))  # fmt: skip
