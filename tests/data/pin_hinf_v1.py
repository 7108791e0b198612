"""Pin the hinf trajectories for the frozen H-infinity matrices (step 2 of 2).

Run with the engine of commit 776516c (the last engine before its redesign), in a checkout of
that commit, after ``freeze_controllers.py``::

    git worktree add --detach /tmp/v1 776516c && pip install -e /tmp/v1
    python tests/data/pin_hinf_v1.py tests/data/engine_v1_regression.npz

It runs that engine with the clipped H-infinity controller of the frozen matrices ``hinf/Ad``
.. ``hinf/Dd`` (the identified damper, the paper road, seed 0, dt = 1e-4 s, 22 s) and replaces
the file's ``hinf`` trajectories (every 100th sample) and J1-J6 per stage, as the script of
commit c5f157e (``git show c5f157e:tests/data/pin_regression.py``) pinned the other three
controllers. The frozen matrices are what the synthesis gave on the machine that froze them; the
pin then no longer depends on the SLICOT search that produced them.
"""

from __future__ import annotations

import sys

import numpy as np

from semiactive import QuarterCar, default_damper, simulate
from semiactive.control.controllers import ForceTrackingController
from semiactive.experiments import stage_indices
from semiactive.models.roads import PaperRoad

SIGNALS = ("t", "d", "x1", "x2", "x1_dot", "x2_dot", "x2_ddot", "z", "f", "v")
STRIDE = 100


def main(path: str) -> None:
    out = dict(np.load(path))
    car, damper, dt = QuarterCar(), default_damper(), 1e-4
    ctrl = ForceTrackingController(*(out[f"hinf/{m}"] for m in ("Ad", "Bd", "Cd", "Dd")), damper)
    assert np.array_equal(ctrl.params(), out["hinf/params"]), "not the frozen controller"
    road = PaperRoad(seed=0)
    res = simulate(road, ctrl, duration=22.0, dt=dt, car=car, damper=damper)
    for s in SIGNALS:
        out[f"hinf/{s}"] = getattr(res, s)[::STRIDE].copy()
    for stage, js in stage_indices(res, road.stages()).items():
        out[f"hinf/J/{stage}"] = np.array([js[j] for j in sorted(js)])
    np.savez_compressed(path, **out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main(sys.argv[1])
