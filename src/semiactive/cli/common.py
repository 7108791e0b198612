"""What the commands share: exit statuses, help texts, messages, option parsing, progress.

Light by design (click only at import; tqdm when a bar is shown): the commands' help and their
bad-input errors are reached without numba, SciPy, matplotlib or python-control.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import IO, Any

import click

from semiactive.core.errors import InputError

EXIT_BAD_INPUT = 2
EXIT_SIMULATION_FAILED = 3
EXIT_INTERRUPTED = 130
LEGACY = {
    "simulate": frozenset({"timeseries.csv", "metrics.json", "config.json", "signals.png"}),
    "paper": frozenset({"results.json", "table3.md", "report.html",
                        *(f"fig{i}.png" for i in range(3, 10))}),
    "benchmark": frozenset(),
    "mismatch": frozenset(),
    "front": frozenset(),
    "maps": frozenset(),
}  # fmt: skip
"""What each command wrote before result folders had a manifest (such a folder is replaced)."""
ROAD_HELP = ("paper, paper-random, bump, sine, iso-A..iso-H, or FILE.csv (columns t and d, "
             "units optional: t[s],d[mm]).")  # fmt: skip
DAMPER_HELP = ("damper parameter file, any model (semiactive identify --out) [default: the "
               "package's LuGre damper, identified from the UTFSM tests]; the controllers "
               "built on the LuGre model (inverse (34), adaptive, the bound) need a lugre "
               "one.")  # fmt: skip


def echo(msg: str) -> None:
    """One message line on stderr (the results go to stdout)."""
    click.echo(msg, err=True)


def is_terminal(stream: Any) -> bool:
    """Whether ``stream`` is a terminal (False for anything without ``isatty``)."""
    return bool(getattr(stream, "isatty", lambda: False)())


def minutes(seconds: float) -> str:
    """``"40 s"``, ``"3 min"`` or ``"2.5 h"``: a duration for a person."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def names(option: str, value: str | None, what: str = "name") -> tuple[str, ...] | None:
    """A comma-separated option as a tuple (None if not given; at least one ``what``)."""
    if value is None:
        return None
    got = tuple(n.strip() for n in value.split(",") if n.strip())
    if not got:
        raise InputError(f"{option}: give at least one {what}")
    return got


def numbers(option: str, value: str | None) -> tuple[float, ...] | None:
    """A comma-separated option of numbers as a tuple (None if not given; at least one)."""
    got = names(option, value, "number")
    if got is None:
        return None
    try:
        return tuple(float(x) for x in got)
    except ValueError:
        raise InputError(f"{option}: numbers, got {value!r}") from None


def write_study(out_dir: str, command: str, files: dict[str, Any], md: str,
                seconds: float) -> None:  # fmt: skip
    """A study's result folder (:class:`~semiactive.io.files.ResultFolder`, replaced whole):
    ``files`` by name (a dict: strict JSON; str: text; bytes), then the report ``md`` on
    stdout and one line naming what was written."""
    from semiactive.io.files import ResultFolder

    with ResultFolder(out_dir, command, legacy=LEGACY[command]) as folder:
        for name, content in files.items():
            if isinstance(content, dict):
                folder.write_json(name, content)
            elif isinstance(content, str):
                folder.write_text(name, content)
            else:
                folder.write_bytes(name, content)
    click.echo(md)
    click.echo(f"wrote {folder.path}/: {', '.join(files)}, manifest.json in {seconds:.0f} s")


def name_options(*options: tuple[str, str, str | None]) -> dict[str, Any]:
    """``{key: names}`` of the comma-separated options given, from ``(key, option, value)``
    triples (an option not given is left out: the configuration's default)."""
    over: dict[str, Any] = {}
    for key, option, value in options:
        got = names(option, value)
        if got is not None:
            over[key] = got
    return over


def damper_option(damper_file: str | None) -> dict[str, Any]:
    """A study configuration's ``damper`` and ``damper_file`` from ``--damper FILE`` (nothing
    if not given: the configuration's default)."""
    if damper_file is None:
        return {}
    from semiactive.models.dampers import damper_for

    return {"damper": damper_for(damper_file, prefix="--damper"), "damper_file": damper_file}


