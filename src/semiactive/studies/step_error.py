"""Converged numbers, or a flag: the step-error estimate every study reports.

A study repeats a sample of its runs with the integration step halved and the controllers'
period unchanged (they decide at the same instants and hold each command as long; only the
physics is integrated finer) and reports, per controller, road (or stage) and index, the
largest relative change over the runs repeated::

    change = |I(dt / 2) - I(dt)| / |I(dt)|        (0 where both are 0, inf where only I(dt) is)

(0 where the two differ by :data:`ROUNDING_FLOOR`, 1e-12 in SI units, or less: the rounding of
an index that is zero in exact arithmetic).

A change above the tolerance (:data:`STEP_TOLERANCE`, 0.5 %) flags that index in the study's
tables, report and JSON: its digits beyond that are the step's as much as the car's and the
law's. An index that is undefined (NaN) in either run is not compared. Halving the step is
an estimate of the error, not a bound: a switching law whose decisions sit on the switching
surface (two-state skyhook with a stuck damper) can flip a decision at any step, and its
indices converge in jumps rather than smoothly.

The same-period rule matters: halving ``dt`` together with the period would also change how
often the controller decides, which is a different law, not a finer integration of the same
one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from semiactive.core.errors import InputError, SimulationError
from semiactive.studies.scaffold import RunKey, StudyRuns

__all__ = ["STEP_MARK", "STEP_TOLERANCE", "LoopSettings", "StepError", "check_tolerance",
           "estimate_step_error", "first_seeds", "relative_change"]  # fmt: skip

T = TypeVar("T")

STEP_TOLERANCE = 0.005
"""Relative change of an index, integration step halved, above which it is flagged."""
ROUNDING_FLOOR = 1e-12
"""[SI units] A change smaller than this is no change (0): an index that is zero in exact
arithmetic (a symmetric car's roll on identical tracks, 1e-17 rad/s^2) moves by its rounding,
which is no step error. No index the studies report is meaningful at this size."""
STEP_MARK = "†"
"""What follows a flagged index in the studies' tables and reports."""


def check_tolerance(value: Any, name: str = "step_tolerance") -> float:
    """``value`` as a float, or :class:`InputError` unless it is a number in (0, 1)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < 1:
        raise InputError(f"{name} must be a fraction between 0 and 1 (0.005 = 0.5 %), got "
                         f"{value!r}")  # fmt: skip
    return float(value)


@dataclass(frozen=True, kw_only=True)
class LoopSettings:
    """The control loop and the step check every study's configuration shares (a base of the
    configurations, whose ``dt`` [s] is the integration step).

    Attributes
    ----------
    control_dt : float, optional
        The controllers' period [s], a whole multiple of ``dt``: they read the measurements and
        decide every ``control_dt``, the command held until the next decision (default ``dt``).
    delay : float
        From a decision to its command at the damper [s], a whole multiple of ``dt`` (0: none).
    step_check : bool
        Repeat a sample of the runs at ``dt / 2`` with the same period and flag the indices that
        change by more than ``step_tolerance`` (:func:`estimate_step_error`).
    step_tolerance : float
        The flag's threshold, a fraction (default :data:`STEP_TOLERANCE`, 0.5 %).
    """

    control_dt: float | None = None
    delay: float = 0.0
    step_check: bool = True
    step_tolerance: float = STEP_TOLERANCE
    LOOP_FIELDS: ClassVar[tuple[str, ...]] = ("control_dt", "delay", "step_check",
                                              "step_tolerance")  # fmt: skip
    if TYPE_CHECKING:  # the configuration's own field (not one of these)
        dt: float

    @property
    def control_period(self) -> float:
        """The controllers' period [s]: ``control_dt``, or ``dt``."""
        return self.dt if self.control_dt is None else float(self.control_dt)

    def check_loop(self, duration: float) -> tuple[int, int]:
        """The period and the delay in whole steps ``dt`` (for runs of ``duration`` [s]), or
        :class:`InputError` in one line."""
        from semiactive.sim.timegrid import control_steps

        if not isinstance(self.step_check, bool):
            raise InputError(f"step_check must be true or false, got {self.step_check!r}")
        object.__setattr__(self, "step_tolerance", check_tolerance(self.step_tolerance))
        return control_steps(self.dt, self.control_dt, self.delay, duration)

    def loop(self, half: bool = False) -> dict[str, Any]:
        """``dt``, ``control_dt`` and ``delay`` for :func:`~semiactive.sim.engine.simulate`: the
        study's, or with ``half`` the step check's (``dt / 2``, the same period)."""
        dt = float(self.dt)
        if half:
            return {"dt": dt / 2, "control_dt": self.control_period, "delay": self.delay}
        return {"dt": dt, "control_dt": self.control_dt, "delay": self.delay}


