"""Roads by name (the command line's ``--road``) and from a result's configuration."""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from semiactive.core.errors import InputError, check_seed
from semiactive.models.roads.base import Road
from semiactive.models.roads.deterministic import BumpRoad, SineRoad
from semiactive.models.roads.paper import PaperRoad
from semiactive.models.roads.random import ISO8608_CLASSES, FilteredWhiteNoiseRoad, ISO8608Road
from semiactive.models.roads.table import CsvRoad

ROAD_NAMES: tuple[str, ...] = ("paper", "paper-random", "bump", "sine") + tuple(
    f"iso-{c}" for c in ISO8608_CLASSES
)
"""Names accepted by :func:`make_road` (besides ``FILE.csv``)."""

_UNKNOWN = "unknown road {!r} (choose paper, paper-random, bump, sine, iso-A..iso-H or a FILE.csv)"


def make_road(spec: str, seed: int = 0) -> Road:
    """A road from its command-line name.

    Parameters
    ----------
    spec : str
        ``"paper"`` (:class:`PaperRoad`), ``"paper-random"`` (:class:`FilteredWhiteNoiseRoad`),
        ``"bump"``, ``"sine"``, ``"iso-A"`` .. ``"iso-H"`` (:class:`ISO8608Road`, letter
        case-insensitive) or a path ending in ``.csv`` (:meth:`CsvRoad.from_file`).
    seed : int
        Seed for the random roads, >= 0 (ignored by the others).

    Raises
    ------
    InputError
        Unknown name, bad seed, or a bad CSV file.

    Examples
    --------
    >>> make_road("iso-d", seed=2)
    ISO8608Road(road_class='D', u=20.0, n_cut=0.01, seed=2, dt_road=0.001, t_start=0.0)
    """
    if not isinstance(spec, str):
        raise InputError(_UNKNOWN.format(spec))
    s = spec.strip()
    low = s.lower()
    if low.endswith(".csv"):
        return CsvRoad.from_file(s)
    seed = check_seed("seed", seed)
    if low == "paper":
        return PaperRoad(seed=seed)
    if low == "paper-random":
        return FilteredWhiteNoiseRoad(seed=seed)
    if low == "bump":
        return BumpRoad()
    if low == "sine":
        return SineRoad()
    m = re.fullmatch(r"iso-([a-h])", low)
    if m:
        return ISO8608Road(m.group(1).upper(), seed=seed)
    raise InputError(_UNKNOWN.format(spec))


def track_realization(road: Road, track: int) -> Road:
    """The road under track ``track`` of a vehicle on several tracks (left = 0, right = 1).

    Track 0 is ``road`` itself. For a seeded random road (one with a ``seed`` field) every
    other track is an independent realization of the same road: the same road with the seed
    ``SeedSequence([seed, track])``; deterministic roads (bump, sine, a file) are the same on
    every track.

    Examples
    --------
    >>> road = ISO8608Road("C", seed=4)
    >>> track_realization(road, 0) is road, track_realization(road, 1).seed != road.seed
    (True, True)
    """
    if track == 0 or not hasattr(road, "seed"):
        return road
    from dataclasses import replace

    child = np.random.SeedSequence([road.seed, track]).generate_state(1, dtype=np.uint64)[0]
    return replace(road, seed=int(child))  # type: ignore[type-var]


def road_from_config(config: dict[str, Any]) -> Road:
    """Rebuild a road from :meth:`Road.to_config` output (the inverse of ``to_config``).

    Unknown keys are rejected with :class:`InputError`, never ignored.

    Examples
    --------
    >>> road = ISO8608Road("E", seed=5)
    >>> road_from_config(road.to_config()) == road
    True
    """
    if not isinstance(config, dict) or "road" not in config:
        raise InputError(f"road config must be a dict with a 'road' key, got {config!r}"[:200])
    kind = config["road"]
    params = {k: v for k, v in config.items() if k != "road"}
    classes: dict[str, type] = {
        "paper": PaperRoad,
        "paper-random": FilteredWhiteNoiseRoad,
        "bump": BumpRoad,
        "sine": SineRoad,
    }
    if kind == "file":
        if sorted(params) != ["path"]:
            got = sorted(params)
            raise InputError(f"road config 'file' needs exactly the key 'path', got {got}")
        return CsvRoad.from_file(params["path"])
    if isinstance(kind, str) and re.fullmatch(r"iso-[A-Ha-h]", kind):
        params.setdefault("road_class", kind[-1].upper())
        if str(params["road_class"]).upper() != kind[-1].upper():
            raise InputError(
                f"road config {kind!r} has road_class {params['road_class']!r}; they must agree"
            )
        cls: type = ISO8608Road
    elif kind in classes:
        cls = classes[kind]
    else:
        raise InputError(f"unknown road {kind!r} in road config")
    try:
        return cls(**params)
    except TypeError as exc:
        raise InputError(f"road config {kind!r}: {exc}") from None
