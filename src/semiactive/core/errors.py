"""Exceptions (bad input; how a run ended) and the one place where input values are checked.

Every public constructor validates its arguments through the helpers below, so a bad value
always raises :class:`InputError` with a message that names the field and the value. The
command-line interface turns :class:`InputError` into exit status 2 and one line on stderr.
"""

from __future__ import annotations

import math
import numbers
from enum import IntEnum

__all__ = [
    "CacheWarning",
    "EnvelopeWarning",
    "InputError",
    "Outcome",
    "SimulationError",
    "check_positive",
    "check_nonnegative",
    "check_finite",
    "check_seed",
]


class InputError(ValueError):
    """A user-supplied value, file or option is not acceptable (one-line message)."""


class CacheWarning(UserWarning):
    """The on-disk cache of compiled code could not be read or written (the code is compiled
    in memory instead: slower, never wrong)."""


class EnvelopeWarning(UserWarning):
    """A run drives a damper model outside the range of the rig tests it was fitted on (its
    force there is an extrapolation): see :mod:`semiactive.models.envelope`. ``phrases`` says
    what is outside, by quantity (``"velocity"``, ...); ``what`` names the run and ``source``
    the fitted tests."""

    what: str = ""
    source: str = ""
    phrases: dict[str, str] = {}


class Outcome(IntEnum):
    """How a run ended."""

    SUCCESS = 0
    STROKE_BOUND = 1
    """A damper stroke left ``+-STROKE_BOUND``."""
    TYRE_BOUND = 2
    """A tyre deflection left ``+-TYRE_DEFLECTION_BOUND``."""
    VELOCITY_BOUND = 3
    """A coordinate's velocity left its bound."""
    NONFINITE_STATE = 4
    """A coordinate or its velocity became NaN or infinite (checked before the bounds)."""
    NONFINITE_COMMAND = 5
    """The controller returned a NaN or infinite voltage."""
    STEP_TOO_LARGE = 6
    """``dt`` is beyond the scheme's stable range for this vehicle and damper (checked first)."""
    SOLVER_FAILED = 7
    """The optimiser of the offline bound (IPOPT) stopped without a solution (its status is in
    the message)."""


class SimulationError(RuntimeError):
    """A run that failed: what happened, when, and what to try (one line).

    Attributes
    ----------
    outcome : Outcome
    t : float or None
        Time of the failure [s] (``None`` for a failure found before the run).
    result : SimulationResult or None
        What was recorded up to the failure (``None`` if the run did not start).
    """

    def __init__(self, outcome: Outcome, message: str, t: float | None = None, result=None):
        super().__init__(message)
        self.outcome = Outcome(outcome)
        self.t = t
        self.result = result

    def __reduce__(self):
        """Pickled without ``result`` (a worker process's failure reaches its parent whole)."""
        return type(self), (self.outcome, str(self), self.t)


def check_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InputError` if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}")
    return x


def check_seed(name: str, value) -> int:
    """Return ``int(value)`` or raise :class:`InputError` unless it is an integer >= 0 (a
    Python or NumPy integer, not a bool)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise InputError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def check_positive(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InputError` unless it is finite and > 0."""
    x = check_finite(name, value)
    if x <= 0.0:
        raise InputError(f"{name} must be > 0, got {value!r}")
    return x


def check_nonnegative(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InputError` unless it is finite and >= 0."""
    x = check_finite(name, value)
    if x < 0.0:
        raise InputError(f"{name} must be >= 0, got {value!r}")
    return x
