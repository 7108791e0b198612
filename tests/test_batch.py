"""The batch kernel against the engine, run by run."""

import numpy as np
import pytest

from semiactive import QuarterCar, default_damper, simulate
from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.control import laws
from semiactive.control.controllers import ConstantVoltage
from semiactive.control.laws import SkyhookOnOff
from semiactive.core.errors import Outcome
from semiactive.models.roads import PaperRoad
from semiactive.sim.batch import LANES, RUN, run_batch, run_row


def test_batch_equals_simulate_for_every_run_and_window():
    d = default_damper()
    dt, n = 1e-4, 140000
    road = PaperRoad(seed=3)
    samples = road.profile(np.arange(2 * n + 1) * dt / 2)
    spans = {"all": (0.0, 14.0), **{s: road.stages()[s] for s in ("adaptation", "bump")}}
    windows = {k: (round(a / dt), round(b / dt)) for k, (a, b) in spans.items()}
    cases = [(QuarterCar(m2=350.0), ConstantVoltage(0.0)),
             (QuarterCar(m2=300.0), ConstantVoltage(3.0)),
             (QuarterCar(m2=420.0, k2=2.0e4), SkyhookOnOff()),
             (QuarterCar(m2=250.0), SkyhookOnOff(v_on=3.5)),
             (QuarterCar(m2=380.0), laws.ADD()),
             (QuarterCar(k2=1.8e4), laws.ADD(v_on=4.0)),
             (QuarterCar(m2=330.0), laws.SHADD(alpha=16.4)),
             (QuarterCar(m1=40.0), laws.SHADD(alpha=60.0))]  # fmt: skip
    res = run_batch(np.array([run_row(car, d, ctrl) for car, ctrl in cases]), samples, dt,
                    windows)  # fmt: skip
    assert (res.outcome == 0).all()
    for i, (car, ctrl) in enumerate(cases):
        ref = simulate(road, ctrl, duration=14.0, dt=dt, vehicle=car)
        for w, name in enumerate(windows):
            for j, key in enumerate(INDEX_NAMES):
                assert res.indices[i, w, j] == pytest.approx(ref.indices[name][key], rel=1e-10,
                                                             abs=1e-14), (i, name, key)  # fmt: skip


def test_the_force_tracking_laws_equal_simulate_with_their_own_damper_model():
    """Skyhook, groundhook, hybrid, clipped LQR and H-infinity (order 5, and a made-up order-2
    linear controller zero-padded to HINF_ORDER) in one block with a two-state law: each equal
    to simulate, with the inverse model and observer of a damper other than the car's, one with
    a v_max below the car's damper's and one above (both clips reached)."""
    from dataclasses import replace

    from semiactive.control.controllers import ForceTrackingController
    from semiactive.control.registry import make_controller

    plant = default_damper()
    model = replace(plant, sigma_0=0.8 * plant.sigma_0, sigma_2=1.2 * plant.sigma_2)
    dt, n = 1e-4, 60000
    road = PaperRoad(seed=4)
    samples = road.profile(np.arange(2 * n + 1) * dt / 2)
    windows = {"all": (0, n), "part": (10000, 45000)}
    order2 = ForceTrackingController(np.array([[0.99, 0.01], [-0.02, 0.97]]),
                                     np.arange(10.0).reshape(2, 5) * 1e-3,
                                     np.array([400.0, -250.0]),
                                     np.array([-900.0, 3000.0, -150.0, 1800.0, 200.0]),
                                     model)  # fmt: skip
    built = [make_controller(name, damper=model) for name in
             ("skyhook", "groundhook", "hybrid", "lqr-clipped", "hinf")]  # fmt: skip
    # the two clips: the model's v_max below the damper's (the inverse model's clip), above it
    # (the amplifier's)
    built[0] = make_controller("skyhook", damper=replace(model, v_max=2.0))
    built[4] = make_controller("hinf", damper=replace(model, v_max=9.0))
    cars = [QuarterCar(m2=330.0), QuarterCar(k2=1.8e4), QuarterCar(m1=40.0),
            QuarterCar(m2=400.0, c=500.0), QuarterCar(), QuarterCar(m2=280.0),
            QuarterCar()]  # fmt: skip
    ctrls = [*built, order2, SkyhookOnOff()]
    res = run_batch(np.array([run_row(c, plant, k) for c, k in zip(cars, ctrls, strict=True)]),
                    samples, dt, windows)  # fmt: skip
    assert (res.outcome == 0).all()
    peak = []
    for i, (car, ctrl) in enumerate(zip(cars, ctrls, strict=True)):
        ref = simulate(road, ctrl, duration=n * dt, dt=dt, vehicle=car, damper=plant,
                       windows={"all": (0.0, n * dt), "part": (1.0, 4.5)})  # fmt: skip
        peak.append(ref.v.max())
        assert peak[-1] > 0.5, ctrl.name  # the law does command a voltage
        for w, name in enumerate(windows):
            for j, key in enumerate(INDEX_NAMES):
                want = ref.indices[name][key]
                assert res.indices[i, w, j] == pytest.approx(want, rel=1e-10, abs=1e-14), (
                    ctrl.name, name, key)  # fmt: skip
    # each clip is reached: skyhook's at 2 V (its model's v_max), hinf's at 5 V (the damper's)
    assert peak[0] == 2.0 and peak[4] == plant.v_max
    # the model matters: the same laws inverted with the car's own damper differ
    own = run_batch(np.array([run_row(cars[0], plant, make_controller("skyhook"))]), samples,
                    dt, windows)  # fmt: skip
    assert not np.allclose(own.indices[0], res.indices[0], rtol=1e-6)


