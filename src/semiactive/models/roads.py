"""Road profiles for the quarter car, equations (27)-(29) of the paper.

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
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from semiactive.core.errors import (
    InputError,
    check_finite,
    check_nonnegative,
    check_positive,
    check_seed,
)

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
    "ROAD_NAMES",
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "PAPER_DURATION",
]

ISO8608_N0 = 0.1
"""Reference spatial frequency of ISO 8608, ``n0`` [cycle/m]."""

ISO8608_CLASSES: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}
"""ISO 8608 road classes: geometric-mean displacement PSD ``Gd(n0)`` [m^3] at ``n0 = 0.1``."""

PAPER_DURATION = 22.0
"""Length of the paper's road timeline (27) [s]."""

ROAD_NAMES: tuple[str, ...] = ("paper", "paper-random", "bump", "sine") + tuple(
    f"iso-{c}" for c in ISO8608_CLASSES
)
"""Names accepted by :func:`make_road` (besides ``FILE.csv``)."""

_BLOCK = 1 << 18
"""Grid values per block of a random road's stream (262 144: 262 s at ``dt_road = 1 ms``)."""
_BLOCKS_KEPT = 8
"""Blocks a random road keeps in memory (16 MB): a long run's road costs bounded memory."""


# -- helpers --------------------------------------------------------------------------------------
def _times(t: ArrayLike) -> np.ndarray:
    """``t`` as a float array, or :class:`InputError` if it holds non-finite values."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"road times must be numbers, got {t!r}"[:200]) from None
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise InputError(f"road times must be finite, got {bad!r}")
    return arr


def _child_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent integer seeds from ``np.random.SeedSequence(seed).spawn(n)``."""
    children = np.random.SeedSequence(seed).spawn(n)
    return [int(c.generate_state(1, dtype=np.uint64)[0]) for c in children]


