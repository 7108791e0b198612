"""The batch kernel (issue 12, work in progress) against the engine, run by run."""

import numpy as np
import pytest

from semiactive import QuarterCar, default_damper, simulate
from semiactive.batch import CONSTANT, RUN, SKYHOOK_ONOFF, run_batch_kernel, window_boundaries
from semiactive.controllers import ConstantVoltage
from semiactive.laws import SkyhookOnOff
from semiactive.roads import PaperRoad

J = ("J1", "J2", "J3", "J4", "J5", "J6")


def test_batch_equals_simulate_for_every_run_and_window():
    car, d = QuarterCar(m2=350.0), default_damper()
    dt, n = 1e-4, 140000
    road = PaperRoad(seed=3)
    samples = road.profile(np.arange(2 * n + 1) * dt / 2)
    names = ["all", "adaptation", "bump"]
    spans = [(0.0, 14.0), *(road.stages()[s] for s in names[1:])]
    bnd, wi = window_boundaries([(round(a / dt), round(b / dt)) for a, b in spans])

    def row(ctrl, volt):
        return RUN.pack(**car.to_dict(), **{k: getattr(d, k) for k in ("sigma_a", "sigma_0",
                        "sigma_1", "sigma_2", "sigma_b", "a0", "v_max")}, controller=ctrl,
                        voltage=volt)  # fmt: skip

    params = np.array([row(CONSTANT, 0.0), row(CONSTANT, 3.0), row(SKYHOOK_ONOFF, 0.0)])
    out = np.zeros((3, len(names), 6))
    run_batch_kernel(params, samples, dt, n, bnd, wi, out)
    for i, ctrl in enumerate((ConstantVoltage(0.0), ConstantVoltage(3.0), SkyhookOnOff())):
        ref = simulate(road, ctrl, duration=14.0, dt=dt, vehicle=car)
        for w, name in enumerate(names):
            for j, key in enumerate(J):
                assert out[i, w, j] == pytest.approx(ref.indices[name][key], rel=1e-10,
                                                     abs=1e-14), (i, name, key)  # fmt: skip