def test_a_controller_the_batch_does_not_run_gets_a_clear_error():
    from semiactive.control.controllers import ForceTrackingController
    from semiactive.control.registry import make_controller
    from semiactive.core.errors import InputError
    from semiactive.sim.batch import HINF_ORDER, batch_law, runs_in_batch

    adaptive = make_controller("adaptive")
    assert not runs_in_batch(adaptive)
    with pytest.raises(InputError, match="does not run AdaptiveController"):
        run_row(QuarterCar(), default_damper(), adaptive)
    big = HINF_ORDER + 1
    high = ForceTrackingController(np.eye(big) * 0.5, np.zeros((big, 5)), np.zeros(big),
                                   np.zeros(5), default_damper())  # fmt: skip
    with pytest.raises(InputError, match=f"up to order {HINF_ORDER}, not {big}"):
        batch_law(high)

    class MySkyhook(SkyhookOnOff):  # a subclass may change the law: not the batch's
        pass

    assert not runs_in_batch(MySkyhook()) and runs_in_batch(SkyhookOnOff())


def test_lanes_are_independent_and_a_diverged_run_is_reported():
    """A run's indices do not depend on the runs in its block, and one that diverges (a
    negative damper coefficient pumps energy in) gets its outcome and NaN, alone."""
    car, d = QuarterCar(), default_damper()
    dt, n = 1e-4, 20000
    samples = PaperRoad(seed=0).profile(np.arange(2 * n + 1) * dt / 2)
    windows = {"all": (0, n)}
    good = run_row(car, d, SkyhookOnOff())
    bad = good.copy()
    bad[RUN.offset("sigma_2")] = -2.0e5
    block = np.array([good] * (LANES + 3))
    block[5] = bad
    res = run_batch(block, samples, dt, windows)
    alone = run_batch(good[None], samples, dt, windows)
    assert res.outcome[5] != Outcome.SUCCESS and np.isnan(res.indices[5]).all()
    assert 0.0 < res.t_fail[5] < n * dt and "diverged" in res.reason(5)
    ok = np.delete(np.arange(len(block)), 5)
    assert (res.outcome[ok] == 0).all() and res.reason(0) == ""
    assert np.array_equal(res.indices[ok], np.repeat(alone.indices, len(ok), axis=0))


def test_the_threads_give_the_one_thread_indices_to_the_last_bit():
    """Blocks spread over two threads and one thread alone run the same compiled kernel: the
    same bits (a sweep's table must not depend on where it ran)."""
    import numba

    from semiactive.control.registry import make_controller

    d, dt, n = default_damper(), 1e-4, 4000
    samples = PaperRoad(seed=2).profile(np.arange(2 * n + 1) * dt / 2)
    laws = [make_controller(name) for name in ("skyhook", "hinf", "sh-add", "lqr-clipped")]
    rows = np.array([run_row(QuarterCar(m2=250.0 + 2.0 * i), d, laws[i % 4])
                     for i in range(3 * LANES + 5)])  # fmt: skip
    one = run_batch(rows, samples, dt, {"all": (0, n)}, parallel=False)
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread only")
    threads = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        many = run_batch(rows, samples, dt, {"all": (0, n)}, parallel=True)
    finally:
        numba.set_num_threads(threads)
    assert (one.outcome == 0).all() and np.array_equal(one.indices, many.indices)


def test_several_roads_in_one_call_equal_one_road_at_a_time():
    car, d = QuarterCar(), default_damper()
    dt, n = 1e-4, 5000
    roads = np.array([PaperRoad(seed=s).profile(np.arange(2 * n + 1) * dt / 2)
                      for s in (0, 1)])  # fmt: skip
    rows = np.array([run_row(car, d, SkyhookOnOff()), run_row(car, d, ConstantVoltage(1.0))] * 3)
    which = np.array([0, 1, 1, 0, 1, 0])
    both = run_batch(rows, roads, dt, {"all": (0, n)}, road_of_run=which)
    for r in (0, 1):
        alone = run_batch(rows[which == r], roads[r], dt, {"all": (0, n)}, parallel=False)
        assert np.array_equal(both.indices[which == r], alone.indices)
    assert not np.allclose(both.indices[0], both.indices[2])  # one law, two roads
    with pytest.raises(ValueError, match="road_of_run"):
        run_batch(rows, roads, dt, {"all": (0, n)})


