"""The registry of controllers: the one list that the command line, the paper's experiment and
every other experiment read.

An entry names where its builder lives (``"module:attribute"``), so listing the names, checking
a name and printing ``--help`` import nothing heavy; the builder is imported when a controller
is built. A builder is either a :class:`~semiactive.control.controllers.Controller` subclass, built
by
its ``from_setup(setup)`` class method (the base class's calls ``cls()``), or a function
``f(setup) -> Controller``.

A user's controller needs no registration: ``"package.module:ClassName"`` names it anywhere a
controller name is accepted (``semiactive simulate --controller mypkg.sky:Skyhook``, the
``controllers`` of a paper configuration). To give it a short name, register it::

    from semiactive.control.registry import CONTROLLERS
    CONTROLLERS.register("skyhook", "mypkg.sky:Skyhook", "continuous skyhook")
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from semiactive.core.errors import InputError

if TYPE_CHECKING:
    from semiactive.control.controllers import Controller

__all__ = [
    "make_controller",
    "CONTROLLERS",
    "BOUND",
    "CONTROLLER_INTERFACE",
    "LUGRE",
    "ControllerEntry",
    "ControllerSetup",
    "Registry",
    "check_controller",
]

BOUND = "optimal-preview"
"""The registry name of the offline bound (:mod:`semiactive.control.optimal`)."""
LUGRE = "lugre"
"""The tag of the controllers built on the modified LuGre damper model (2)-(3) (its inverse
(34), its theta-form, the bound's model): they need a damper of that model
(:func:`semiactive.models.dampers.check_damper_for`)."""
CONTROLLER_INTERFACE = ("name", "kernel", "params", "initial_state", "record_names",
                        "check_vehicle", "to_config")  # fmt: skip
"""What a controller object must have (the interface of :mod:`semiactive.control.controllers`)."""


@dataclass(frozen=True)
class ControllerSetup:
    """What a controller is built for.

    Attributes
    ----------
    name : str
        The name it was asked for (a registry name or ``"module:Class"``).
    vehicle : Vehicle
        The vehicle the controller will drive (the *true* one; a design that should not know it
        takes its own estimate from ``options``).
    damper : DamperModel
        The damper model (of every corner).
    dt : float
        The engine step [s] (discrete-time designs are discretized at it).
    options : Mapping
        Builder options, e.g. ``voltage`` [V] for ``constant``; for the paper's controllers
        ``car_offset``, ``damper_offset`` (initial estimate errors), ``gains``, ``weights``,
        ``adapt_until`` [s]. A builder ignores the options it does not use.
    """

    name: str
    vehicle: Any
    damper: Any
    dt: float
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))


@dataclass(frozen=True)
class ControllerEntry:
    """One registered controller.

    Attributes
    ----------
    name : str
    target : str
        ``"module:attribute"`` of its builder.
    summary : str
        One line: the law and what it measures.
    vehicles : tuple of str or None
        Names of the vehicles it is designed for (``None``: any).
    tags : tuple of str
        Groups it belongs to: ``"paper"`` = run by the paper's experiment by default,
        ``"benchmark"`` = a standard semi-active law (:mod:`semiactive.control.laws`), ``"bound"`` =
        the offline optimal bound (:mod:`semiactive.control.optimal`; needs the options ``road`` and
        ``duration``), :data:`LUGRE` = built on the modified LuGre damper model.
    """

    name: str
    target: str
    summary: str
    vehicles: tuple[str, ...] | None = None
    tags: tuple[str, ...] = ()


def _import_target(target: str, what: str):
    module_name, sep, attr = target.partition(":")
    if not sep or not module_name or not attr:
        raise InputError(f"{what}: expected 'package.module:ClassName', got {target!r}")
    here = os.getcwd()
    if here not in sys.path and "" not in sys.path:  # a module in the current folder is found
        sys.path.append(here)  # (after everything else, as `python -m` would put it first)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:  # ModuleNotFoundError included
        raise InputError(f"{what}: cannot import module {module_name!r} ({exc})") from None
    except SyntaxError as exc:
        raise InputError(f"{what}: module {module_name!r} has a syntax error "
                         f"({exc.filename}, line {exc.lineno})") from None  # fmt: skip
    obj = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise InputError(f"{what}: module {module_name!r} has no {attr!r}") from None
    return obj


def check_controller(ctrl, what: str = "controller") -> None:
    """Raise :class:`InputError` naming what a controller object lacks of the interface
    (``name``, a kernel made by ``@controller_kernel``, ``params``, ``initial_state``,
    ``record_names``, ``to_config``; see :mod:`semiactive.control.controllers`)."""
    missing = [a for a in CONTROLLER_INTERFACE if not hasattr(ctrl, a)]
    if missing:
        raise InputError(f"{what} ({type(ctrl).__name__}) lacks {', '.join(missing)} (subclass "
                         "semiactive.control.controllers.Controller; see the tutorial "
                         "'Write and register your own controller')")  # fmt: skip
    from semiactive.control.controllers import kernel_token

    try:
        kernel_token(ctrl.kernel)
    except TypeError:
        raise InputError(f"{what} ({type(ctrl).__name__}): its kernel is not decorated with "
                         "@semiactive.control.controllers.controller_kernel") from None  # fmt: skip
    names = tuple(ctrl.record_names)
    if len(set(names)) != len(names) or not all(isinstance(n, str) and n for n in names):
        raise InputError(f"{what} ({type(ctrl).__name__}): record_names must be distinct "
                         f"non-empty names, got {names}")  # fmt: skip
    units = tuple(getattr(ctrl, "record_units", ("",) * len(names)))
    if len(units) != len(names):
        raise InputError(f"{what} ({type(ctrl).__name__}): {len(names)} record_names but "
                         f"{len(units)} record_units")  # fmt: skip


class Registry:
    """Named controllers (see the module docstring). ``name in registry``, iteration in
    registration order, :meth:`get`, :meth:`build`."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, ControllerEntry] = {}

    def register(self, name: str, target: str, summary: str,
                 vehicles: tuple[str, ...] | None = None,
                 tags: tuple[str, ...] = ()) -> ControllerEntry:  # fmt: skip
        """Add (or replace) the entry ``name``; ``target`` is ``"module:attribute"``."""
        if not name or ":" in name or name != name.strip():
            raise InputError(f"{self.kind} name {name!r}: must be non-empty, without ':'")
        entry = ControllerEntry(name, target, summary, vehicles, tuple(tags))
        self._entries[name] = entry
        return entry

    def names(self, tag: str | None = None) -> tuple[str, ...]:
        """The registered names (with ``tag``, if given), in registration order."""
        return tuple(n for n, e in self._entries.items() if tag is None or tag in e.tags)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self):
        return iter(self._entries.values())

    def get(self, name: str) -> ControllerEntry:
        """The entry ``name``, or :class:`InputError` listing the names."""
        try:
            return self._entries[name]
        except KeyError:
            raise InputError(f"unknown {self.kind} {name!r} (choose {', '.join(self._entries)}, "
                             "or give package.module:ClassName)") from None  # fmt: skip

    def validate(self, name: str) -> None:
        """Raise :class:`InputError` unless ``name`` is registered or looks like
        ``"module:Class"`` (checked without importing anything)."""
        if ":" in name:
            module_name, _, attr = name.partition(":")
            if module_name and attr:
                return
            raise InputError(f"{self.kind}: expected 'package.module:ClassName', got {name!r}")
        self.get(name)

    def check_vehicle(self, name: str, vehicle) -> None:
        """:class:`InputError` if the registered ``name`` is designed for other vehicles than
        ``vehicle`` (known without importing anything; a ``"module:Class"`` is not checked
        here)."""
        if ":" in name:
            return
        vehicles = self.get(name).vehicles
        vehicle_name = getattr(vehicle, "name", "?")
        if vehicles is not None and vehicle_name not in vehicles:
            cars = " or ".join(vehicles)
            raise InputError(f"{self.kind} {name!r} is designed for the {cars} car, not the "
                             f"{vehicle_name} car (semiactive controllers lists the laws for "
                             "any car)")  # fmt: skip

    def build(self, setup: ControllerSetup):
        """Build the controller ``setup.name`` (a registered name or ``"module:Class"``) for
        ``setup.vehicle``; every problem is an :class:`InputError` naming it."""
        name = what = setup.name
        entry = None if ":" in name else self.get(name)
        self.check_vehicle(name, setup.vehicle)
        if entry is None:
            builder = _import_target(name, f"{self.kind} {name!r}")
        else:
            builder = _import_target(entry.target, name)
        from semiactive.control.controllers import Controller

        if isinstance(builder, type):
            if not issubclass(builder, Controller):
                raise InputError(f"{self.kind} {what!r}: {builder.__name__} is not a subclass "
                                 "of semiactive.control.controllers.Controller")  # fmt: skip
            ctrl = builder.from_setup(setup)
        elif callable(builder):
            ctrl = builder(setup)
        else:
            raise InputError(f"{self.kind} {what!r}: not a class or function")
        check_controller(ctrl, f"{self.kind} {what!r}")
        ctrl.check_vehicle(setup.vehicle)
        return ctrl


