"""The range a damper model was fitted on, and the warning when a run leaves it.

A damper model identified from rig tests is trusted where those tests were: at other strokes,
velocities, frequencies or currents it extrapolates, and models that fit the tests equally
well can part there (on the UTFSM tests the ranking of the models reverses between the 25 mm
and the 10 mm tests). So every parameter file ``semiactive identify`` writes records its
**fit envelope** (:class:`FitEnvelope`, the ``[envelope]`` table), and a run that drives the
damper outside it warns once (:class:`~semiactive.core.errors.EnvelopeWarning`, with the
numbers).

The motion of a test or of a run's damper (:func:`motion_of`):

* **amplitude** [m]: half its peak-to-peak stroke;
* **velocity** [m/s]: its largest ``|rod velocity|``;
* **frequency** [Hz]: the rate of its upward crossings of mid-stroke, with a little hysteresis
  (NaN with fewer than two: a bump has no frequency), as :func:`stroke_frequency`;
* **voltage** [V]: the range of the voltage at the coil.

The envelope holds, for each, the smallest and the largest over the fitted tests. A quantity
is outside when it is below ``smallest / ENVELOPE_MARGIN`` or above ``largest *
ENVELOPE_MARGIN`` (:data:`ENVELOPE_MARGIN` = 1.25: 25 % beyond the tests, an unknown
frequency never); for the voltage only the run's range counts. The warning is given once per
envelope and quantity in a process (:func:`forget_envelope_warnings` starts again: each
command of the command line does).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from semiactive.core.errors import EnvelopeWarning, InputError

__all__ = [
    "ENVELOPE_MARGIN",
    "ENVELOPE_QUANTITIES",
    "FitEnvelope",
    "Motion",
    "envelope_of",
    "envelope_warning",
    "forget_envelope_warnings",
    "motion_of",
    "outside_envelope",
    "stroke_frequency",
    "CROSSING_BAND",
    "warn_outside_envelope",
]

ENVELOPE_MARGIN = 1.25
"""How far beyond the fitted range a quantity may go before a run warns: below ``smallest /
1.25`` or above ``largest * 1.25``."""

ENVELOPE_QUANTITIES = {
    "amplitude": ("stroke amplitude", "mm", 1e3),
    "velocity": ("peak rod velocity", "m/s", 1.0),
    "frequency": ("stroke frequency", "Hz", 1.0),
    "voltage": ("voltage", "V", 1.0),
}
"""The quantities of an envelope: the name a warning gives, the unit it prints and the factor
from SI to it."""


CROSSING_BAND = 0.1
"""The hysteresis of :func:`stroke_frequency`, as a fraction of half the stroke's range."""


def stroke_frequency(x: np.ndarray, t: np.ndarray) -> float:
    """Cycles per second [Hz] of a stroke ``x`` sampled at ``t``: the rate of its upward
    crossings of mid-stroke (``(max + min) / 2``), each counted where the stroke first rises
    above the band of :data:`CROSSING_BAND` times half its range around mid-stroke after it was
    below it (so noise or a ripple near mid-stroke is not counted as cycles); NaN with fewer
    than two crossings."""
    x = np.asarray(x, dtype=float)
    half = 0.5 * (float(np.max(x)) - float(np.min(x)))
    mid = x - (float(np.min(x)) + half)
    side = np.where(mid > CROSSING_BAND * half, 1, np.where(mid < -CROSSING_BAND * half, -1, 0))
    at = np.flatnonzero(side)  # the samples outside the band, and on which side
    up = at[1:][(side[at[:-1]] < 0) & (side[at[1:]] > 0)]
    if half == 0.0 or up.size < 2:
        return math.nan
    return float((up.size - 1) / (t[up[-1]] - t[up[0]]))


@dataclass(frozen=True)
class Motion:
    """The motion of one rig test or one damper of a run (see the module docstring).

    Attributes
    ----------
    amplitude : float
        Half the peak-to-peak stroke [m].
    velocity : float
        Largest ``|rod velocity|`` [m/s].
    frequency : float
        Upward mid-stroke crossings per second [Hz] (NaN: fewer than two).
    voltage : (float, float)
        Smallest and largest voltage at the coil [V].
    """

    amplitude: float
    velocity: float
    frequency: float
    voltage: tuple[float, float]


