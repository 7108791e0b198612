"""Random roads: the paper's filtered white noise (29) and ISO 8608 classes A-H.

Both are Ornstein-Uhlenbeck processes (first-order filtered white noise), generated exactly on
their own time grid, in blocks (bounded memory), by the compiled kernels of
:mod:`semiactive.models.roads`, and interpolated linearly between grid points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from semiactive.core.errors import InputError, check_nonnegative, check_positive, check_seed
from semiactive.models.roads.base import Road, road_times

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

_BLOCK = 1 << 18
"""Grid values per block of a random road's stream (262 144: 262 s at ``dt_road = 1 ms``)."""
_BLOCKS_KEPT = 8
"""Blocks a random road keeps in memory (16 MB): a long run's road costs bounded memory."""


def _kernels() -> Any:
    """The compiled road kernels of :mod:`semiactive.models.roads` (imported at the first
    call: the package imports this module)."""
    from semiactive.models.roads.kernels import road_kernels

    return road_kernels()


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
        stream = self._stream
        if stream is None:
            stream = _OUStream(self.seed, self.rate, self.variance, self.dt_road)
            object.__setattr__(self, "_stream", stream)
        return stream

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
        t = road_times(t)
        flat = np.ascontiguousarray(t.ravel())
        if flat.size == 0:
            return np.zeros(t.shape)
        s_lo = (float(flat.min()) - self.t_start) / self.dt_road
        s_hi = (float(flat.max()) - self.t_start) / self.dt_road
        lo = max(0, int(np.floor(s_lo)))
        hi = max(lo + 1, int(np.floor(s_hi)) + 1)
        z = self._grid().span(lo, hi)
        return _kernels().interp_uniform(z, lo, flat, self.t_start, self.dt_road).reshape(t.shape)


def _ou_fields(obj: Any) -> None:
    """Validate and normalise the fields ``seed``, ``dt_road``, ``t_start`` of an OU road."""
    object.__setattr__(obj, "seed", check_seed("seed", obj.seed))
    object.__setattr__(obj, "dt_road", check_positive("dt_road", obj.dt_road))
    object.__setattr__(obj, "t_start", check_nonnegative("t_start", obj.t_start))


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
