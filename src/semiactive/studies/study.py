"""A Monte Carlo study as its file gives it (see :mod:`semiactive.studies.sweep`): the
:class:`Study`, read key by key from a declarative table (:data:`SWEEP_KEYS`: each key's type,
check and message; the defaults are the :class:`Study` fields'), and the constants the sweep
and its report (:mod:`semiactive.studies.sweep_report`) share."""

from __future__ import annotations

import json
import math
import numbers
import zlib
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.control.registry import check_damper_for
from semiactive.core.errors import InputError, check_positive
from semiactive.studies.scaffold import NameMessages, check_controllers
from semiactive.studies.step_error import STEP_TOLERANCE, LoopSettings, check_tolerance

__all__ = [
    "DISTRIBUTIONS",
    "REQUIRED_KEYS",
    "STATUS_OK",
    "SWEEP_KEYS",
    "Key",
    "Study",
    "read_draw",
    "read_keys",
]

DISTRIBUTIONS = {"uniform": "low, high", "normal": "mean, standard deviation",
                 "values": "one value per run"}  # fmt: skip
"""The distributions of ``[vary]`` and their numbers: two, or ``values``, a list with one value
per run (a design given in full, e.g. a grid: run ``i`` takes ``values[i]``)."""
STATUS_OK = "ok"
"""The status of a run that succeeded (a failed one's: its outcome in lower case)."""


@dataclass(frozen=True)
class Key:
    """One key of a study file's table: what it accepts and how it is read.

    Attributes
    ----------
    accepts : callable
        ``accepts(value)``: whether the value has the key's type (and range).
    expected : str
        What the key takes, in words: the message is ``"KEY: {expected}, got {value!r}"``.
    read : callable
        ``read(value)`` of an accepted value: the value the study holds; an
        :class:`InputError` it raises is reported as ``"KEY: {its message}"``.
    required : bool
        A study file must give it (the others default to the :class:`Study` field's
        default).
    """

    accepts: Callable[[Any], bool]
    expected: str
    read: Callable[[Any], Any] = lambda v: v
    required: bool = False


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _whole(low: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, numbers.Integral) and not isinstance(v, bool) and int(v) >= low


def _names(v: Any) -> bool:
    return (isinstance(v, list) and bool(v) and all(isinstance(x, str) for x in v)
            and len(set(v)) == len(v))  # fmt: skip


def _voltage(v: float) -> float:
    if float(v) < 0.0:
        raise InputError(f"must be >= 0 V, got {float(v)}")
    return float(v)


def _delay(v: float) -> float:
    if not float(v) >= 0.0:
        raise InputError(f"must be >= 0 s, got {float(v)}")
    return float(v)


_ANY_NAMES = NameMessages(empty="", repeated="")  # (the table's check refuses these first)
SWEEP_KEYS: dict[str, Key] = {
    "controllers": Key(_names, "a list of distinct names",
                       lambda v: check_controllers(v, _ANY_NAMES), required=True),
    "road": Key(lambda v: isinstance(v, str), "a road name", required=True),
    "duration": Key(_number, "a number", lambda v: check_positive("duration", v), required=True),
    "dt": Key(_number, "a number", lambda v: check_positive("dt", v)),
    "control_dt": Key(_number, "a number", lambda v: check_positive("control_dt", v)),
    "delay": Key(_number, "a number", _delay),
    "step_check": Key(lambda v: isinstance(v, bool), "true or false"),
    "step_tolerance": Key(_number, "a number", check_tolerance),
    "runs": Key(_whole(1), "an integer >= 1", int, required=True),
    "seed": Key(_whole(0), "an integer >= 0", int),
    "road_seeds": Key(_whole(1), "an integer >= 1", int),
    "chunk": Key(_whole(1), "an integer >= 1", int),
    "voltage": Key(_number, "a number", _voltage),
    "damper": Key(lambda v: isinstance(v, str) and bool(v), "a parameter file's path"),
    "vehicle": Key(lambda v: v in ("quarter", "half", "full"), '"quarter", "half" or "full"'),
}  # fmt: skip
"""The keys of ``[sweep]``, in the order they are checked."""
REQUIRED_KEYS = tuple(k for k, key in SWEEP_KEYS.items() if key.required)
"""The keys of ``[sweep]`` a study file must give (the others have defaults)."""