def motion_of(x, x_dot, t, v) -> Motion:
    """The :class:`Motion` of stroke ``x`` [m], rod velocity ``x_dot`` [m/s] and voltage ``v``
    [V] sampled at ``t`` [s]."""
    x, x_dot, v = (np.asarray(a, dtype=float) for a in (x, x_dot, v))
    if x.size < 2 or not (np.all(np.isfinite(x)) and np.all(np.isfinite(x_dot))):
        raise InputError("a motion needs two or more finite samples of stroke and velocity")
    return Motion(float(np.ptp(x)) / 2, float(np.max(np.abs(x_dot))),
                  stroke_frequency(x, np.asarray(t, dtype=float)),
                  (float(np.min(v)), float(np.max(v))))  # fmt: skip


@dataclass(frozen=True)
class FitEnvelope:
    """The range of the rig tests a damper model was fitted on (SI units): for each quantity
    of :class:`Motion` the smallest and the largest over the tests (the voltage: over all
    their samples), and where they came from.

    Attributes
    ----------
    amplitude_m, velocity_m_s, frequency_hz, voltage_v : (float, float)
        Stroke amplitude [m], peak rod velocity [m/s], stroke frequency [Hz] and voltage [V].
    tests : int
        How many tests.
    source : str
        What they were (e.g. ``"dataset utfsm"``); shown in the warning.
    """

    amplitude_m: tuple[float, float]
    velocity_m_s: tuple[float, float]
    frequency_hz: tuple[float, float]
    voltage_v: tuple[float, float]
    tests: int
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("amplitude_m", "velocity_m_s", "frequency_hz", "voltage_v"):
            value = getattr(self, name)
            try:
                lo, hi = (float(b) for b in value)
            except (TypeError, ValueError):
                raise InputError(f"envelope {name} must be [smallest, largest], got "
                                 f"{value!r}") from None  # fmt: skip
            least = -math.inf if name == "voltage_v" else 0.0  # (a coil may be driven both ways)
            if not (math.isnan(lo) and math.isnan(hi)) and not least <= lo <= hi < math.inf:
                raise InputError(f"envelope {name} must be {least:g} <= smallest <= largest < "
                                 f"inf, got [{lo!r}, {hi!r}]")  # fmt: skip
            object.__setattr__(self, name, (lo, hi))
        if isinstance(self.tests, bool) or not isinstance(self.tests, int) or self.tests < 1:
            raise InputError(f"envelope tests must be an int >= 1, got {self.tests!r}")

    def range_of(self, quantity: str) -> tuple[float, float]:
        """The fitted range of a quantity of :data:`ENVELOPE_QUANTITIES` (SI units)."""
        return {"amplitude": self.amplitude_m, "velocity": self.velocity_m_s,
                "frequency": self.frequency_hz, "voltage": self.voltage_v}[quantity]  # fmt: skip

    def to_dict(self) -> dict:
        """The ``[envelope]`` table of a parameter file."""
        return {"amplitude_m": list(self.amplitude_m), "velocity_m_s": list(self.velocity_m_s),
                "frequency_hz": list(self.frequency_hz), "voltage_v": list(self.voltage_v),
                "tests": self.tests, "source": self.source,
                "margin": ENVELOPE_MARGIN}  # fmt: skip

    @classmethod
    def from_dict(cls, d: dict, source: str = "envelope") -> FitEnvelope:
        """The envelope of an ``[envelope]`` table (``margin`` is informative: the threshold
        is always :data:`ENVELOPE_MARGIN`)."""
        keys = ("amplitude_m", "velocity_m_s", "frequency_hz", "voltage_v", "tests")
        missing = [k for k in keys if k not in d]
        bad = sorted(set(d) - {*keys, "source", "margin"})
        if missing or bad:
            what = f"missing key(s) {', '.join(missing)}" if missing else f"unknown key(s) {bad}"
            raise InputError(f"{source}: {what}")
        try:
            return cls(**{k: d[k] for k in keys}, source=str(d.get("source", "")))
        except InputError as exc:
            raise InputError(f"{source}: {exc}") from None


