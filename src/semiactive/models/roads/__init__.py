"""Road profiles for the cars, equations (27)-(29) of the paper.

A road gives the vertical road displacement under the tyre, ``d(t)`` [m], as a function of time
``t`` [s] at the constant forward speed of the car. Every road here implements one small
interface:

* ``profile(t) -> d``: vectorised ``d(t)`` [m] for any array of finite times [s] (non-uniform,
  any length, any order);
* ``to_config() -> dict``: a JSON-serialisable dict with the key ``"road"`` (the name) and every
  parameter needed to rebuild the road exactly (:func:`road_from_config` does the rebuilding);
* ``name``: a short string;
* ``stages() -> dict[str, tuple[float, float]]``: named time windows [s] (only
  :class:`PaperRoad` has any).

The roads are

* :class:`FilteredWhiteNoiseRoad` — the paper's literal random road (29) ("paper-random");
* :class:`ISO8608Road` — a standard-conforming ISO 8608 random road, classes A-H ("iso-A" ..);
* :class:`BumpRoad` and :class:`SineRoad` — the deterministic pieces of (27);
* :class:`PaperRoad` — the paper's whole 22 s timeline (27) with its adaptation stage ("paper");
* :class:`CsvRoad` — a measured or designed profile read from a ``t,d`` CSV file.

Random roads are reproducible: the only source of randomness is the ``seed`` field (through
:func:`numpy.random.default_rng`), and the random process is generated on its own fixed time grid
``t_start + k dt_road`` and then interpolated linearly, so the realisation does not depend on the
times asked for, on how many are asked for or on the order of calls.

The roads live in one module per kind: :mod:`.base` (the interface), :mod:`.random`,
:mod:`.deterministic`, :mod:`.paper`, :mod:`.table` (CSV files) and :mod:`.factory` (roads by
name and from a configuration); every public name is imported here. The compiled kernels of the
random roads are here too (:func:`road_kernels`; their numba cache entries are named after this
module).
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np

from semiactive.models.roads.base import Road
from semiactive.models.roads.deterministic import BumpRoad, SineRoad
from semiactive.models.roads.factory import (
    ROAD_NAMES,
    make_road,
    road_from_config,
    track_realization,
)
from semiactive.models.roads.paper import PAPER_DURATION, PaperRoad
from semiactive.models.roads.random import (
    ISO8608_CLASSES,
    ISO8608_N0,
    FilteredWhiteNoiseRoad,
    ISO8608Road,
)
from semiactive.models.roads.table import NEGATIVE_TIMES, CsvRoad, check_road_covers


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


__all__ = [
    "Road",
    "FilteredWhiteNoiseRoad",
    "ISO8608Road",
    "BumpRoad",
    "SineRoad",
    "PaperRoad",
    "CsvRoad",
    "make_road",
    "road_from_config",
    "track_realization",
    "check_road_covers",
    "road_kernels",
    "ROAD_NAMES",
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "NEGATIVE_TIMES",
    "PAPER_DURATION",
]