def read_keys(table: Mapping[str, Any], keys: Mapping[str, Key], where: str) -> dict[str, Any]:
    """The values of ``table`` read by ``keys`` (:class:`Key`), each named ``"{where} KEY"`` in
    a message: an unknown key, a missing required one, a value of the wrong type or one its
    ``read`` refuses is an :class:`InputError`."""
    bad = sorted(set(table) - set(keys))
    if bad:
        raise InputError(f"{where} unknown key {bad[0]!r} (known: {', '.join(keys)})")
    required = [k for k, key in keys.items() if key.required]
    missing = [k for k in required if k not in table]
    if missing:
        raise InputError(f"{where} is missing {', '.join(missing)} (a study needs "
                         f"{', '.join(required)})")  # fmt: skip
    out = {}
    for k, key in keys.items():
        if k not in table:
            continue
        value = table[k]
        if not key.accepts(value):
            raise InputError(f"{where} {k}: {key.expected}, got {value!r}")
        try:
            out[k] = key.read(value)
        except InputError as exc:
            raise InputError(f"{where} {k}: {exc}") from None
    return out


def read_draw(spec: Any, where: str) -> tuple:
    """One ``[vary]`` entry (``{ uniform = [low, high] }``, ``{ normal = [mean, std] }`` or
    ``{ values = [v0, v1, ...] }``) as ``(distribution, a, b)`` or ``("values", (v0, v1,
    ...))``; ``where`` names it in a message (that ``values`` has one value per run is
    checked by :meth:`Study.check`)."""
    if not isinstance(spec, dict) or len(spec) != 1:
        raise InputError(f"{where}: expected {{ uniform = [low, high] }}, "
                         f"{{ normal = [mean, std] }} or {{ values = [one per run] }}, got "
                         f"{spec!r}")  # fmt: skip
    ((dist, args),) = spec.items()
    if dist not in DISTRIBUTIONS:
        raise InputError(f"{where}: unknown distribution {dist!r} (choose "
                         f"{', '.join(DISTRIBUTIONS)})")  # fmt: skip
    if dist == "values":
        if not isinstance(args, list | tuple) or not args or not all(
                _number(a) and math.isfinite(a) for a in args):  # fmt: skip
            raise InputError(f"{where}: values takes a list of finite numbers (one per run), "
                             f"got {args!r}")  # fmt: skip
        return "values", tuple(float(a) for a in args)
    if not isinstance(args, list) or len(args) != 2 or not all(
            _number(a) and math.isfinite(a) for a in args):  # fmt: skip
        raise InputError(f"{where}: {dist} takes two finite numbers "
                         f"[{DISTRIBUTIONS[dist]}], got {args!r}")  # fmt: skip
    a, b = float(args[0]), float(args[1])
    if dist == "uniform" and not a < b:
        raise InputError(f"{where}: uniform needs low < high, got [{a}, {b}]")
    if dist == "normal" and not b > 0.0:
        raise InputError(f"{where}: normal needs a standard deviation > 0, got {b}")
    return dist, a, b