def envelope_of(motions, source: str = "") -> FitEnvelope:
    """The :class:`FitEnvelope` of the tests whose motions are ``motions`` (a frequency is
    unknown, NaN, when any test's is)."""
    motions = list(motions)
    if not motions:
        raise InputError("an envelope needs at least one test")

    def span(values):
        a = np.array(values, dtype=float)
        return (math.nan, math.nan) if np.any(np.isnan(a)) else (float(a.min()), float(a.max()))

    return FitEnvelope(span([m.amplitude for m in motions]), span([m.velocity for m in motions]),
                       span([m.frequency for m in motions]),
                       (min(m.voltage[0] for m in motions), max(m.voltage[1] for m in motions)),
                       len(motions), source)  # fmt: skip


def outside_envelope(envelope: FitEnvelope, motion: Motion) -> dict[str, tuple[float, str]]:
    """The quantities of ``motion`` outside ``envelope`` (beyond :data:`ENVELOPE_MARGIN`), by
    quantity: how far beyond the threshold (the ratio, > 1) and one phrase with the value and
    the fitted range."""
    out = {}
    for q, (label, unit, k) in ENVELOPE_QUANTITIES.items():
        lo, hi = envelope.range_of(q)
        if math.isnan(lo):
            continue
        low, high = motion.voltage if q == "voltage" else (getattr(motion, q),) * 2
        if math.isnan(low):
            continue
        over = high / (hi * ENVELOPE_MARGIN) if hi > 0.0 else (math.inf if high > 0.0 else 0.0)
        under = lo / ENVELOPE_MARGIN / low if low > 0.0 else (math.inf if lo > 0.0 else 0.0)
        if max(over, under) > 1.0:
            value = high if over >= under else low
            out[q] = (
                max(over, under),
                f"{label} {k * value:.3g} {unit} (fitted {k * lo:.3g}-{k * hi:.3g} {unit})",
            )
    return out


_WARNED: set[tuple[FitEnvelope, str]] = set()


def forget_envelope_warnings() -> None:
    """Let every envelope warn again (as at the start of a process). Python's own filters
    still apply: with its ``"default"`` action a message already shown from the same line is
    not shown again unless inside ``warnings.catch_warnings()`` (as each command of the
    command line runs)."""
    _WARNED.clear()


def warn_outside_envelope(envelope: FitEnvelope | None, motions, what: str,
                          stacklevel: int = 2) -> dict[str, str]:  # fmt: skip
    """Warn (:class:`~semiactive.core.errors.EnvelopeWarning`, one line) when any of
    ``motions`` leaves ``envelope``, once per envelope and quantity; ``what`` names the run
    (e.g. ``"simulate"``); ``stacklevel`` counts from the caller (1: the caller's line).
    Returns the phrases of the quantities outside (of the motion furthest out), warned now or
    before; ``None`` envelope: nothing to check."""
    if envelope is None:
        return {}
    worst: dict[str, tuple[float, str]] = {}
    for motion in motions:
        for q, (ratio, phrase) in outside_envelope(envelope, motion).items():
            if q not in worst or ratio > worst[q][0]:
                worst[q] = (ratio, phrase)
    found = {q: phrase for q, (_, phrase) in worst.items()}
    new = {q: p for q, p in found.items() if (envelope, q) not in _WARNED}
    if new:
        _WARNED.update((envelope, q) for q in new)
        warnings.warn(envelope_warning(what, envelope.source, new), stacklevel=stacklevel + 1)
    return found


def envelope_warning(what: str, source: str, phrases: dict[str, str]) -> EnvelopeWarning:
    """The :class:`~semiactive.core.errors.EnvelopeWarning` of :func:`warn_outside_envelope`
    for the quantities of ``phrases`` (quantity -> phrase; kept on the warning as
    ``phrases``, with ``what`` and ``source``, so that a sweep's client can give again the
    part of a worker's warning it has not given yet)."""
    src = f" ({source})" if source else ""
    w = EnvelopeWarning(
        f"{what}: the damper is driven outside the range it was fitted on{src}: "
        + "; ".join(phrases.values())
        + f"; more than {100 * (ENVELOPE_MARGIN - 1):.0f} % outside the tests' range its "
        "force is an extrapolation"
    )
    w.what, w.source, w.phrases = what, source, dict(phrases)
    return w
