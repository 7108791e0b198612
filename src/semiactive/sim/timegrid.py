"""The time grid of a run: its number of steps and its recording stride, checked before
anything is compiled (so that a bad ``--duration`` or ``--record-dt`` is reported at once).

The engine (:func:`semiactive.simulate`) and the command line both use :func:`time_grid`.
"""

from __future__ import annotations

import math

from semiactive.core.errors import InputError, check_positive

__all__ = ["MAX_RECORD_SAMPLES", "MAX_STEPS", "check_road_durations", "check_whole_steps",
           "control_steps", "is_whole_steps", "time_grid", "whole_steps"]  # fmt: skip

MAX_STEPS = 50_000_000
"""Largest number of steps of one run (e.g. 5000 s at dt = 1e-4 s)."""
MAX_RECORD_SAMPLES = 1_000_000
"""Default largest number of recorded samples (100 s at dt = 1e-4 s); longer runs are thinned
to a whole multiple of ``dt`` with a note. About 10 to 35 signals, so at most about 300 MB."""


def _steps(duration: float, dt: float) -> tuple[int, bool]:
    """The nearest whole number of steps ``dt`` in ``duration``, and whether it is exact (to
    1e-9 of a step)."""
    x = duration / dt
    n = int(round(x))
    return n, abs(x - n) <= 1e-9 * max(1.0, x)


def is_whole_steps(duration: float, dt: float) -> bool:
    """Whether ``duration`` [s] is a whole number of steps ``dt`` [s] (to 1e-9 of a step)."""
    return _steps(duration, dt)[1]


def whole_steps(duration: float, dt: float) -> float:
    """``duration`` [s] down to a whole number of steps ``dt`` [s] (unchanged if it is one;
    rounded to 12 significant digits, so that 1234 steps of 1e-4 s are 0.1234 s)."""
    n, exact = _steps(duration, dt)
    return duration if exact else float(f"{math.floor(duration / dt) * dt:.12g}")


def check_whole_steps(name: str, duration: float, dt: float) -> None:
    """Raise :class:`InputError` unless ``duration`` [s] is a whole number of steps ``dt``
    [s], naming the two nearest durations that are."""
    n, exact = _steps(duration, dt)
    if not exact:
        lo = math.floor(duration / dt)
        near = " or ".join(f"{k * dt:.10g} s" for k in (lo, lo + 1) if k > 0)
        raise InputError(f"{name} {duration:g} s is not a whole number of steps dt = {dt:g} s "
                         f"({duration / dt:.10g} steps): choose {near}, or another "
                         "dt")  # fmt: skip


def check_road_durations(roads, duration: float, dt: float) -> None:
    """:class:`InputError` unless every road of a study runs a whole number of steps ``dt``
    [s]: ``"paper"`` its 22 s timeline, the others ``duration`` [s] (``--duration``)."""
    from semiactive.models.roads import PAPER_DURATION

    check_whole_steps("--duration", duration, dt)
    if "paper" in roads:
        check_whole_steps("the paper road's", PAPER_DURATION, dt)


def time_grid(duration: float, dt: float, record_dt: float | None = None,
              max_samples: int = MAX_RECORD_SAMPLES) -> tuple[int, int, list[str]]:  # fmt: skip
    """Steps ``n`` of a run of ``duration`` [s] at the step ``dt`` [s], the recording stride
    (every ``stride`` steps: ``record_dt``, a whole multiple of ``dt``, or by default every step
    up to ``max_samples`` samples, then thinned), and notes on the thinning.

    Raises
    ------
    InputError
        Non-positive or non-finite values, a run shorter than one step or longer than
        :data:`MAX_STEPS`, ``record_dt`` not a whole multiple of ``dt`` or longer than the run,
        or more than ``max_samples`` recorded samples. A ``duration`` that is not a whole
        number of steps is run to the nearest whole step, with a note.
    """
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    n, exact = _steps(duration, dt)
    if n < 1:
        raise InputError(f"duration {duration} s is shorter than one step dt = {dt} s")
    if n > MAX_STEPS:
        raise InputError(f"duration/dt = {n} steps is too many (limit {MAX_STEPS:.0e}); "
                         "increase dt")  # fmt: skip
    notes: list[str] = []
    if not exact:
        notes.append(f"the run is {n} whole steps of dt = {dt:g} s: {n * dt:.10g} s, not the "
                     f"{duration:g} s asked for")  # fmt: skip
    if record_dt is None:
        stride = max(1, math.ceil((n + 1) / max_samples))
        if stride > 1:
            notes.append(f"the record is thinned to every {stride} steps (record_dt = "
                         f"{stride * dt:g} s) to keep at most {max_samples} samples; the "
                         "indices use every step")  # fmt: skip
    else:
        record_dt = check_positive("record_dt", record_dt)
        stride = int(round(record_dt / dt))
        if stride < 1 or not math.isclose(stride * dt, record_dt, rel_tol=1e-9):
            raise InputError(f"record_dt = {record_dt:g} s must be a whole multiple of "
                             f"dt = {dt:g} s")  # fmt: skip
        if stride > n:
            raise InputError(f"record_dt = {record_dt:g} s is longer than the run ({n * dt:g} "
                             "s): it would record the initial state only")  # fmt: skip
    n_rec = n // stride + 1
    if n_rec > max_samples:
        raise InputError(f"record_dt = {stride * dt:g} s would record {n_rec} samples (limit "
                         f"{max_samples}); choose record_dt >= "
                         f"{math.ceil((n + 1) / max_samples) * dt:g} s")  # fmt: skip
    return n, stride, notes


def control_steps(dt: float, control_dt: float | None, delay: float,
                  duration: float | None = None) -> tuple[int, int]:  # fmt: skip
    """The control period and the command's delay in whole steps ``dt`` [s]: ``control_dt``
    [s] (default ``dt``) a positive whole multiple of ``dt``, ``delay`` [s] a whole multiple of
    ``dt`` (0: none), ``>= 0`` and, given a ``duration`` [s], shorter than the run.

    Raises
    ------
    InputError
        Any of those not so, in one line.

    Examples
    --------
    >>> control_steps(1e-4, 1e-3, 2e-4)
    (10, 2)
    """
    dt = check_positive("dt", dt)
    if control_dt is None:
        n_ctrl = 1
    else:
        control_dt = check_positive("control_dt", control_dt)
        n_ctrl, exact = _steps(control_dt, dt)
        if n_ctrl < 1 or not exact:
            raise InputError(f"control_dt = {control_dt:g} s must be a whole multiple of "
                             f"dt = {dt:g} s (1, 2, 3, ... steps)")  # fmt: skip
    if isinstance(delay, bool) or not isinstance(delay, int | float) or not math.isfinite(delay) \
            or delay < 0:  # fmt: skip
        raise InputError(f"delay must be a number of seconds >= 0, got {delay!r}")
    n_delay, exact = _steps(float(delay), dt)
    if not exact:
        raise InputError(f"delay = {delay:g} s must be a whole multiple of dt = {dt:g} s")
    if duration is not None and n_delay > 0 and n_delay * dt >= duration:
        raise InputError(f"delay = {delay:g} s is not shorter than the run ({duration:g} s): "
                         "no command would reach the damper")  # fmt: skip
    return n_ctrl, n_delay