def relative_change(coarse: float, fine: float, floor: float = 0.0) -> float:
    """``|fine - coarse| / |coarse|``: 0 where they differ by ``floor`` or less (equal ones, 0
    included), ``inf`` where only ``coarse`` is 0, NaN where either is not finite."""
    if not (math.isfinite(coarse) and math.isfinite(fine)):
        return math.nan
    if abs(fine - coarse) <= floor:
        return 0.0
    if coarse == 0.0:
        return math.inf
    return abs(fine - coarse) / abs(coarse)


@dataclass
class StepError:
    """A study's step-error estimate (see the module docstring).

    Attributes
    ----------
    dt : float
        The study's integration step [s]; the repeats ran at ``dt / 2``.
    control_dt : float
        The controllers' period [s], the same in both.
    tolerance : float
        A change above it is flagged (a fraction: 0.005 = 0.5 %).
    runs : list of RunKey
        The runs repeated (those that failed at ``dt / 2`` included).
    change : dict
        ``change[controller][group][index]`` = the largest change over the runs repeated
        (``group``: the road or the stage the index is of).
    failures : dict
        ``"controller on road (seed s)"`` -> why its repeat failed (one line).
    """

    dt: float
    control_dt: float
    tolerance: float = STEP_TOLERANCE
    runs: list[RunKey] = field(default_factory=list)
    change: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)

    def add(self, controller: str, coarse: Mapping[str, Mapping[str, float]],
            fine: Mapping[str, Mapping[str, float]]) -> None:  # fmt: skip
        """Compare one run's indices at ``dt`` with its repeat's (``[group][index]``), keeping
        the largest change of each index."""
        by_group = self.change.setdefault(controller, {})
        for group, row in coarse.items():
            cell = by_group.setdefault(group, {})
            for index, value in row.items():
                c = relative_change(float(value), float(fine[group][index]), ROUNDING_FLOOR)
                if not math.isnan(c) and not cell.get(index, -1.0) >= c:
                    cell[index] = c

    def flagged(self, controller: str, group: str, index: str) -> bool:
        """Whether that index changed by more than :attr:`tolerance`."""
        c = self.change.get(controller, {}).get(group, {}).get(index)
        return c is not None and c > self.tolerance

    def mark(self, controller: str, group: str, index: str) -> str:
        """``" †"`` (:data:`STEP_MARK`) after a flagged index in a table, else ``""``."""
        return f" {STEP_MARK}" if self.flagged(controller, group, index) else ""

    def failure_lines(self) -> list[str]:
        """A report's bullet per repeat that failed, with why."""
        return [f"- {k}: failed at dt / 2: {why}" for k, why in self.failures.items()]

    def flags(self) -> list[tuple[str, str, str, float]]:
        """``(controller, group, index, change)`` of every flagged index, largest first."""
        out = [(ctrl, g, k, c) for ctrl, by in self.change.items() for g, row in by.items()
               for k, c in row.items() if c > self.tolerance]  # fmt: skip
        return sorted(out, key=lambda f: -f[3])

    def worst(self) -> dict[str, dict[str, float]]:
        """``worst[controller][index]``: the largest change of each index over the groups."""
        out: dict[str, dict[str, float]] = {}
        for ctrl, by in self.change.items():
            cell = out.setdefault(ctrl, {})
            for row in by.values():
                for k, c in row.items():
                    cell[k] = max(c, cell.get(k, 0.0))
        return out

    def advice(self, dt_option: str = "--dt", control_option: str = "--control-dt") -> str:
        """One line: nothing flagged, or how many indices are and how to converge them."""
        flags = self.flags()
        n = len(self.runs) - len(self.failures)
        if not flags:
            return (f"no index changes by more than {100 * self.tolerance:g} % with dt halved "
                    f"to {self.dt / 2:g} s ({n} runs repeated)")  # fmt: skip
        ctrl, group, index, c = flags[0]
        return (f"{len(flags)} index(es) change by more than "
                f"{100 * self.tolerance:g} % with dt halved (worst: {ctrl} {index} on {group}, "
                f"{100 * c:.3g} %), flagged; for converged numbers run with {dt_option} "
                f"{self.dt / 2:g} {control_option} {self.control_dt:g} (the same decisions, "
                "finer physics) and check again")  # fmt: skip

    def sentence(self, mark: str = STEP_MARK, dt_option: str = "--dt",
                 control_option: str = "--control-dt") -> str:  # fmt: skip
        """The step check in one sentence for a report: the verdict (:meth:`advice`) and, where
        an index is flagged, what ``mark`` marks."""
        what = (f" ({mark} marks an index that changes by more than {100 * self.tolerance:g} %)"
                if self.flags() else "")  # fmt: skip
        return f"Step check{what}: {self.advice(dt_option, control_option)}."

    def to_dict(self) -> dict:
        """The JSON-ready estimate (``inf`` where an index was 0 and is not at ``dt / 2``:
        :func:`~semiactive.io.files.strict_json` gives it a reason)."""
        return {
            "dt": self.dt,
            "dt_repeat": self.dt / 2,
            "control_dt": self.control_dt,
            "tolerance": self.tolerance,
            "runs": [
                {"controller": k.controller, "road": k.road, "seed": k.seed} for k in self.runs
            ],  # fmt: skip
            "change": self.change,
            "flagged": [
                {"controller": c, "group": g, "index": k, "change": v}
                for c, g, k, v in self.flags()
            ],  # fmt: skip
            "failures": self.failures,
        }