def test_batch_matches_the_numpy_twin_of_the_scheme():
    """The batch kernel against the obvious NumPy implementation of the engine's split scheme
    (tests/naive.py), at two held voltages: J1-J3 from the twin's coordinates (trapezoid)."""
    from scipy.integrate import trapezoid

    from naive import lugre_force, lugre_update, split_scheme

    car, d = QuarterCar(m2=380.0, c=500.0), default_damper()
    p = d.as_array()
    dt, n = 1e-4, 3000
    road = PaperRoad(seed=5)
    t_half = np.arange(2 * n + 1) * dt / 2
    samples = road.profile(t_half)
    rows = np.array([run_row(car, d, ConstantVoltage(v)) for v in (0.0, 4.0)])
    res = run_batch(rows, samples, dt, {"all": (0, n)})
    for i, v in enumerate((0.0, 4.0)):
        q = split_scheme(car.matrices(), [lambda s, x, xd, v: lugre_force(p, s[0], xd, v)],
                         [lambda s, x, xd, v, h: lugre_update(p, s, x, xd, v, h)], [[0.0]],
                         lambda t: road.profile(np.array([t])), [v], dt, n)  # fmt: skip
        x1, x2, dd = q[:, 0], q[:, 1], samples[::2]

        def rms(y):
            return np.sqrt(trapezoid(y**2, dx=dt))

        twin = [rms(x2) / rms(dd), rms(x2 - x1) / rms(dd), rms(x1) / rms(dd)]
        assert res.indices[i, 0, :3] == pytest.approx(twin, rel=1e-9), v


class _Cliff:
    """A road that rises 1000 m in 1 ms from t = 10 ms: the wheel is thrown past its velocity
    bound and its tyre past its deflection bound between two checks."""

    name = "cliff"

    def profile(self, t):
        return np.clip((np.asarray(t, dtype=float) - 0.01) / 1e-3, 0.0, 1.0) * 1000.0


def _fail_both_ways(road, dt=1e-4, n=400):
    """The default car at 0 V on ``road`` through ``simulate`` (its ``SimulationError``) and
    through the batch engine (its ``BatchResult``)."""
    from semiactive import SimulationError

    with pytest.raises(SimulationError) as info:
        simulate(road, ConstantVoltage(0.0), duration=n * dt, dt=dt)
    samples = road.profile(np.arange(2 * n + 1) * dt / 2)
    row = run_row(QuarterCar(), default_damper(), ConstantVoltage(0.0))
    return info.value, run_batch(row[None], samples, dt, {"all": (0, n)})


def test_a_car_past_several_bounds_at_once_gets_one_status_through_both_engines():
    """The same car on the same road through ``simulate`` and the batch engine: the same
    outcome, step, coordinate and message. At the failing check the wheel's velocity is beyond
    50 m/s and its tyre deflection far beyond 1 m; the documented precedence (non-finite,
    velocity, stroke, tyre) names the velocity of x1 (the engine used to say the tyre, the batch
    the velocity)."""
    dt = 1e-4
    err, res = _fail_both_ways(_Cliff(), dt)
    assert err.outcome == Outcome.VELOCITY_BOUND == res.outcome[0]
    assert err.t == res.t_fail[0] and str(err) == res.reason(0)
    assert "the velocity of x1 left +-50 m/s" in str(err)
    # several bounds at once: the tyre deflection at the failing step, from the road and the
    # wheel's last recorded position (it cannot have moved more than 50 m/s * dt since)
    x1_last = err.result.x1[-1]
    tyre = abs(_Cliff().profile(err.t) - x1_last) - 50.0 * dt
    assert tyre > 10.0 and err.result.t[-1] == pytest.approx(err.t - dt)


class _Overflow:
    """A road that jumps to 1e308 m at 10.05 ms: the next step's state is infinite."""

    name = "overflow"

    def profile(self, t):
        return np.where(np.asarray(t, dtype=float) >= 0.01005, 1e308, 0.0)


def test_a_non_finite_state_is_found_at_the_same_step_by_both_engines():
    """NaN and infinity are caught at every step by both engines (the bounds every 8): the
    same outcome, step and message, at a step that is not a multiple of 8."""
    dt = 1e-4
    err, res = _fail_both_ways(_Overflow(), dt)
    assert err.outcome == Outcome.NONFINITE_STATE == res.outcome[0]
    assert err.t == res.t_fail[0] and str(err) == res.reason(0)
    assert round(err.t / dt) % 8 != 0 and 0.01 < err.t < 0.0104
