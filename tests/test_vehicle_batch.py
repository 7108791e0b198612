"""The vehicle batch engine (half and full car) against the engine, run by run."""

import dataclasses

import numpy as np
import pytest

from semiactive import default_damper, simulate
from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.control.registry import ControllerSetup, make_controller
from semiactive.core.errors import InputError, Outcome, SimulationError
from semiactive.models.roads import BumpRoad, PaperRoad, road_inputs_at, vehicle_roads
from semiactive.models.vehicles import FullCar, HalfCar, QuarterCar
from semiactive.sim.lanes import LANES
from semiactive.sim.vehicle_batch import (
    corner_form,
    run_vehicle_batch,
    vehicle_law,
    vehicle_run_row,
    vehicle_runs_in_batch,
)
from semiactive.studies.frequency import build_controller

DT = 1e-4
LAWS = ("passive", "constant", "skyhook-onoff", "add", "sh-add", "skyhook", "groundhook",
        "hybrid", "modal-skyhook", "lqr-clipped")  # fmt: skip


def _samples(car, road, n):
    return road_inputs_at(car, vehicle_roads(road, car), np.arange(2 * n + 1) * DT / 2)


def _reference(car, road, ctrl, duration, windows, **kw):
    out = simulate(vehicle_roads(road, car), ctrl, duration=duration, dt=DT, vehicle=car,
                   windows={k: (a * DT, b * DT) for k, (a, b) in windows.items()},
                   record_dt=duration / 2, **kw)  # fmt: skip
    return np.array([[out.indices[w][j] for j in INDEX_NAMES] for w in windows])


@pytest.mark.parametrize("kind", [HalfCar, FullCar])
def test_the_corner_form_is_the_cars_own_equations(kind):
    """``H Ks H^T + T = K`` and ``H Cs H^T = C`` with the cars' matrices (anti-roll bars, which
    couple the strokes, on the full car), the masses their diagonal."""
    car = kind(k_arb_front=1.2e4, k_arb_rear=3.0e3) if kind is FullCar else kind(a=1.3, b=1.5)
    M, C, K, H, L = car.matrices()
    cf = corner_form(car)
    nb = len(car.body_coordinates)
    T = np.zeros_like(K)
    T[nb:, nb:] = np.diag(cf.kt)
    assert np.allclose(H @ cf.ks @ H.T + T, K, rtol=0.0, atol=1e-12 * np.abs(K).max())
    assert np.allclose(H @ cf.cs @ H.T, C, rtol=0.0, atol=1e-12 * np.abs(C).max())
    assert np.array_equal(cf.hb, H[:nb]) and np.array_equal(np.diag(M), np.r_[cf.mb, cf.mw])
    assert np.array_equal(cf.kt, np.full(car.n_dampers, car.k_tyre))
    if kind is FullCar:  # the bar couples the left and right strokes of its axle
        assert cf.ks[0, 1] == pytest.approx(-1.2e4) and cf.ks[2, 3] == pytest.approx(-3.0e3)


def test_a_car_of_another_form_and_other_laws_are_refused():
    @dataclasses.dataclass(frozen=True)
    class Coupled(HalfCar):  # a mass matrix with a coupling term
        def matrices(self):
            M, C, K, H, L = super().matrices()
            M = M.copy()
            M[0, 2] = M[2, 0] = 1.0
            return M, C, K, H, L

    with pytest.raises(InputError, match="diagonal mass matrix"):
        corner_form(Coupled())

    def altered(change):
        @dataclasses.dataclass(frozen=True)
        class Altered(HalfCar):
            def matrices(self):
                M, C, K, H, L = (x.copy() for x in super().matrices())
                change(C, K, L)
                return M, C, K, H, L

        return Altered()

    def ground_spring(C, K, L):  # a spring from the body to the ground
        K[0, 0] += 1.0e3

    def tyre_damping(C, K, L):
        C[2, 2] += 100.0

    def road_on_the_body(C, K, L):
        L[0, 0] = -1.0e3

    for change, what in ((ground_spring, "K is not"), (tyre_damping, "C is not"),
                         (road_on_the_body, "road acts")):  # fmt: skip
        with pytest.raises(InputError, match=what):
            corner_form(altered(change))
    half, full = HalfCar(), FullCar()
    full_law = make_controller("skyhook", vehicle=full, dt=DT)
    with pytest.raises(InputError, match="full car"):
        vehicle_law(full_law, half)
    preview = make_controller("wheelbase-preview", vehicle=half, dt=DT)
    assert not vehicle_runs_in_batch(preview, half)
    with pytest.raises(InputError, match="does not run"):
        vehicle_law(preview, half)
    with pytest.raises(InputError, match="lag-free"):
        vehicle_run_row(half, dataclasses.replace(default_damper(), coil_tau=0.01),
                        make_controller("passive"))  # fmt: skip
    assert not vehicle_runs_in_batch(make_controller("skyhook", dt=DT), QuarterCar())