CONTROLLERS = Registry("controller")
"""Every controller the command line, ``paper`` and the experiments know, by name."""
_Q, _P, _B = ("quarter",), ("paper",), ("benchmark",)
_PL, _BL = (*_P, LUGRE), (*_B, LUGRE)
for _name, _target, _summary, _cars, _tags in (
    ("passive", "semiactive.control.controllers:Passive",
     "MR damper attached, not energised: v = 0",
     None, _P),
    ("constant", "semiactive.control.controllers:ConstantVoltage",
     "constant voltage on every damper (option voltage [V])", None, ()),
    ("hinf", "semiactive.control.hinf:hinf_controller",
     "clipped H-infinity: linear force law, inverse model (34)", _Q, _PL),
    ("hinf-offset", "semiactive.control.hinf:hinf_offset_controller",
     "hinf designed on the car 15 % and the damper 10 % off, as the adaptive ones start", _Q,
     _PL),
    ("adaptive", "semiactive.control.adaptive:AdaptiveController",
     "the paper's adaptive controller (4)-(26), literal", _Q, _PL),
    ("adaptive-body", "semiactive.control.adaptive:AdaptiveController",
     "adaptive, objective on the body (the actuated direction)", _Q, _PL),
    ("adaptive-composite", "semiactive.control.adaptive:AdaptiveController",
     "adaptive-body plus composite adaptation with a force sensor", _Q, _PL),
    ("adaptive-smooth", "semiactive.control.adaptive:AdaptiveController",
     "adaptive-composite with a voltage penalty in (13): no chattering", _Q, _PL),
    ("skyhook-onoff", "semiactive.control.laws:SkyhookOnOff",
     "two-state skyhook: v_max when x2' x' > 0 (Karnopp et al., 1974)", None, _B),
    ("skyhook", "semiactive.control.laws:HookController",
     "continuous skyhook force c_sky x2', inverse model (34)", None, _BL),
    ("groundhook", "semiactive.control.laws:HookController",
     "continuous groundhook force -c_gnd x1', inverse model (34)", None, _BL),
    ("hybrid", "semiactive.control.laws:HookController",
     "blend alpha of skyhook and groundhook (Ahmadian et al., 2004)", None, _BL),
    ("add", "semiactive.control.laws:ADD",
     "acceleration-driven damping: v_max when x2'' x' > 0 (Savaresi et al., 2005)", None, _B),
    ("sh-add", "semiactive.control.laws:SHADD",
     "mixed skyhook / ADD switched at alpha (Savaresi and Spelta, 2007)", None, _B),
    ("lqr-clipped", "semiactive.control.laws:LQRClipped",
     "LQR force of the linear car, clipped (Tseng and Hedrick, 1994)", None, _BL),
    ("wheelbase-preview", "semiactive.control.preview:WheelbasePreview",
     "lqr-clipped on road estimates, the rear dampers previewing the front wheels' road",
     ("half", "full"), (LUGRE,)),
    ("modal-skyhook", "semiactive.control.laws:ModalSkyhook",
     "skyhook on heave, pitch and roll, shared out to the dampers by least squares", None,
     (LUGRE,)),
    (BOUND, "semiactive.control.optimal:optimal_preview_controller",
     "the bound: offline optimal control knowing the whole road (CasADi, IPOPT)", None,
     ("bound", LUGRE)),
):  # fmt: skip
    CONTROLLERS.register(_name, _target, _summary, _cars, _tags)


