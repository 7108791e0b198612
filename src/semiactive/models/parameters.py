"""Parameter overrides of a plant: a vehicle and its damper, by parameter name.

One implementation for every place that changes a plant's parameters by name: ``simulate
--param NAME=VALUE`` and a Monte Carlo study's ``[vary]`` values (one drawn plant per run).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace
from typing import TypeVar

from semiactive.core.errors import InputError
from semiactive.models.dampers import DamperModel, damper_parameters, with_parameters
from semiactive.models.vehicles import Vehicle

V = TypeVar("V", bound=Vehicle)
D = TypeVar("D", bound=DamperModel)


def parameter_names(vehicle: Vehicle | type[Vehicle],
                    damper: DamperModel | type[DamperModel],
                    ) -> tuple[list[str], list[str]]:  # fmt: skip
    """The parameter names of ``vehicle`` and of ``damper`` (instances or classes), each in
    declaration order."""
    return [f.name for f in fields(vehicle)], damper_parameters(damper)


def with_plant_parameters(vehicle: V, damper: D, values: Mapping[str, float],
                          source: str = "--param") -> tuple[V, D]:  # fmt: skip
    """``(vehicle, damper)`` with the parameters named in ``values`` replaced (name -> value,
    SI units); each name is the vehicle's or else the damper's.

    Raises
    ------
    InputError
        One line: a name neither has (``"{source}: unknown parameter 'x' (known: ...)"``, the
        vehicle's names then the damper's, each sorted), or a value the model refuses (the
        vehicle's own message; the damper's after ``source``, see
        :func:`semiactive.models.dampers.with_parameters`).
    """
    car_names, damper_names = parameter_names(vehicle, damper)
    for name in values:
        if name not in car_names and name not in damper_names:
            known = ", ".join(sorted(car_names) + sorted(damper_names))
            raise InputError(f"{source}: unknown parameter {name!r} (known: {known})")
    car_kw = {k: float(v) for k, v in values.items() if k in car_names}
    damper_kw = {k: float(v) for k, v in values.items() if k not in car_names}
    if car_kw:
        vehicle = replace(vehicle, **car_kw)
    if damper_kw:
        damper = with_parameters(damper, damper_kw, source)  # type: ignore[assignment]
    return vehicle, damper
