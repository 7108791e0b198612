"""The road interface (:class:`Road`) and what every kind of road shares."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from semiactive.core.errors import InputError


class Road:
    """Base class of the road profiles: ``d(t)`` [m] under the tyre at time ``t`` [s]."""

    name: ClassVar[str] = "road"
    """A short name (a road file's is its file name)."""

    def profile(self, t: ArrayLike) -> np.ndarray:
        """Road displacement ``d(t)`` [m] at the times ``t`` [s] (same shape as ``t``)."""
        raise NotImplementedError

    def to_config(self) -> dict[str, Any]:
        """JSON-serialisable parameters, key ``"road"`` = :attr:`name`."""
        raise NotImplementedError

    def stages(self) -> dict[str, tuple[float, float]]:
        """Named time windows ``{name: (t_from, t_to)}`` [s]; none for this road."""
        return {}


def road_times(t: ArrayLike) -> np.ndarray:
    """``t`` as a float array, or :class:`InputError` if it holds non-finite values."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"road times must be numbers, got {t!r}"[:200]) from None
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise InputError(f"road times must be finite, got {bad!r}")
    return arr


def child_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent integer seeds from ``np.random.SeedSequence(seed).spawn(n)``."""
    children = np.random.SeedSequence(seed).spawn(n)
    return [int(c.generate_state(1, dtype=np.uint64)[0]) for c in children]