@dataclass(frozen=True)
class Study(LoopSettings):
    """A Monte Carlo study (see the module docstring for the file).

    Attributes
    ----------
    controllers : tuple of str
        Registry names or ``package.module:ClassName``.
    road : str
        A road of :func:`semiactive.models.roads.make_road`.
    duration, dt : float
        Timeline and engine step [s].
    control_dt, delay, step_check, step_tolerance
        The control loop and the step check of
        :class:`~semiactive.studies.step_error.LoopSettings`; a sweep's step check repeats the
        first :data:`~semiactive.studies.sweep.STEP_RUNS` vehicles of every controller.
    runs : int
        Vehicles drawn; every controller drives each.
    seed : int
        Seed of the draws and of a random road.
    road_seeds : int
        Realisations of a random road: vehicle ``i`` drives the one of seed ``seed + i %
        road_seeds`` (1: every vehicle the same road).
    chunk : int
        Runs per task and per chunk file.
    voltage : float
        [V] of the ``constant`` controller.
    vary : dict of name -> tuple
        ``("uniform", low, high)``, ``("normal", mean, std)`` or ``("values", (v_0, ...,
        v_{runs-1}))`` (run ``i`` takes ``v_i``), in SI units.
    damper : dict, optional
        The nominal damper, as :func:`~semiactive.models.dampers.damper_record` records it (its
        file,
        model and parameters); default: the package's damper.
    vehicle : str
        ``quarter``, ``half`` or ``full``: the nominal car (its defaults), whose parameters
        ``[vary]`` may draw. A half or full car runs through :func:`semiactive.simulate` (the
        batch engine is the quarter car's).
    """

    controllers: tuple[str, ...] = ("passive", "skyhook-onoff")
    road: str = "paper"
    duration: float = 22.0
    dt: float = 1e-4
    runs: int = 500
    seed: int = 0
    road_seeds: int = 1
    chunk: int = 64
    voltage: float = 2.5
    vary: dict[str, tuple] = field(default_factory=dict)
    damper: dict | None = None
    vehicle: str = "quarter"

    @classmethod
    def from_toml(cls, path: str | Path) -> Study:
        """Read and check a study file; every problem is an :class:`InputError` naming the
        key."""
        from semiactive.io.files import read_toml

        return cls.from_dict(read_toml(path), where=str(path), folder=Path(path).parent)

    @classmethod
    def from_dict(cls, data: dict, where: str = "study", folder: Path | None = None) -> Study:
        """Check ``{"sweep": {...}, "vary": {...}}`` key by key (:data:`SWEEP_KEYS`; see
        :meth:`from_toml`); a relative ``damper`` file is in ``folder`` (default: the current
        one)."""
        unknown = sorted(set(data) - {"sweep", "vary"})
        if unknown:
            raise InputError(f"{where}: unknown table [{unknown[0]}] (expected [sweep], [vary])")
        if "sweep" not in data:
            raise InputError(f"{where}: no [sweep] table (a study needs one with "
                             f"{', '.join(REQUIRED_KEYS)})")  # fmt: skip
        sweep, vary = data["sweep"], data.get("vary", {})
        for name, table in (("sweep", sweep), ("vary", vary)):
            if not isinstance(table, dict):
                raise InputError(f"{where}: [{name}] must be a table")
        kw = read_keys(sweep, SWEEP_KEYS, f"{where}: [sweep]")
        from semiactive.models.dampers import DamperModel, damper_for, damper_record, default_damper

        nominal: DamperModel = default_damper()
        if "damper" in kw:
            label = f"{where}: [sweep] damper"
            file = Path(kw["damper"]) if folder is None else Path(folder) / kw["damper"]
            nominal = damper_for(file, prefix=f"{label}:")
            check_damper_for(nominal, kw.get("controllers", cls.controllers), f"{label}: {file}")
            kw["damper"] = damper_record(nominal, file)
        from semiactive.models.parameters import parameter_names
        from semiactive.models.vehicles import VEHICLES

        car = VEHICLES[kw.get("vehicle", cls.vehicle)]
        known = [n for names in parameter_names(car, nominal) for n in names]
        kw["vary"] = {}
        for name, spec in vary.items():
            if name not in known:
                raise InputError(f"{where}: [vary] {name}: unknown parameter (known: "
                                 f"{', '.join(known)})")  # fmt: skip
            kw["vary"][name] = read_draw(spec, f"{where}: [vary] {name}")
        study = cls(**kw)
        study.check()
        return study

    def check(self) -> None:
        """Check the road and the timeline (before any work)."""
        from semiactive.models.roads import check_road_covers
        from semiactive.sim.timegrid import check_whole_steps, time_grid

        self.check_values()
        check_road_covers(self.make_road(), self.duration, "[sweep] duration")
        time_grid(self.duration, self.dt, None)
        check_whole_steps("[sweep] duration", self.duration, self.dt)
        try:
            self.check_loop(self.duration)
        except InputError as exc:
            raise InputError(f"[sweep] {exc}") from None
        from semiactive.control.registry import CONTROLLERS

        for name in self.controllers:
            try:
                CONTROLLERS.check_vehicle(name, self.nominal_car())
            except InputError as exc:
                raise InputError(f"[sweep] controllers: {exc}") from None
        v_max = self.nominal_damper().v_max
        if "constant" in self.controllers and not 0.0 <= self.voltage <= v_max:
            raise InputError(f"[sweep] voltage: {self.voltage:g} V of the constant controller is "
                             f"outside 0..v_max = {v_max:g} V of the damper (a [vary] v_max "
                             "below it is clipped in that run)")  # fmt: skip

    def check_values(self) -> None:
        """A ``values`` entry of ``[vary]`` has one value per run, or :class:`InputError`."""
        for name, spec in self.vary.items():
            if spec[0] == "values" and len(spec[1]) != self.runs:
                raise InputError(f"[vary] {name}: values has {len(spec[1])} values for "
                                 f"{self.runs} runs (give one per run)")  # fmt: skip

    def make_road(self, realisation: int = 0):
        """The study's road (a random one: realisation ``r`` drawn from ``seed + r``)."""
        from semiactive.models.roads import make_road

        try:
            return make_road(self.road, seed=self.seed + realisation)
        except InputError as exc:
            raise InputError(f"[sweep] road: {exc}") from None

    def nominal_car(self):
        """The car the controllers are built for and the draws start from (its defaults)."""
        from semiactive.models.vehicles import make_vehicle

        return make_vehicle(self.vehicle)

    def nominal_damper(self):
        """The damper the controllers are built for and the draws start from."""
        from semiactive.models.dampers import damper_from_record, default_damper

        if self.damper is None:
            return default_damper()
        return damper_from_record(self.damper, "[sweep] damper")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["controllers"] = list(self.controllers)
        d["vary"] = {k: [v[0], list(v[1])] if v[0] == "values" else list(v)
                     for k, v in self.vary.items()}  # fmt: skip
        if self.damper is None:  # the package's damper (and the study's fingerprint as before)
            del d["damper"]
        if self.vehicle == "quarter":  # the same: as before
            del d["vehicle"]
        for key, default in (
            ("control_dt", None),
            ("delay", 0.0),
            ("step_check", True),
            ("step_tolerance", STEP_TOLERANCE),
        ):  # the same: as before
            if d[key] == default:
                del d[key]
        return d

    @classmethod
    def from_json(cls, d: dict) -> Study:
        d = dict(d)
        d["controllers"] = tuple(d["controllers"])
        d["vary"] = {k: ("values", tuple(float(x) for x in v[1])) if v[0] == "values" else
                     (v[0], float(v[1]), float(v[2])) for k, v in d["vary"].items()}  # fmt: skip
        return cls(**d)

    def fingerprint(self) -> str:
        """A hash of everything that determines the table."""
        return zlib.crc32(json.dumps(self.to_dict(), sort_keys=True).encode()).to_bytes(4).hex()

    def draws(self) -> dict[str, np.ndarray]:
        """Every varied parameter's value for each vehicle (``runs`` values each)."""
        out = {}
        self.check_values()
        for name, spec in self.vary.items():
            if spec[0] == "values":
                out[name] = np.array(spec[1], dtype=float)
                continue
            dist, a, b = spec
            rng = np.random.default_rng([self.seed, zlib.crc32(name.encode())])
            out[name] = (
                rng.uniform(a, b, self.runs) if dist == "uniform" else rng.normal(a, b, self.runs)
            )
        return out

    def chunks(self) -> list[tuple[str, int, int]]:
        """``(controller, first run, end)`` of every task, in table order."""
        return [(c, a, min(a + self.chunk, self.runs)) for c in self.controllers
                for a in range(0, self.runs, self.chunk)]  # fmt: skip

    def windows(self) -> dict[str, tuple[float, float]]:
        """The index windows [s]: ``all`` and the road's stages inside the timeline."""
        out = {"all": (0.0, self.duration)}
        stages = getattr(self.make_road(), "stages", None)
        if stages is not None:
            out.update({k: v for k, v in stages().items() if v[1] <= self.duration + 1e-12})
        return out

    def index_columns(self) -> list[str]:
        """``WINDOW.J1`` .. ``WINDOW.J6`` for every window."""
        return [f"{w}.{j}" for w in self.windows() for j in INDEX_NAMES]