class _OUStream:
    """The grid of an Ornstein-Uhlenbeck process started at zero, exact discretisation:
    ``z[0] = 0``, ``z[k+1] = exp(-rate dt) z[k] + sqrt(variance (1 - exp(-2 rate dt))) e[k]``
    with ``e`` the normals of ``default_rng(seed)`` in order.

    It is generated a block of :data:`_BLOCK` values at a time, the normals drawn in order from
    the one stream and the filter carried from block to block, so the values are those of one
    filter over the whole stream, bit for bit (``tests/naive.py::ou_grid``), with only the last
    :data:`_BLOCKS_KEPT` blocks in memory. Going back before them regenerates from the start."""

    def __init__(self, seed: int, rate: float, variance: float, dt: float) -> None:
        self.seed = seed
        self.phi = math.exp(-rate * dt)
        self.sigma = math.sqrt(variance * -math.expm1(-2.0 * rate * dt))
        self._restart()

    def _restart(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.next_block = 0
        self.last = 0.0
        self.blocks: dict[int, np.ndarray] = {}

    def _block(self, b: int) -> np.ndarray:
        if b in self.blocks:
            return self.blocks[b]
        if b < self.next_block:
            self._restart()
        while self.next_block <= b:
            z = np.zeros(_BLOCK)
            if self.next_block == 0:  # z[0] = 0
                _kernels().ou_filter(self.rng.standard_normal(_BLOCK - 1), self.phi,
                                     self.sigma, 0.0, z[1:])  # fmt: skip
            else:
                e = self.rng.standard_normal(_BLOCK)
                _kernels().ou_filter(e, self.phi, self.sigma, self.last, z)
            self.last = float(z[-1])
            self.blocks[self.next_block] = z
            if len(self.blocks) > _BLOCKS_KEPT:
                del self.blocks[min(self.blocks)]
            self.next_block += 1
        return self.blocks[b]

    def span(self, lo: int, hi: int) -> np.ndarray:
        """Grid values ``z[lo], ..., z[hi]`` (``0 <= lo <= hi``), a new array."""
        out = np.empty(hi - lo + 1)
        for b in range(lo // _BLOCK, hi // _BLOCK + 1):
            a, e = max(lo, b * _BLOCK), min(hi, (b + 1) * _BLOCK - 1)
            out[a - lo : e - lo + 1] = self._block(b)[a - b * _BLOCK : e - b * _BLOCK + 1]
        return out


class Road:
    """Base class of the road profiles: ``d(t)`` [m] under the tyre at time ``t`` [s]."""

    name: str

    def profile(self, t: ArrayLike) -> np.ndarray:
        """Road displacement ``d(t)`` [m] at the times ``t`` [s] (same shape as ``t``)."""
        raise NotImplementedError

    def to_config(self) -> dict[str, Any]:
        """JSON-serialisable parameters, key ``"road"`` = :attr:`name`."""
        raise NotImplementedError

    def stages(self) -> dict[str, tuple[float, float]]:
        """Named time windows ``{name: (t_from, t_to)}`` [s]; none for this road."""
        return {}


class _OURoad(Road):
    """Shared machinery of the Ornstein-Uhlenbeck (first-order filtered white noise) roads.

    Subclasses are frozen dataclasses with the fields ``seed``, ``dt_road``, ``t_start`` and a
    private ``_stream`` field (an :class:`_OUStream`, made on first use), and the properties
    :attr:`rate` and :attr:`variance`.
    """

    seed: int
    dt_road: float
    t_start: float
    _stream: _OUStream | None

    @property
    def rate(self) -> float:  # pragma: no cover - overridden
        """Rate ``a`` [1/s] of ``zr' + a zr = ...``."""
        raise NotImplementedError

    @property
    def variance(self) -> float:  # pragma: no cover - overridden
        """Stationary variance of ``zr`` [m^2]."""
        raise NotImplementedError

    def _grid(self) -> _OUStream:
        """The grid ``zr(t_start + k dt_road)``, streamed."""
        if self._stream is None:
            stream = _OUStream(self.seed, self.rate, self.variance, self.dt_road)
            object.__setattr__(self, "_stream", stream)
        return self._stream

    def profile(self, t: ArrayLike) -> np.ndarray:
        """``zr(t)`` [m], linear interpolation of the grid; 0 for ``t <= t_start``.

        Parameters
        ----------
        t : array_like
            Times [s], finite, any shape and order.

        Returns
        -------
        ndarray
            Road displacement [m], same shape as ``t``.
        """
        t = _times(t)
        flat = np.ascontiguousarray(t.ravel())
        if flat.size == 0:
            return np.zeros(t.shape)
        s_lo = (float(flat.min()) - self.t_start) / self.dt_road
        s_hi = (float(flat.max()) - self.t_start) / self.dt_road
        lo = max(0, int(np.floor(s_lo)))
        hi = max(lo + 1, int(np.floor(s_hi)) + 1)
        z = self._grid().span(lo, hi)
        return _kernels().interp_uniform(z, lo, flat, self.t_start, self.dt_road).reshape(t.shape)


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
def _kernels():
    """The compiled road kernels, compiled (or loaded from numba's cache) on first use, so that
    importing this module (e.g. to check a road name) does not import numba."""
    from types import SimpleNamespace

    from semiactive.core.jit import njit_cached

    return SimpleNamespace(ou_filter=njit_cached()(_ou_filter),
                           interp_uniform=njit_cached()(_interp_uniform))  # fmt: skip


def _ou_fields(obj: Any) -> None:
    """Validate and normalise the fields ``seed``, ``dt_road``, ``t_start`` of an OU road."""
    object.__setattr__(obj, "seed", check_seed("seed", obj.seed))
    object.__setattr__(obj, "dt_road", check_positive("dt_road", obj.dt_road))
    object.__setattr__(obj, "t_start", check_nonnegative("t_start", obj.t_start))


# -- random roads ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class FilteredWhiteNoiseRoad(_OURoad):
    """The paper's random road: white noise through the first-order filter (28)-(29).

    .. math::

        \\dot z_r(t) + 2 \\pi u n_0\\, z_r(t) = \\sqrt{G_q u}\\; w(t)          \\qquad (29)

    **White-noise convention.** ``w`` has unit two-sided spectral density,
    ``E[w(t) w(t + tau)] = delta(tau)`` (an Euler scheme would draw ``w`` samples with variance
    ``1/dt``). The process is generated with the *exact* discretisation of this
    Ornstein-Uhlenbeck process on the grid ``t_k = t_start + k dt_road``: with
    ``a = 2 pi u n0`` and stationary variance ``var = Gq u / (2 a) = Gq / (4 pi n0)``,

    .. math::

        z_r[k+1] = e^{-a\\,dt} z_r[k] + \\sqrt{\\mathrm{var}\\,(1 - e^{-2 a\\,dt})}\\; N(0, 1),
        \\qquad z_r[0] = z_r(t_{start}) = 0,

    and ``d(t)`` is the linear interpolation of the grid, ``d = 0`` for ``t <= t_start``. The
    autocorrelation is ``exp(-a |tau|)`` and the one-sided spatial PSD (``n = f/u``) is
    ``Gq / (2 pi^2 (n^2 + n0^2))`` [m^3]: flat below ``n0``, not an ISO 8608 spectrum.

    **Gap/Decision.** The paper calls this road "C-grade", but ``Gq = 16e-6 m^3`` at
    ``n0 = 0.1 cycle/m`` is the mean of ISO 8608 class *A* (class C is ``256e-6 m^3``). This class
    keeps the paper's literal form and values; :class:`ISO8608Road` is the standard-conforming
    generator.

    Parameters
    ----------
    Gq : float
        Road roughness coefficient ``Gq(Omega0)`` [m^3], > 0.
    u : float
        Forward speed [m/s], > 0.
    n0 : float
        Reference spatial frequency [cycle/m], > 0 (also sets the filter's corner ``2 pi u n0``).
    seed : int
        Seed of the realisation, >= 0.
    dt_road : float
        Time step of the generation grid [s], > 0.
    t_start : float
        Time at which the road starts from ``zr = 0`` [s], >= 0.

    Examples
    --------
    >>> road = FilteredWhiteNoiseRoad(seed=1)
    >>> round(road.variance / (16e-6 / (4 * np.pi * 0.1)), 12)
    1.0
    >>> d = road.profile(np.linspace(0.0, 2.0, 5))
    >>> d.shape, float(d[0])
    ((5,), 0.0)
    """

    Gq: float = 16e-6
    u: float = 20.0
    n0: float = 0.1
    seed: int = 0
    dt_road: float = 1e-3
    t_start: float = 0.0
    _stream: _OUStream | None = field(default=None, init=False, repr=False, compare=False)

    name: ClassVar[str] = "paper-random"

    def __post_init__(self) -> None:
        for name in ("Gq", "u", "n0"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        _ou_fields(self)

    @property
    def rate(self) -> float:
        """Filter rate ``a = 2 pi u n0`` [1/s] of (29)."""
        return 2.0 * math.pi * self.u * self.n0

    @property
    def variance(self) -> float:
        """Stationary variance ``Gq u / (2 a)`` [m^2] for unit two-sided white noise."""
        return self.Gq * self.u / (2.0 * self.rate)

    def spatial_psd(self, n: ArrayLike) -> np.ndarray:
        """One-sided spatial displacement PSD ``Gq / (2 pi^2 (n^2 + n0^2))`` [m^3] at ``n``."""
        n = np.asarray(n, dtype=float)
        return self.Gq / (2.0 * math.pi**2 * (n**2 + self.n0**2))

    def to_config(self) -> dict[str, Any]:
        """``{"road": "paper-random", "Gq", "u", "n0", "seed", "dt_road", "t_start"}``."""
        return {
            "road": self.name,
            "Gq": self.Gq,
            "u": self.u,
            "n0": self.n0,
            "seed": self.seed,
            "dt_road": self.dt_road,
            "t_start": self.t_start,
        }


@dataclass(frozen=True)
class ISO8608Road(_OURoad):
    """ISO 8608 random road of class A-H, a first-order filter in space.

    ISO 8608 gives the one-sided spatial displacement PSD ``Gd(n) = Gd(n0) (n/n0)^-2`` [m^3] with
    ``n0 = 0.1 cycle/m`` and the class's geometric mean ``Gd(n0)`` (:data:`ISO8608_CLASSES`:
    A = 16e-6 m^3, each class 4 times the previous). It is realised as white noise through a
    first-order filter in space with a low cut-off ``n_cut`` well below ``n0``,

    .. math::

        G(n) = \\frac{G_d(n_0)\\, n_0^2}{n^2 + n_{cut}^2}
        \\;\\approx\\; G_d(n_0) (n/n_0)^{-2} \\quad (n \\gg n_{cut}),

    i.e. ``dz/dx + 2 pi n_cut z = 2 pi n0 sqrt(Gd(n0)/2) w(x)`` with unit two-sided white noise in
    the distance ``x`` [m]. At the speed ``u`` (``x = u t``) this is an Ornstein-Uhlenbeck
    process in time with rate ``a = 2 pi n_cut u`` [1/s] and stationary variance

    .. math::

        \\sigma^2 = \\int_0^\\infty G(n)\\, dn = \\frac{\\pi\\, G_d(n_0)\\, n_0^2}{2\\, n_{cut}},

    generated, like :class:`FilteredWhiteNoiseRoad`, by the exact discretisation on the grid
    ``t_start + k dt_road`` from ``zr(t_start) = 0`` (``d = 0`` before) and interpolated linearly.
    The default ``n_cut = 0.01 cycle/m`` (100 m wavelength) keeps ``G(n)`` within 4 % of the ISO
    line for ``n >= 0.05 cycle/m``.

    Parameters
    ----------
    road_class : str
        ISO 8608 class, one letter ``A`` .. ``H`` (case-insensitive; stored upper-case).
    u : float
        Forward speed [m/s], > 0.
    n_cut : float
        Low cut-off spatial frequency [cycle/m], 0 < n_cut < n0 = 0.1.
    seed : int
        Seed of the realisation, >= 0.
    dt_road : float
        Time step of the generation grid [s], > 0.
    t_start : float
        Time at which the road starts from ``zr = 0`` [s], >= 0.

    Examples
    --------
    >>> road = ISO8608Road("c")
    >>> road.name, round(road.variance ** 0.5, 4)   # m rms
    ('iso-C', 0.0201)
    """

    road_class: str = "C"
    u: float = 20.0
    n_cut: float = 0.01
    seed: int = 0
    dt_road: float = 1e-3
    t_start: float = 0.0
    _stream: _OUStream | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        cls = self.road_class
        key = cls.strip().upper() if isinstance(cls, str) else None
        if key not in ISO8608_CLASSES:
            raise InputError(f"road_class must be one of A-H (ISO 8608), got {cls!r}")
        object.__setattr__(self, "road_class", key)
        object.__setattr__(self, "u", check_positive("u", self.u))
        n_cut = check_positive("n_cut", self.n_cut)
        if n_cut >= ISO8608_N0:
            raise InputError(f"n_cut must be < n0 = {ISO8608_N0} cycle/m, got {self.n_cut!r}")
        object.__setattr__(self, "n_cut", n_cut)
        _ou_fields(self)

    @property
    def name(self) -> str:  # type: ignore[override]
        """``"iso-<class>"``, e.g. ``"iso-C"``."""
        return f"iso-{self.road_class}"

    @property
    def gd0(self) -> float:
        """Class mean ``Gd(n0)`` [m^3] at ``n0 = 0.1 cycle/m``."""
        return ISO8608_CLASSES[self.road_class]

    @property
    def rate(self) -> float:
        """Rate ``a = 2 pi n_cut u`` [1/s] of the equivalent time-domain filter."""
        return 2.0 * math.pi * self.n_cut * self.u

    @property
    def variance(self) -> float:
        """Stationary variance ``pi Gd(n0) n0^2 / (2 n_cut)`` [m^2]."""
        return math.pi * self.gd0 * ISO8608_N0**2 / (2.0 * self.n_cut)

    def spatial_psd(self, n: ArrayLike) -> np.ndarray:
        """One-sided spatial PSD of the generator ``Gd(n0) n0^2 / (n^2 + n_cut^2)`` [m^3]."""
        n = np.asarray(n, dtype=float)
        return self.gd0 * ISO8608_N0**2 / (n**2 + self.n_cut**2)

    def to_config(self) -> dict[str, Any]:
        """``{"road": "iso-X", "road_class", "u", "n_cut", "seed", "dt_road", "t_start"}``."""
        return {
            "road": self.name,
            "road_class": self.road_class,
            "u": self.u,
            "n_cut": self.n_cut,
            "seed": self.seed,
            "dt_road": self.dt_road,
            "t_start": self.t_start,
        }


# -- deterministic roads --------------------------------------------------------------------------
@dataclass(frozen=True)
class BumpRoad(Road):
    """A single one-minus-cosine bump, the first test of (27).

    .. math::

        d(t) = \\frac{h}{2}\\left(1 - \\cos\\frac{2\\pi (t - t_{start})}{T}\\right)
        \\quad \\text{for } t_{start} < t \\le t_{start} + T, \\quad 0 \\text{ otherwise}.

    With ``h = 0.02 m`` and ``T = 0.25 s`` this is the paper's ``0.01 (1 - cos 8 pi t)`` of (27)
    (there starting at 11 s).

    Parameters
    ----------
    height : float
        Peak height ``h`` [m], > 0 (reached at ``t_start + T/2``).
    duration : float
        Length ``T`` [s], > 0.
    t_start : float
        Start time [s], >= 0.

    Examples
    --------
    >>> BumpRoad().profile([0.5, 0.625, 0.75]).round(6).tolist()
    [0.0, 0.02, 0.0]
    """

    height: float = 0.02
    duration: float = 0.25
    t_start: float = 0.5

    name: ClassVar[str] = "bump"

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check_positive("height", self.height))
        object.__setattr__(self, "duration", check_positive("duration", self.duration))
        object.__setattr__(self, "t_start", check_nonnegative("t_start", self.t_start))

    def profile(self, t: ArrayLike) -> np.ndarray:
        """Bump height [m] at the times ``t`` [s]."""
        t = _times(t)
        tau = t - self.t_start
        inside = (tau > 0.0) & (tau <= self.duration)
        shape = 0.5 * self.height * (1.0 - np.cos(2.0 * np.pi * tau / self.duration))
        return np.where(inside, shape, 0.0)

    def to_config(self) -> dict[str, Any]:
        """``{"road": "bump", "height", "duration", "t_start"}``."""
        return {
            "road": self.name,
            "height": self.height,
            "duration": self.duration,
            "t_start": self.t_start,
        }


@dataclass(frozen=True)
class SineRoad(Road):
    """A sine-shaped road, the second test of (27).

    .. math::

        d(t) = A \\sin(2 \\pi f (t - t_{start})) \\quad \\text{for } t_{start} < t \\le t_{end},
        \\quad 0 \\text{ otherwise}.

    With ``A = 0.006 m`` and ``f = 2 Hz`` this is the paper's ``0.006 sin(4 pi t)`` of (27)
    (there on ``14 < t <= 16.5``; 14 s is a whole number of periods).

    Parameters
    ----------
    amplitude : float
        Amplitude ``A`` [m], > 0.
    frequency : float
        Frequency ``f`` [Hz], > 0.
    t_start : float
        Start time [s], >= 0.
    t_end : float or None
        End time [s], > t_start; ``inf`` (or ``None``) for a sine that never ends.
        :meth:`to_config` writes ``None`` for ``inf`` so that the dict is plain JSON.

    Examples
    --------
    >>> SineRoad().profile([0.0, 0.125]).round(6).tolist()
    [0.0, 0.006]
    """

    amplitude: float = 0.006
    frequency: float = 2.0
    t_start: float = 0.0
    t_end: float = math.inf

    name: ClassVar[str] = "sine"

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_positive("amplitude", self.amplitude))
        object.__setattr__(self, "frequency", check_positive("frequency", self.frequency))
        object.__setattr__(self, "t_start", check_nonnegative("t_start", self.t_start))
        t_end = self.t_end
        if t_end is None or (isinstance(t_end, int | float) and t_end == math.inf):
            t_end = math.inf
        else:
            t_end = check_finite("t_end", t_end)
        if t_end <= self.t_start:
            raise InputError(f"t_end must be > t_start = {self.t_start!r}, got {self.t_end!r}")
        object.__setattr__(self, "t_end", t_end)

    def profile(self, t: ArrayLike) -> np.ndarray:
        """Sine road [m] at the times ``t`` [s]."""
        t = _times(t)
        inside = (t > self.t_start) & (t <= self.t_end)
        wave = self.amplitude * np.sin(2.0 * np.pi * self.frequency * (t - self.t_start))
        return np.where(inside, wave, 0.0)

    def to_config(self) -> dict[str, Any]:
        """``{"road": "sine", "amplitude", "frequency", "t_start", "t_end"}`` (inf -> None)."""
        return {
            "road": self.name,
            "amplitude": self.amplitude,
            "frequency": self.frequency,
            "t_start": self.t_start,
            "t_end": None if math.isinf(self.t_end) else self.t_end,
        }


# -- the paper's timeline -------------------------------------------------------------------------
_RANDOM_RE = re.compile(r"^(paper|iso-([a-h]))$", re.IGNORECASE)


@dataclass(frozen=True)
class PaperRoad(Road):
    """The paper's whole road: adaptation on a random road, then the tests of (27).

    .. math::

        d(t) = \\begin{cases}
        \\text{random (adaptation)} \\cdot w(t) & 0 < t \\le 11 \\\\
        0.01 (1 - \\cos 8 \\pi t) & 11 < t \\le 11.25 \\\\
        0 & 11.25 < t \\le 14 \\\\
        0.006 \\sin(4 \\pi t) & 14 < t \\le 16.5 \\\\
        0 & 16.5 < t \\le 19 \\\\
        \\text{C-grade random} & 19 < t \\le 22 \\ (\\text{and beyond})
        \\end{cases}                                                         \\qquad (27)

    **Decisions** (the paper only says that adaptation runs on a random road before the tests):

    * Adaptation stage ``0 <= t <= 11``: a random-road realisation started from ``zr(0) = 0``,
      multiplied by the half-cosine fade ``w(t) = (1 + cos(pi (t - 10.5)/0.5))/2`` on
      ``10.5 < t <= 11`` (``w = 1`` before, ``w(11) = 0``), so ``d`` is continuous when the bump
      starts at 11 s.
    * C-grade stage ``t > 19``: an *independent* realisation of the same random road, started at
      ``t = 19`` from ``zr = 0`` (continuous with ``d = 0`` before); it continues past 22 s if
      asked.
    * The two realisations use the two child seeds of ``np.random.SeedSequence(seed).spawn(2)``.
    * The bump stage therefore starts with the motion the random road left (passive's bump J1
      is 1.255 with seed 0 and 1.178 with seed 1). ``settle`` (not in the paper; default 0)
      ends the fade ``settle`` seconds earlier and holds ``d = 0`` until 11 s, so the car comes
      to rest before the bump.
    * ``random = "paper"`` uses the literal road (29), :class:`FilteredWhiteNoiseRoad` with the
      paper's values (an ISO class A level, despite the name "C-grade"); ``random = "iso-C"``
      (or any ``"iso-A"`` .. ``"iso-H"``) uses :class:`ISO8608Road` of that class at 20 m/s.

    Parameters
    ----------
    seed : int
        Seed of the whole timeline, >= 0.
    random : str
        ``"paper"`` or ``"iso-A"`` .. ``"iso-H"`` (letter case-insensitive; stored as "iso-C").
    settle : float
        Settling gap [s] of zero road before the bump, ``0 <= settle <= 10.5`` (default 0).

    Examples
    --------
    >>> road = PaperRoad(seed=3)
    >>> road.profile([11.125, 12.0, 14.125]).round(6).tolist()
    [0.02, 0.0, 0.006]
    >>> road.stages()["sine"]
    (14.0, 19.0)
    """

    seed: int = 0
    random: str = "paper"
    settle: float = 0.0
    _adaptation: Road = field(init=False, repr=False, compare=False)
    _cgrade: Road = field(init=False, repr=False, compare=False)

    name: ClassVar[str] = "paper"
    PAPER_DURATION: ClassVar[float] = PAPER_DURATION
    """End of the timeline (and of the C-grade stage) [s]."""
    T_ADAPT_END: ClassVar[float] = 11.0
    """End of the adaptation stage and start of the bump [s]."""
    T_BUMP_END: ClassVar[float] = 11.25
    """End of the bump [s]."""
    T_SINE: ClassVar[float] = 14.0
    """Start of the sine stage (and of its 2 Hz sine) [s]."""
    T_SINE_END: ClassVar[float] = 16.5
    """End of the 2 Hz sine [s] (the sine stage goes on, at rest, to :attr:`T_CGRADE`)."""
    T_CGRADE: ClassVar[float] = 19.0
    """Start of the C-grade random stage [s]."""
    T_FADE: ClassVar[float] = 0.5
    """Length of the half-cosine fade-out of the adaptation road [s]."""

    def __post_init__(self) -> None:
        seed = check_seed("seed", self.seed)
        object.__setattr__(self, "seed", seed)
        settle = check_nonnegative("settle", self.settle)
        if settle > self.T_ADAPT_END - self.T_FADE:
            raise InputError(f"settle must be at most {self.T_ADAPT_END - self.T_FADE} s, "
                             f"got {settle!r}")  # fmt: skip
        object.__setattr__(self, "settle", settle)
        match = _RANDOM_RE.match(self.random) if isinstance(self.random, str) else None
        if match is None:
            raise InputError(f"random must be 'paper' or 'iso-A'..'iso-H', got {self.random!r}")
        s_adapt, s_cgrade = _child_seeds(seed, 2)
        if match.group(2) is None:
            object.__setattr__(self, "random", "paper")
            adapt: Road = FilteredWhiteNoiseRoad(seed=s_adapt, t_start=0.0)
            cgrade: Road = FilteredWhiteNoiseRoad(seed=s_cgrade, t_start=self.T_CGRADE)
        else:
            letter = match.group(2).upper()
            object.__setattr__(self, "random", f"iso-{letter}")
            adapt = ISO8608Road(letter, seed=s_adapt, t_start=0.0)
            cgrade = ISO8608Road(letter, seed=s_cgrade, t_start=self.T_CGRADE)
        object.__setattr__(self, "_adaptation", adapt)
        object.__setattr__(self, "_cgrade", cgrade)

    def stages(self) -> dict[str, tuple[float, float]]:
        """``{"adaptation": (0, 11), "bump": (11, 14), "sine": (14, 19), "cgrade": (19, 22)}``."""
        return {
            "adaptation": (0.0, self.T_ADAPT_END),
            "bump": (self.T_ADAPT_END, self.T_SINE),
            "sine": (self.T_SINE, self.T_CGRADE),
            "cgrade": (self.T_CGRADE, self.PAPER_DURATION),
        }

    def profile(self, t: ArrayLike) -> np.ndarray:
        """The paper's road (27) [m] at the times ``t`` [s]; 0 for ``t <= 0``."""
        t = _times(t)
        shape, t = t.shape, t.ravel()
        if t.size > 1 and not np.all(t[1:] >= t[:-1]):  # unsorted: evaluate sorted, put back
            order = np.argsort(t, kind="stable")
            d = np.empty(t.shape)
            d[order] = self.profile(t[order])
            return d.reshape(shape)
        d = np.zeros(t.shape)
        t1, tf = self.T_ADAPT_END, self.T_FADE
        t_quiet = t1 - self.settle  # the random road ends here

        # t is sorted: every piece of (27) is a contiguous slice [a, b) of it
        def cut(lo, hi):  # indices of lo < t <= hi
            return slice(*np.searchsorted(t, (lo, hi), side="right"))

        pieces = (
            (cut(-np.inf, t_quiet), self._adaptation.profile),
            (cut(t1, self.T_BUMP_END), lambda x: 0.01 * (1.0 - np.cos(8.0 * np.pi * x))),
            (cut(self.T_SINE, self.T_SINE_END), lambda x: 0.006 * np.sin(4.0 * np.pi * x)),
            (cut(self.T_CGRADE, np.inf), self._cgrade.profile),
        )
        for sl, piece in pieces:
            if sl.stop > sl.start:
                d[sl] = piece(t[sl])
        fade = cut(t_quiet - tf, t_quiet)
        d[fade] *= 0.5 * (1.0 + np.cos(np.pi * (t[fade] - (t_quiet - tf)) / tf))
        return d.reshape(shape)

    def to_config(self) -> dict[str, Any]:
        """``{"road": "paper", "seed", "random", "settle"}``."""
        return {"road": self.name, "seed": self.seed, "random": self.random,
                "settle": self.settle}  # fmt: skip


# -- roads from files -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CsvRoad(Road):
    """A tabulated road ``d(t)``, usually read from a CSV file by :meth:`from_file`.

    The file has the columns ``t`` (time) and ``d`` (road displacement), with or without units
    (:meth:`from_file`), and at least two rows of finite numbers with strictly increasing
    ``t``, none negative (a run starts at 0 s). :meth:`profile` interpolates linearly and holds
    the first/last value outside the file's time span.

    Parameters
    ----------
    t : array_like
        Times [s], 1-D, finite, strictly increasing, at least 2 values.
    d : array_like
        Road displacement [m] at ``t``, finite, same length.
    source : str
        Where the data came from (the file path); names the road and its error messages.

    Examples
    --------
    >>> road = CsvRoad([0.0, 1.0], [0.0, 0.01], source="ramp.csv")
    >>> road.name, road.profile([0.5, 2.0]).tolist()
    ('ramp.csv', [0.005, 0.01])
    """

    t: np.ndarray
    d: np.ndarray
    source: str = "<array>"

    def __post_init__(self) -> None:
        src = str(self.source)
        try:
            t = np.array(self.t, dtype=float)
            d = np.array(self.d, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{src}: t and d must be arrays of numbers") from None
        if t.ndim != 1 or d.shape != t.shape:
            raise InputError(
                f"{src}: t and d must be 1-D of equal length, got {t.shape}, {d.shape}"
            )
        if t.size < 2:
            raise InputError(f"{src}: needs at least 2 data rows, got {t.size}")
        for label, arr in (("t", t), ("d", d)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise InputError(f"{src}: {label}[{bad[0]}] is not finite: {arr[bad[0]]!r}")
        steps = np.flatnonzero(np.diff(t) <= 0.0)
        if steps.size:
            i = steps[0] + 1
            raise InputError(f"{src}: time does not increase ({t[i]!r} after {t[i - 1]!r})")
        if t[0] < 0.0:
            raise InputError(f"{src}: t[0] = {t[0]!r} s is negative; {NEGATIVE_TIMES}")
        t.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "source", src)

    @classmethod
    def from_file(cls, path: str | Path) -> CsvRoad:
        """Read a road file: columns ``t`` (time) and ``d`` (road displacement), with or
        without units (``t[s],d[mm]``: converted to SI; no unit: SI), other columns ignored
        (the tool's own ``timeseries.csv`` is a road file). The format is that of
        :mod:`semiactive.io.csvtable`, the reader of every CSV file the tool takes.

        Parameters
        ----------
        path : str or Path
            The CSV file.

        Raises
        ------
        InputError
            Missing or unreadable file, no ``t`` or ``d`` column, a unit that is not a time
            or a length, a row with the wrong number of values, a value that is not a finite
            number, time not strictly increasing or negative, fewer than 2 data rows. The
            message is one line and starts with the file name (and ``line N`` where it
            applies).
        """
        from semiactive.io.csvtable import Column, read_csv_table

        table = read_csv_table(path, (Column("t", "time", ("time",)),
                                      Column("d", "length", ("zr", "road"))),
                               what="road file", min_rows=2)  # fmt: skip
        t, d = table.columns["t"], table.columns["d"]
        steps = np.flatnonzero(np.diff(t) <= 0.0)
        if steps.size:
            i = steps[0] + 1
            raise InputError(f"{table.where(i)}: time does not increase ({t[i]:g} s after "
                             f"{t[i - 1]:g} s)")  # fmt: skip
        if t[0] < 0.0:
            n = int(np.count_nonzero(t < 0.0))
            raise InputError(f"{table.where(0)}: {n} row(s) at negative times (from t = "
                             f"{t[0]:g} s); {NEGATIVE_TIMES}")  # fmt: skip
        return cls(t, d, source=str(path))

    @property
    def name(self) -> str:  # type: ignore[override]
        """The file name (without directories)."""
        return Path(self.source).name

    @property
    def t_end(self) -> float:
        """Last time of the table [s]."""
        return float(self.t[-1])

    def profile(self, t: ArrayLike) -> np.ndarray:
        """Linear interpolation of the table [m]; first/last value held outside its span."""
        t = _times(t)
        return np.interp(t, self.t, self.d)

    def to_config(self) -> dict[str, Any]:
        """``{"road": "file", "path": source}`` (rebuilt by reading the file again)."""
        return {"road": "file", "path": self.source}


def check_road_covers(road: Road, duration: float, name: str = "--duration") -> None:
    """:class:`InputError` if a run of ``duration`` [s] would go past the end of a road file
    (:class:`CsvRoad`), whose last value would then be held without a word."""
    if isinstance(road, CsvRoad) and duration > road.t_end + 1e-12:
        raise InputError(f"{name} {duration:g} s exceeds the road file {road.name}, which ends "
                         f"at {road.t_end} s")  # fmt: skip


NEGATIVE_TIMES = "a run starts at t = 0 s: shift the times so that the file starts at 0 s or later"
"""Why a road table with negative times is refused (they would never be driven)."""


# -- factories ------------------------------------------------------------------------------------
_UNKNOWN = "unknown road {!r} (choose paper, paper-random, bump, sine, iso-A..iso-H or a FILE.csv)"


def make_road(spec: str, seed: int = 0) -> Road:
    """A road from its command-line name.

    Parameters
    ----------
    spec : str
        ``"paper"`` (:class:`PaperRoad`), ``"paper-random"`` (:class:`FilteredWhiteNoiseRoad`),
        ``"bump"``, ``"sine"``, ``"iso-A"`` .. ``"iso-H"`` (:class:`ISO8608Road`, letter
        case-insensitive) or a path ending in ``.csv`` (:meth:`CsvRoad.from_file`).
    seed : int
        Seed for the random roads, >= 0 (ignored by the others).

    Raises
    ------
    InputError
        Unknown name, bad seed, or a bad CSV file.

    Examples
    --------
    >>> make_road("iso-d", seed=2)
    ISO8608Road(road_class='D', u=20.0, n_cut=0.01, seed=2, dt_road=0.001, t_start=0.0)
    """
    if not isinstance(spec, str):
        raise InputError(_UNKNOWN.format(spec))
    s = spec.strip()
    low = s.lower()
    if low.endswith(".csv"):
        return CsvRoad.from_file(s)
    seed = check_seed("seed", seed)
    if low == "paper":
        return PaperRoad(seed=seed)
    if low == "paper-random":
        return FilteredWhiteNoiseRoad(seed=seed)
    if low == "bump":
        return BumpRoad()
    if low == "sine":
        return SineRoad()
    m = re.fullmatch(r"iso-([a-h])", low)
    if m:
        return ISO8608Road(m.group(1).upper(), seed=seed)
    raise InputError(_UNKNOWN.format(spec))


def track_realization(road: Road, track: int) -> Road:
    """The road under track ``track`` of a vehicle on several tracks (left = 0, right = 1).

    Track 0 is ``road`` itself. For a seeded random road (one with a ``seed`` field) every
    other track is an independent realization of the same road: the same road with the seed
    ``SeedSequence([seed, track])``; deterministic roads (bump, sine, a file) are the same on
    every track.

    Examples
    --------
    >>> road = ISO8608Road("C", seed=4)
    >>> track_realization(road, 0) is road, track_realization(road, 1).seed != road.seed
    (True, True)
    """
    if track == 0 or not hasattr(road, "seed"):
        return road
    from dataclasses import replace

    child = np.random.SeedSequence([road.seed, track]).generate_state(1, dtype=np.uint64)[0]
    return replace(road, seed=int(child))


def road_from_config(config: dict[str, Any]) -> Road:
    """Rebuild a road from :meth:`Road.to_config` output (the inverse of ``to_config``).

    Unknown keys are rejected with :class:`InputError`, never ignored.

    Examples
    --------
    >>> road = ISO8608Road("E", seed=5)
    >>> road_from_config(road.to_config()) == road
    True
    """
    if not isinstance(config, dict) or "road" not in config:
        raise InputError(f"road config must be a dict with a 'road' key, got {config!r}"[:200])
    kind = config["road"]
    params = {k: v for k, v in config.items() if k != "road"}
    classes: dict[str, type] = {
        "paper": PaperRoad,
        "paper-random": FilteredWhiteNoiseRoad,
        "bump": BumpRoad,
        "sine": SineRoad,
    }
    if kind == "file":
        if sorted(params) != ["path"]:
            got = sorted(params)
            raise InputError(f"road config 'file' needs exactly the key 'path', got {got}")
        return CsvRoad.from_file(params["path"])
    if isinstance(kind, str) and re.fullmatch(r"iso-[A-Ha-h]", kind):
        params.setdefault("road_class", kind[-1].upper())
        if str(params["road_class"]).upper() != kind[-1].upper():
            raise InputError(
                f"road config {kind!r} has road_class {params['road_class']!r}; they must agree"
            )
        cls: type = ISO8608Road
    elif kind in classes:
        cls = classes[kind]
    else:
        raise InputError(f"unknown road {kind!r} in road config")
    try:
        return cls(**params)
    except TypeError as exc:
        raise InputError(f"road config {kind!r}: {exc}") from None