def make_controller(
    name: str, vehicle=None, damper=None, dt: float = 1e-4, **options
) -> Controller:
    """Build a controller by its registered name (:data:`CONTROLLERS`) or
    ``"package.module:ClassName"``, for ``vehicle`` (default: the quarter car) and ``damper``
    (default: the identified one) at the step ``dt`` [s]; ``options`` are the builder's (e.g.
    ``voltage=3.0`` for ``constant``)."""
    from semiactive.models.dampers import default_damper
    from semiactive.models.vehicles import QuarterCar

    vehicle = vehicle if vehicle is not None else QuarterCar()
    damper = damper if damper is not None else default_damper()
    return CONTROLLERS.build(ControllerSetup(name, vehicle, damper, dt, options))


def check_damper_for(damper, controllers: Iterable[str] = (),
                     source: str = "the damper", *,
                     needs_lugre: str | None = None) -> None:  # fmt: skip
    """:class:`InputError` unless every controller named can be built for ``damper``: those of
    the registry tagged :data:`~semiactive.control.registry.LUGRE` (the H-infinity, adaptive, hook
    and
    LQR laws, the bound) are built on the modified LuGre model (2)-(3) and need a damper of
    exactly that model (the bound also without coil lag); the others take any model (a
    user's ``package.module:Class`` is left to its builder). ``needs_lugre`` names another use
    that needs that model (e.g. the paper's experiment)."""
    from semiactive.models.dampers import ModifiedLuGre, damper_label

    lugre = type(damper) is ModifiedLuGre
    if needs_lugre and not lugre:
        raise InputError(f"{source}: {needs_lugre} needs the modified LuGre damper model (lugre), "
                         f"not {damper_label(damper)}")  # fmt: skip
    for name in controllers:
        if ":" in name or LUGRE not in CONTROLLERS.get(name).tags:
            continue
        if not lugre:
            others = [e.name for e in CONTROLLERS if LUGRE not in e.tags]
            raise InputError(f"{source}: controller {name!r} is built on the modified LuGre "
                             f"damper model (lugre), not {damper_label(damper)}; with this "
                             "damper use "
                             f"{', '.join(others)} (mismatch --plant drives any model with the "
                             "LuGre-built ones)")  # fmt: skip
        if name == BOUND and damper.coil_tau > 0:
            raise InputError(f"{source}: {BOUND} needs a damper without coil lag, got coil_tau "
                             f"= {damper.coil_tau:g} s")  # fmt: skip
