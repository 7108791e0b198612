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


def vehicle_roads(road, vehicle, tracks: str = "independent") -> tuple:
    """The road of each track of ``vehicle`` (:attr:`~semiactive.models.vehicles.Vehicle.n_tracks`
    of them): ``road`` itself if it is a sequence of that many roads, else ``road`` on every
    track (``tracks="identical"``) or its :func:`track_realization` per track
    (``"independent"``)."""
    if isinstance(road, list | tuple):
        roads = tuple(road)
        if len(roads) != vehicle.n_tracks:
            raise InputError(f"the {vehicle.name} car runs on {vehicle.n_tracks} track(s), "
                             f"got {len(roads)} roads")  # fmt: skip
        return roads
    if tracks not in ("independent", "identical"):
        raise InputError(f"tracks must be 'independent' or 'identical', got {tracks!r}")
    if tracks == "identical" or vehicle.n_tracks == 1:
        return (road,) * vehicle.n_tracks
    return tuple(track_realization(road, i) for i in range(vehicle.n_tracks))


def road_inputs_at(vehicle, roads: tuple, t: np.ndarray) -> np.ndarray:
    """Every road input of ``vehicle`` at the times ``t`` [s], shape ``(inputs, len(t))`` [m]:
    input ``i`` is its track's road ``delay_i`` seconds earlier
    (:meth:`~semiactive.models.vehicles.Vehicle.road_inputs`; ``roads`` from
    :func:`vehicle_roads`). A road with non-finite values is an :class:`InputError`."""
    t = np.asarray(t, dtype=float)
    inputs = vehicle.road_inputs()
    out = np.empty((len(inputs), t.size))
    for i, ri in enumerate(inputs):
        d_i = np.asarray(roads[ri.track].profile(t - ri.delay if ri.delay else t), dtype=float)
        if d_i.shape != t.shape or not np.all(np.isfinite(d_i)):
            name = getattr(roads[ri.track], "name", roads[ri.track])
            raise InputError(f"road {name!r} returned non-finite values")
        out[i] = d_i
    return out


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