@pytest.mark.slow
@pytest.mark.parametrize("kind", [HalfCar, FullCar])
def test_every_law_equals_simulate_run_by_run(kind):
    """Every law the vehicle batch engine runs, on three cars of the kind in one block, gives
    simulate's J1-J6 in two windows to 1e-10: the nominal car, a heavier one, and one with
    another geometry (the same wheelbase, so the same road inputs; the law reads its body
    points by the nominal car's) and, on the full car,
    anti-roll bars (strokes coupled through ``Ks``) and a narrower rear track; ``constant`` at
    7.5 V, above the damper's 5 V."""
    d = default_damper()
    n = 4000
    road = PaperRoad(seed=4)
    samples = _samples(kind(), road, n)
    windows = {"all": (0, n), "part": (150, 2900)}
    other = (FullCar(k_arb_front=1.5e4, k_arb_rear=5.0e3, track_rear=1.45, k_rear=1.6e4)
             if kind is FullCar else HalfCar(a=1.2, b=HalfCar().a + HalfCar().b - 1.2,
                                             k_rear=HalfCar().k_rear * 0.8))  # fmt: skip
    cars = [kind(), kind(m_body=kind().m_body * 1.15), other]
    for name in LAWS:
        ctrl = build_controller(ControllerSetup(name, kind(), d, DT, {"voltage": 7.5}))
        res = run_vehicle_batch(kind(), np.array([vehicle_run_row(c, d, ctrl) for c in cars]),
                                samples, DT, windows)  # fmt: skip
        assert (res.outcome == 0).all(), name
        for i, car in enumerate(cars):
            ref = _reference(car, road, ctrl, n * DT, windows)
            assert np.allclose(res.indices[i], ref, rtol=1e-10, atol=1e-14), (name, i)


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "name", "n_ctrl", "n_delay"),
                         [(FullCar, "lqr-clipped", 20, 10), (HalfCar, "add", 4, 6),
                          (HalfCar, "hybrid", 3, 1), (FullCar, "modal-skyhook", 5, 0)])  # fmt: skip
def test_the_control_period_and_delay_are_the_engines(kind, name, n_ctrl, n_delay):
    """A decision every ``n_ctrl`` steps reaching the dampers ``n_delay`` steps later (a delay
    not a multiple of the period too; ADD's accelerometer and the observers over the period):
    simulate's indices, on the same road on both tracks."""
    car, d = kind(), default_damper()
    n = 3000
    road = BumpRoad(t_start=0.05)
    ctrl = make_controller(name, vehicle=car, dt=n_ctrl * DT)
    samples = road_inputs_at(car, vehicle_roads(road, car, "identical"),
                             np.arange(2 * n + 1) * DT / 2)  # fmt: skip
    res = run_vehicle_batch(car, vehicle_run_row(car, d, ctrl)[None], samples, DT,
                            {"all": (0, n)}, n_ctrl=n_ctrl, n_delay=n_delay)  # fmt: skip
    out = simulate(road, ctrl, duration=n * DT, dt=DT, vehicle=car, tracks="identical",
                   control_dt=n_ctrl * DT, delay=n_delay * DT, record_dt=n * DT / 2)  # fmt: skip
    ref = [out.indices["all"][j] for j in INDEX_NAMES]
    assert np.allclose(res.indices[0, 0], ref, rtol=1e-10, atol=1e-14)


@pytest.mark.slow
def test_a_failed_run_is_the_engines_failure_and_leaves_the_others_alone():
    """A 1.5 m bump takes the front stroke beyond its bound: the same outcome, step and message as
    simulate's, NaN indices; the other lanes of the block are as they are alone (to 1e-12:
    the failed lane may switch the block's decay from the polynomial to exp)."""
    car, d = HalfCar(), default_damper()
    n = 8000
    ctrl = make_controller("skyhook", vehicle=car, dt=DT)
    ok, bad = BumpRoad(), BumpRoad(height=1.5)
    rows = np.array([vehicle_run_row(car, d, ctrl)] * 3)
    samples = np.stack([_samples(car, ok, n), _samples(car, bad, n)])
    res = run_vehicle_batch(
        car, rows, samples, DT, {"all": (0, n)}, road_of_run=np.array([0, 1, 0])
    )
    with pytest.raises(SimulationError) as err:
        simulate(bad, ctrl, duration=n * DT, dt=DT, vehicle=car)
    assert res.outcome.tolist() == [0, err.value.outcome.value, 0]
    assert err.value.outcome == Outcome.STROKE_BOUND  # out of travel over the bump
    assert res.t_fail[1] == pytest.approx(err.value.t) and np.isnan(res.indices[1]).all()
    assert res.reason(1) in str(err.value)
    alone = run_vehicle_batch(car, rows[:1], samples[0], DT, {"all": (0, n)})
    assert np.allclose(res.indices[0], alone.indices[0], rtol=1e-12, atol=0.0)
    assert np.array_equal(res.indices[0], res.indices[2])


@pytest.mark.slow
def test_a_full_block_and_a_partial_block_agree():
    """LANES + 3 runs (a full block and a partial one, the lanes of the last copying its last
    run): each run's indices are those of the run alone."""
    car, d = HalfCar(), default_damper()
    n = 1500
    rng = np.random.default_rng(5)
    ctrl = make_controller("skyhook-onoff", vehicle=car, dt=DT)
    cars = [HalfCar(m_body=float(m)) for m in rng.uniform(600.0, 850.0, LANES + 3)]
    rows = np.array([vehicle_run_row(c, d, ctrl) for c in cars])
    samples = _samples(car, PaperRoad(seed=6), n)
    res = run_vehicle_batch(car, rows, samples, DT, {"all": (0, n)})
    for i in (0, LANES - 1, LANES, LANES + 2):
        alone = run_vehicle_batch(car, rows[i : i + 1], samples, DT, {"all": (0, n)})
        assert np.allclose(res.indices[i], alone.indices[0], rtol=1e-12, atol=0.0), i
