"""The paper's whole road timeline (27): adaptation on a random road, then the tests."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from semiactive.core.errors import InputError, check_nonnegative, check_seed
from semiactive.models.roads.base import Road, child_seeds, road_times
from semiactive.models.roads.random import FilteredWhiteNoiseRoad, ISO8608Road

PAPER_DURATION = 22.0
"""Length of the paper's road timeline (27) [s]."""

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
        s_adapt, s_cgrade = child_seeds(seed, 2)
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

    def stage_road(self, stage: str) -> Road:
        """The road of one test stage of (27) on its own, from ``t = 0`` (the stage's start)
        and from rest: ``"bump"`` (:class:`BumpRoad` at 0 s), ``"sine"`` (:class:`SineRoad`
        on 0-2.5 s) or ``"cgrade"`` (this timeline's C-grade realisation, started at 0 s
        instead of :attr:`T_CGRADE`: ``stage_road("cgrade").profile(t)`` is ``profile(19 +
        t)``). Run it for the stage's length (:meth:`stages`)."""
        from dataclasses import replace

        from semiactive.models.roads.deterministic import BumpRoad, SineRoad

        if stage == "bump":
            return BumpRoad(height=0.02, duration=self.T_BUMP_END - self.T_ADAPT_END, t_start=0.0)
        if stage == "sine":
            return SineRoad(amplitude=0.006, frequency=2.0, t_start=0.0,
                            t_end=self.T_SINE_END - self.T_SINE)  # fmt: skip
        if stage == "cgrade":  # (a frozen dataclass with a t_start field)
            cgrade: Any = self._cgrade
            return replace(cgrade, t_start=0.0)
        raise InputError(f"stage_road: the test stages are 'bump', 'sine' and 'cgrade', got "
                         f"{stage!r}")  # fmt: skip

    def profile(self, t: ArrayLike) -> np.ndarray:
        """The paper's road (27) [m] at the times ``t`` [s]; 0 for ``t <= 0``."""
        t = road_times(t)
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