def loop_options(dt_default: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """The options of a study's integration step, control loop and step check: ``--dt``
    (``dt_default``: its help's default), ``--control-dt``, ``--delay``,
    ``--step-check/--no-step-check`` and ``--step-tolerance`` (read by :func:`loop_over`)."""
    options = (
        click.option("--dt", type=float, default=None,
                     help=f"Integration step [s] [default: {dt_default}]."),
        click.option("--control-dt", type=float, default=None,
                     help="The controllers' period [s], a whole multiple of --dt: they decide "
                     "every control-dt and the command is held [default: the study's; a --dt "
                     "alone: --dt]."),
        click.option("--delay", type=float, default=None,
                     help="From a decision to its command at the damper [s], a whole multiple "
                     "of --dt [default: 0]."),
        click.option("--step-check/--no-step-check", default=None,
                     help="Repeat a sample of the runs at --dt / 2 (the same --control-dt) and "
                     "flag indices that change by more than --step-tolerance [default: on]."),
        click.option("--step-tolerance", type=float, default=None,
                     help="The step check's threshold, a fraction [default: 0.005 = 0.5 %]."),
    )  # fmt: skip

    def wrap(f: Callable[..., Any]) -> Callable[..., Any]:
        for option in reversed(options):
            f = option(f)
        return f

    return wrap


def loop_over(dt: float | None, control_dt: float | None, delay: float | None,
              step_check: bool | None, step_tolerance: float | None) -> dict[str, Any]:  # fmt: skip
    """A study configuration's overrides from :func:`loop_options` (an option not given is left
    out: the configuration's default)."""
    from semiactive.core.errors import check_positive

    over: dict[str, Any] = {}
    if dt is not None:
        over["dt"] = check_positive("--dt", dt)
    if control_dt is not None:
        over["control_dt"] = check_positive("--control-dt", control_dt)
    for key, value in (("delay", delay), ("step_check", step_check),
                       ("step_tolerance", step_tolerance)):  # fmt: skip
        if value is not None:
            over[key] = value
    return over


def tqdm_bar(stream: IO[str], **kw: Any) -> Any:
    """A tqdm bar on the terminal ``stream``, sized to it (80 x 24 when it reports no size, as
    some pseudo-terminals do)."""
    import os

    from tqdm import tqdm

    try:
        size = os.get_terminal_size(stream.fileno())
    except (OSError, AttributeError, ValueError):
        size = os.terminal_size((0, 0))
    shape: dict[str, Any] = {"dynamic_ncols": True} if min(size) > 0 else {"ncols": 80, "nrows": 24}
    return tqdm(file=stream, **kw, **shape)


Line = Callable[[float, float, float, int], "str | None"]
"""``line(done, total, elapsed_s, resumed)``: a progress line off a terminal (None: none now)."""


class Progress:
    """Progress of a long computation, ``__call__(done, total, resumed=0)``: a tqdm bar on
    ``stream`` (default stderr) when it is a terminal, else the lines of ``line``, at most one
    every ``every`` seconds until the last.

    Parameters
    ----------
    label, unit : str
        The bar's description and unit.
    stream : text stream, optional
        Where the bar and the lines go [default: ``sys.stderr`` when made].
    min_seconds : float, optional
        Show the bar only for a computation that is expected to take at least this long [s]
        and is not finished at the first call (None: always).
    line : callable, optional
        See :data:`Line` (None: nothing off a terminal).
    every : float
        Least interval between two lines [s] (the last one is always written).
    unit_scale, leave : bool
        tqdm's options: ``k`` / ``M`` prefixes; the bar stays after :meth:`close`.
    """

    def __init__(self, label: str, unit: str, *, stream: IO[str] | None = None,
                 min_seconds: float | None = None, line: Line | None = None,
                 every: float = 0.0, unit_scale: bool = False,
                 leave: bool = False) -> None:  # fmt: skip
        self.label, self.unit, self.stream = label, unit, stream or sys.stderr
        self.min_seconds, self.line, self.every = min_seconds, line, every
        self.unit_scale, self.leave = unit_scale, leave
        self.t0, self.last = time.perf_counter(), 0.0
        self.bar: Any = None

    def __call__(self, done: float, total: float, resumed: int = 0) -> None:
        now = time.perf_counter() - self.t0
        if is_terminal(self.stream):
            if self.bar is None:
                if self.min_seconds is not None and (
                    done <= 0 or done >= total or now / done * total < self.min_seconds
                ):
                    return
                self.bar = tqdm_bar(self.stream, total=round(total, 6), initial=resumed,
                                    desc=self.label, unit=self.unit, unit_scale=self.unit_scale,
                                    leave=self.leave)  # fmt: skip
            self.bar.update(round(done, 6) - self.bar.n)
            return
        if self.line is None or (done < total and now - self.last < self.every):
            return
        text = self.line(done, total, now, resumed)
        if text is not None:
            self.last = now
            click.echo(text, file=self.stream)

    def close(self) -> None:
        """End the bar (if one was shown)."""
        if self.bar is not None:
            self.bar.close()


def step_progress(label: str, stream: IO[str] | None = None,
                  min_seconds: float = 2.0) -> Progress:  # fmt: skip
    """The engine's progress (steps): a bar for a run of more than ``min_seconds`` on a
    terminal, nothing otherwise."""
    return Progress(label, "step", stream=stream, min_seconds=min_seconds, unit_scale=True)


def _bound_line(done: float, total: float, elapsed: float, _resumed: int) -> str:
    left = elapsed / done * (total - done) if done > 0 else float("nan")
    eta = f", about {minutes(left)} left" if done < total else ""
    return f"bound: {done:g} of {total:g} s of road solved in {minutes(elapsed)}{eta}"


def bound_progress(stream: IO[str] | None = None) -> Progress:
    """The bound's progress (seconds of road solved, after each window): a bar on a terminal,
    else one line per window; both with the time left."""
    return Progress("bound", "s of road", stream=stream, line=_bound_line)


def _sweep_line(done: float, total: float, elapsed: float, resumed: int) -> str | None:
    new = done - resumed
    if done < total and new == 0:
        return None
    left = elapsed / new * (total - done) if new else float("nan")
    eta = f", about {left:.0f} s left" if done < total and new else ""
    return f"sweep: {done}/{total} runs ({resumed} from before), {elapsed:.0f} s{eta}"


def sweep_progress(every: float = 15.0) -> Progress:
    """A sweep's progress (runs done, of which ``resumed`` from before): a bar on a terminal,
    else one line every ``every`` seconds, with the time left."""
    return Progress("sweep", "run", line=_sweep_line, every=every, leave=True)