def first_seeds(done: StudyRuns[Any]) -> list[RunKey]:
    """The sample of runs repeated by default: of each controller on each road, the successful
    run of the smallest seed."""
    best: dict[tuple[str, str], RunKey] = {}
    for key in done.order:
        if key in done.ok:
            at = (key.controller, key.road)
            if at not in best or key.seed < best[at].seed:
                best[at] = key
    return [k for k in done.order if best.get((k.controller, k.road)) == k]


def estimate_step_error(done: StudyRuns[T], controllers: Mapping[str, Any],
                        rerun: Callable[[Any, Any, RunKey], T],
                        indices: Callable[[T, RunKey], Mapping[str, Mapping[str, float]]], *,
                        dt: float, control_dt: float, make_road: Callable[[str, int], Any],
                        sample: Callable[[StudyRuns[T]], list[RunKey]] = first_seeds,
                        tolerance: float = STEP_TOLERANCE,
                        on_run: Callable[[RunKey], None] | None = None) -> StepError:  # fmt: skip
    """Repeat ``sample(done)`` with ``rerun(controller, road, key)`` (the study's run at
    ``dt / 2`` and the period ``control_dt``; the road from ``make_road(road, seed)``) and
    compare ``indices(value, key)`` (``[group][index]``) of each repeat with the run's. A
    repeat that raises :class:`~semiactive.core.errors.SimulationError` is recorded in
    ``failures``, not compared. ``on_run(key)`` is told as each repeat starts."""
    out = StepError(dt=dt, control_dt=control_dt, tolerance=check_tolerance(tolerance))
    for key in sample(done):
        if on_run is not None:
            on_run(key)
        out.runs.append(key)
        try:
            fine = rerun(controllers[key.controller], make_road(key.road, key.seed), key)
        except SimulationError as exc:
            out.failures[f"{key.controller} on {key.road} (seed {key.seed})"] = (
                str(exc).replace("\n", " "))  # fmt: skip
            continue
        out.add(key.controller, indices(done.ok[key], key), indices(fine, key))
    return out
