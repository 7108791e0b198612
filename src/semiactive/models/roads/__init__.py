"""Road profiles for the cars, equations (27)-(29) of the paper.

A road gives the vertical road displacement under the tyre, ``d(t)`` [m], as a function of time
``t`` [s] at the constant forward speed of the car. Every road here implements one small
interface:

* ``profile(t) -> d``: vectorised ``d(t)`` [m] for any array of finite times [s] (non-uniform,
  any length, any order);
* ``to_config() -> dict``: a JSON-serialisable dict with the key ``"road"`` (the name) and every
  parameter needed to rebuild the road exactly (:func:`road_from_config` does the rebuilding);
* ``name``: a short string;
* ``stages() -> dict[str, tuple[float, float]]``: named time windows [s] (only
  :class:`PaperRoad` has any).

The roads are

* :class:`FilteredWhiteNoiseRoad` — the paper's literal random road (29) ("paper-random");
* :class:`ISO8608Road` — a standard-conforming ISO 8608 random road, classes A-H ("iso-A" ..);
* :class:`BumpRoad` and :class:`SineRoad` — the deterministic pieces of (27);
* :class:`PaperRoad` — the paper's whole 22 s timeline (27) with its adaptation stage ("paper");
* :class:`CsvRoad` — a measured or designed profile read from a ``t,d`` CSV file.

Random roads are reproducible: the only source of randomness is the ``seed`` field (through
:func:`numpy.random.default_rng`), and the random process is generated on its own fixed time grid
``t_start + k dt_road`` and then interpolated linearly, so the realisation does not depend on the
times asked for, on how many are asked for or on the order of calls.

The roads live in one module per kind: :mod:`.base` (the interface), :mod:`.random`,
:mod:`.deterministic`, :mod:`.paper`, :mod:`.table` (CSV files) and :mod:`.factory` (roads by
name and from a configuration), and :mod:`.kernels` (the random roads' compiled kernels); every
public name is imported here.
"""

from __future__ import annotations

from semiactive.models.roads.base import Road
from semiactive.models.roads.deterministic import BumpRoad, SineRoad
from semiactive.models.roads.factory import (
    ROAD_NAMES,
    make_road,
    road_from_config,
    road_inputs_at,
    track_realization,
    vehicle_roads,
)
from semiactive.models.roads.paper import PAPER_DURATION, PaperRoad
from semiactive.models.roads.random import (
    ISO8608_CLASSES,
    ISO8608_N0,
    FilteredWhiteNoiseRoad,
    ISO8608Road,
)
from semiactive.models.roads.table import NEGATIVE_TIMES, CsvRoad, check_road_covers

__all__ = [
    "Road",
    "FilteredWhiteNoiseRoad",
    "ISO8608Road",
    "BumpRoad",
    "SineRoad",
    "PaperRoad",
    "CsvRoad",
    "vehicle_roads",
    "road_inputs_at",
    "make_road",
    "road_from_config",
    "track_realization",
    "check_road_covers",
    "ROAD_NAMES",
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "NEGATIVE_TIMES",
    "PAPER_DURATION",
]
