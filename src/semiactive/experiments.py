"""Experiments: thin compositions of car, damper, road, controllers, engine and metrics."""

from __future__ import annotations

import time
from collections.abc import Callable

from .controllers import ConstantVoltage, Controller, Passive
from .engine import SimulationResult, simulate
from .metrics import indices
from .roads import PaperRoad
from .vehicle import QuarterCar

__all__ = ["paper_experiment", "stage_indices"]


def stage_indices(result: SimulationResult, stages: dict[str, tuple[float, float]]) -> dict:
    """J1-J6 of ``result`` in each named window ``{stage: (t0, t1)}``."""
    return {name: indices(result, t0, t1) for name, (t0, t1) in stages.items()}


def paper_experiment(
    *,
    seed: int = 0,
    dt: float = 1e-4,
    car: QuarterCar | None = None,
    damper=None,
    controllers: dict[str, Controller] | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, SimulationResult], dict]:
    """The paper's timeline (adaptation on a random road 0-11 s, then the test profile (27)).

    Parameters
    ----------
    seed : int
        Seed of the random road stages.
    dt : float
        Engine step [s].
    controllers : dict, optional
        ``{name: controller}``; default passive and a constant mid-range voltage.
    progress : callable, optional
        Called with one line of text as each run starts and ends.

    Returns
    -------
    results : dict[str, SimulationResult]
    table : dict
        ``table[controller][stage][J1..J6]``.
    """
    road = PaperRoad(seed=seed)
    if controllers is None:
        controllers = {"passive": Passive(), "constant": ConstantVoltage(2.5)}
    results, table = {}, {}
    for i, (name, ctrl) in enumerate(controllers.items(), 1):
        t0 = time.perf_counter()
        if progress:
            progress(
                f"[{i}/{len(controllers)}] {name}: simulating {PaperRoad.PAPER_DURATION} s ..."
            )
        res = simulate(road, ctrl, duration=PaperRoad.PAPER_DURATION, dt=dt, car=car, damper=damper)
        results[name] = res
        table[name] = stage_indices(res, road.stages())
        if progress:
            progress(f"[{i}/{len(controllers)}] {name}: done in {time.perf_counter() - t0:.2f} s")
    return results, table
