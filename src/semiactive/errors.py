"""Exceptions and the one place where input values are checked.

Every public constructor validates its arguments through the helpers below, so a bad value
always raises :class:`InputError` with a message that names the field and the value. The
command-line interface turns :class:`InputError` into exit status 2 and one line on stderr.
"""

from __future__ import annotations

import math

__all__ = ["InputError", "check_positive", "check_nonnegative", "check_finite"]


class InputError(ValueError):
    """A user-supplied value, file or option is not acceptable (one-line message)."""


def check_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InputError` if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}")
    return x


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
