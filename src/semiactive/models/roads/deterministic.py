"""Deterministic roads: the bump and the sine of the paper's tests (27)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from semiactive.core.errors import InputError, check_finite, check_nonnegative, check_positive
from semiactive.models.roads.base import Road, road_times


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
        t = road_times(t)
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
        t = road_times(t)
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
