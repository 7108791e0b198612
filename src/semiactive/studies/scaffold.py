"""What every study is composed on: one check of what a study's configuration names
(controllers, roads, seeds, the engine step, the duration, the damper), one record of a
configuration (:meth:`StudyConfig.to_dict`), and one loop, "every controller on every road
(and seed), the failures collected" (:func:`run_every`).

A study is then a configuration (a frozen dataclass on :class:`StudyConfig`), a function that
runs one controller on one road (``simulate`` and the indices the study reports) and a
function that arranges the results::

    @dataclass(frozen=True)
    class TinyConfig(StudyConfig):
        controllers: tuple[str, ...] = ("passive", "skyhook-onoff")
        roads: tuple[str, ...] = ("bump",)
        duration: float = 1.0
        dt: float = 1e-4
        RECORDED = ("controllers", "roads", "duration", "dt")

        def __post_init__(self) -> None:
            check_controllers(self.controllers, NAMES)
            check_timeline(self.roads, self.duration, self.dt)

    def run_tiny(cfg):
        ctrls = build_all(cfg.controllers, QuarterCar(), default_damper(), cfg.dt)
        return run_every(ctrls, cfg.roads, lambda c, road, key: simulate(
            road, c, duration=cfg.duration, dt=cfg.dt).indices["all"])
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, ClassVar, Generic, TypeVar

from semiactive.control.registry import CONTROLLERS
from semiactive.core.errors import InputError, SimulationError

__all__ = [
    "Failure",
    "NameMessages",
    "RunKey",
    "StudyConfig",
    "StudyRuns",
    "check_controllers",
    "check_count",
    "check_names",
    "check_timeline",
    "config_value",
    "run_every",
]

T = TypeVar("T")


@dataclass(frozen=True)
class NameMessages:
    """A study's words for what :func:`check_names` refuses (``str.format`` templates).

    Attributes
    ----------
    empty : str
        No name at all.
    repeated : str
        A name given twice (``{names}``: the list given).
    not_a_name : str
        An entry that is not a string (``{name!r}``: the entry).
    prefix : str
        Put before the registry's own message about an unknown controller.
    """

    empty: str
    repeated: str
    not_a_name: str = "controllers: {name!r} is not a name"
    prefix: str = ""


def check_names(names: Iterable[Any], messages: NameMessages,
                known: Callable[[str], object] | None = None) -> tuple[str, ...]:  # fmt: skip
    """``names`` as a tuple, or :class:`InputError`: none given, an entry that is not a string,
    one that ``known`` refuses (its :class:`InputError`, after ``messages.prefix``), one given
    twice; in that order."""
    got = tuple(names)
    if not got:
        raise InputError(messages.empty)
    for name in got:
        if not isinstance(name, str):
            raise InputError(messages.not_a_name.format(name=name))
        if known is not None:
            try:
                known(name)
            except InputError as exc:
                if not messages.prefix:
                    raise
                raise InputError(f"{messages.prefix}{exc}") from None
    if len(set(got)) != len(got):
        raise InputError(messages.repeated.format(names=list(got)))
    return got


def check_controllers(names: Iterable[Any], messages: NameMessages, damper=None,
                      source: str = "damper", needs_lugre: str | None = None
                      ) -> tuple[str, ...]:  # fmt: skip
    """:func:`check_names` with the controller registry (a name it knows or a
    ``package.module:Class``), then, with a ``damper``, that each can be built for it
    (:func:`~semiactive.control.registry.check_damper_for`, ``source`` naming the damper)."""
    got = check_names(names, messages, CONTROLLERS.validate)
    if damper is not None:
        from semiactive.control.registry import check_damper_for

        check_damper_for(damper, got, source, needs_lugre=needs_lugre)
    return got


def check_count(value: Any, low: int, message: str) -> int:
    """``int(value)``, or :class:`InputError` (``message``) unless it is a whole number (not a
    bool) ``>= low``: a number of seeds, runs, chunks."""
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) \
            or value < low:  # fmt: skip
        raise InputError(message)
    return int(value)


def check_timeline(roads: Iterable[str], duration: float, dt: float) -> None:
    """``duration`` and ``dt`` [s] positive and every road a whole number of steps ``dt``
    (``paper`` its 22 s timeline, the others ``duration``)."""
    from semiactive.core.errors import check_positive
    from semiactive.sim.timegrid import check_road_durations

    check_positive("duration", duration)
    check_positive("dt", dt)
    check_road_durations(tuple(roads), duration, dt)


def config_value(value: Any, damper_file: str | None = None) -> Any:
    """A configuration's value as JSON holds it: tuples as lists (also inside dicts), a
    damper as :func:`~semiactive.models.dampers.damper_record` records it (with its file),
    other objects by their ``to_dict`` or, dataclasses, their fields."""
    from semiactive.models.dampers import DamperModel, damper_record

    if isinstance(value, DamperModel):
        return damper_record(value, damper_file)
    if isinstance(value, tuple | list):
        return [config_value(v) for v in value]
    if isinstance(value, dict):
        return {k: config_value(v) for k, v in value.items()}
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: config_value(getattr(value, f.name)) for f in fields(value)}
    return value


class StudyConfig:
    """Base of the studies' configurations (frozen dataclasses): :meth:`to_dict` records the
    fields of :attr:`RECORDED`, in that order (:func:`config_value`; a ``damper`` with the
    ``damper_file`` it was read from)."""

    RECORDED: ClassVar[tuple[str, ...]] = ()

    def _set(self, name: str, value: Any) -> None:
        """Set a field of the frozen configuration (in ``__post_init__``: a checked value)."""
        object.__setattr__(self, name, value)

    def to_dict(self) -> dict:
        """The JSON-ready configuration."""
        file = getattr(self, "damper_file", None)
        return {k: config_value(getattr(self, k), file) for k in self.RECORDED}


@dataclass(frozen=True)
class RunKey:
    """One run of a study: a controller on a road (its seed)."""

    controller: str
    road: str
    seed: int = 0


@dataclass(frozen=True)
class Failure:
    """A run that failed: the :class:`~semiactive.core.errors.Outcome` in lower case and why,
    in one line."""

    status: str
    reason: str


@dataclass
class StudyRuns(Generic[T]):
    """What :func:`run_every` returns, in the order of the runs.

    Attributes
    ----------
    ok : dict of RunKey -> T
        What each run that succeeded gave.
    failed : dict of RunKey -> Failure
    seconds : dict of RunKey -> float
        Wall time of each successful run [s].
    order : list of RunKey
        Every run, successful or not, in the order they ran.
    """

    ok: dict[RunKey, T] = field(default_factory=dict)
    failed: dict[RunKey, Failure] = field(default_factory=dict)
    seconds: dict[RunKey, float] = field(default_factory=dict)
    order: list[RunKey] = field(default_factory=list)

    def each(self) -> Iterator[tuple[RunKey, T | Failure]]:
        """``(key, value or failure)`` of every run, in the order they ran."""
        for key in self.order:
            yield key, self.failed[key] if key in self.failed else self.ok[key]


def run_every(controllers: Mapping[str, Any], roads: Sequence[str],
              run: Callable[[Any, Any, RunKey], T], *,
              seeds: Callable[[str], Sequence[int]] = lambda _road: (0,),
              make_road: Callable[[str, int], Any] | None = None,
              on_road: Callable[[str, int], None] | None = None,
              on_run: Callable[[int, RunKey, T | Failure, float], None] | None = None,
              ) -> StudyRuns[T]:  # fmt: skip
    """Every controller on every road and each of its seeds: ``run(controller, road, key)``
    (the road made once per road and seed by ``make_road(road, seed)``, default
    :func:`~semiactive.models.roads.make_road`); a run that raises
    :class:`~semiactive.core.errors.SimulationError` is a :class:`Failure`, the others go on.

    ``on_road(road, seed)`` is told as each road starts; ``on_run(i, key, what, seconds)``
    after each run (``i`` counts the runs of that road from 1; ``what`` is the run's value or
    its failure)."""
    if make_road is None:
        from semiactive.models.roads import make_road as default_road

        make_road = default_road
    out: StudyRuns[T] = StudyRuns()
    for spec in roads:
        for seed in seeds(spec):
            road = make_road(spec, seed)
            if on_road is not None:
                on_road(spec, seed)
            for i, (name, ctrl) in enumerate(controllers.items(), 1):
                key = RunKey(name, spec, seed)
                t0 = time.perf_counter()
                what: T | Failure
                try:
                    what = run(ctrl, road, key)
                except SimulationError as exc:
                    what = Failure(exc.outcome.name.lower(), str(exc).replace("\n", " "))
                    out.failed[key] = what
                else:
                    out.ok[key] = what
                    out.seconds[key] = time.perf_counter() - t0
                out.order.append(key)
                if on_run is not None:
                    on_run(i, key, what, time.perf_counter() - t0)
    return out
