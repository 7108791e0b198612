"""The bound optimal-preview on the half car: its model of a car with several dampers against
the quarter car's (a half car whose pitch inertia is m a b is two quarter cars), its objective
(the driver's seat's a_v) against the ISO indices, the replay of a two-damper schedule, and
the engine's replay of the bound's voltages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semiactive import simulate
from semiactive.analysis.metrics import SeatPoint, vehicle_indices
from semiactive.control.optimal import (
    VoltageSchedule,
    bound_cost,
    bound_state_layout,
    optimal_preview,
    we_state_space,
)
from semiactive.core.errors import InputError
from semiactive.models.roads import make_road
from semiactive.models.vehicles import FullCar, HalfCar, QuarterCar

pytest.importorskip("casadi")

ROAD, SEED = "iso-C", 11  # a seed the bound was not developed on


def _decoupled() -> HalfCar:
    car = HalfCar()
    return HalfCar(**{**car.to_dict(), "i_pitch": car.m_body * car.a * car.b})


def test_two_damper_schedule_replays_by_hand():
    """Interval by interval, every damper's voltage; the last ones held after the end."""
    sched = VoltageSchedule((1.0, 4.0, 2.0, 5.0), interval=2e-4, dampers=("front", "rear"))
    assert sched.record_names == ("v_plan_front", "v_plan_rear")
    v, rec = np.zeros(2), np.zeros(2)
    got = []
    for k in range(6):  # dt = 1e-4: two steps per interval
        sched.kernel(k, k * 1e-4, 1e-4, np.zeros(20), sched.params(), np.zeros(0), v, rec)
        got.append(tuple(v))
    assert got == [(1.0, 4.0)] * 2 + [(2.0, 5.0)] * 4
    with pytest.raises(InputError, match="a whole number per damper"):
        VoltageSchedule((1.0, 2.0, 3.0), 1e-3, dampers=("front", "rear"))
    with pytest.raises(InputError, match="cannot drive the quarter car"):
        simulate(make_road("bump"), sched, duration=0.01)


def test_we_state_space_is_the_analog_weighting():
    from semiactive.analysis.metrics import iso2631_we

    A, B, C, D = we_state_space()
    f = np.array([0.2, 1.0, 3.15, 16.0, 63.0])
    h = [(C @ np.linalg.solve(2j * np.pi * fi * np.eye(A.shape[0]) - A, B) + D)[0, 0] for fi in f]
    np.testing.assert_allclose(h, iso2631_we(f), rtol=1e-9)


def test_state_layout_of_each_car():
    """q, q', one z per damper, Wk (8), We (6) per rotation the car has."""
    assert bound_state_layout(QuarterCar()).sizes == {"q": 2, "q_dot": 2, "z": 1, "wk": 8,
                                                      "we": 0}  # fmt: skip
    assert bound_state_layout(HalfCar()).size == 4 + 4 + 2 + 8 + 6
    assert bound_state_layout(FullCar()).size == 7 + 7 + 4 + 8 + 12
    assert bound_state_layout(FullCar(), rotations=False).size == 7 + 7 + 4 + 8


def test_cost_of_a_vehicle_run_is_the_seats_a_v():
    """bound_cost of a half-car run: sqrt(seat a_w^2 + (0.40 We pitch'')^2), the ISO point
    vibration total value of vehicle_indices; without rotations the seat's a_w alone."""
    car = HalfCar()
    res = simulate(make_road(ROAD, seed=SEED), duration=1.0, vehicle=car)
    ind = vehicle_indices(res, 0.0, 1.0)
    assert bound_cost(res) == pytest.approx(math.hypot(ind["seat_a_w"], ind["pitch_a_w"]),
                                            rel=1e-9)  # fmt: skip
    assert bound_cost(res, rotations=False) == pytest.approx(ind["seat_a_w"], rel=1e-9)


@pytest.mark.slow  # three IPOPT solves (about 15 s)
def test_decoupled_half_car_bound_is_the_front_quarter_cars():
    """With pitch inertia m a b the half car's axles are two quarter cars; scored at the body
    point above the front axle (rotations off), the rear damper changes nothing of the cost.
    So the half car's model gives the front quarter car's voltages the quarter car's own
    objective (to rounding), and the two optima agree to IPOPT's acceptable stop (0.5 %; 0.15 %
    measured on this road). The quarter car's model gives the voltages and cost of the
    formulation written for the quarter car alone, which was validated, bit for bit (checked
    against the earlier code when the model was generalised), so this compares the half car's
    model with a validated one."""
    car = _decoupled()
    road, T = make_road(ROAD, seed=SEED), 0.3
    seat = SeatPoint(x=car.a, y=0.0)
    front = optimal_preview(road, T, vehicle=car.corner_cars()[0], starts={"passive": 0.0})
    n = front.v.shape[0]
    given = np.column_stack([front.v[:, 0], np.full(n, 2.5)])  # any rear voltage
    half = optimal_preview(road, T, vehicle=car, seat=seat, rotations=False,
                           starts={"front": given})  # fmt: skip
    (log,) = half.window_log
    objective = front.cost**2 * n * front.interval  # the sum of the intervals' costs
    assert log["start_objective"]["front"] == pytest.approx(objective, rel=1e-9)
    assert half.v.shape == (n, 2)
    assert half.cost == pytest.approx(front.cost, rel=5e-3)
    alone = optimal_preview(road, T, vehicle=car, seat=seat, rotations=False,
                            starts={"passive": 0.0})  # fmt: skip
    assert alone.cost == pytest.approx(front.cost, rel=5e-3)
    # the rear has no gradient: IPOPT's barrier alone moves it, to one value in every interval
    assert np.ptp(alone.v[:, 1]) < 1e-6


@pytest.mark.slow  # one IPOPT solve and the causal runs (about 20 s)
def test_half_car_bound_is_replayed_and_below_the_causal_laws():
    """The half car's bound (the driver's seat's a_v): its voltages replayed in the engine
    reproduce its cost within the benchmark's 0.5 %, and no causal law for any car, nor a
    constant voltage, does better on the same road."""
    from semiactive.control.registry import make_controller

    car = HalfCar()
    road, T = make_road(ROAD, seed=SEED), 0.6
    bound = optimal_preview(road, T, vehicle=car)
    replay = simulate(road, bound.controller(), duration=T, vehicle=car)
    assert bound_cost(replay) == pytest.approx(bound.cost, rel=5e-3)
    v = np.stack([replay.signals["v_front"], replay.signals["v_rear"]], axis=1)[:-1]
    np.testing.assert_array_equal(v[::20][: bound.v.shape[0]], bound.v)  # 20 steps per 2 ms
    costs = {n: bound_cost(simulate(road, make_controller(n, vehicle=car), duration=T,
                                    vehicle=car))
             for n in ("passive", "skyhook", "groundhook", "add", "lqr-clipped",
                       "modal-skyhook")}  # fmt: skip
    for volts in (1.0, 5.0):
        costs[f"{volts} V"] = bound_cost(
            simulate(road, make_controller("constant", voltage=volts), duration=T, vehicle=car)
        )
    best = min(costs, key=costs.get)
    assert bound.cost < costs[best], (bound.cost, best, costs[best])


@pytest.mark.slow  # two IPOPT solves (about 10 s)
def test_fixed_dampers_keep_their_voltages_and_only_constrain_the_bound():
    """The front damper fixed at a voltage history: it is kept exactly, the rear alone is
    optimised, and the result lies between the free bound and the fixed front with the rear
    at its start (both to IPOPT's acceptable stop, 0.5 %)."""
    car = HalfCar()
    road, T = make_road(ROAD, seed=SEED), 0.3
    n = round(T / 2e-3)
    front = np.where(np.arange(n) % 10 < 5, 5.0, 0.0)  # 10 ms pulses
    free = optimal_preview(road, T, vehicle=car, starts={"passive": 0.0})
    rear = optimal_preview(road, T, vehicle=car, starts={"passive": 0.0},
                           fixed={"front": front})  # fmt: skip
    assert rear.fixed == ("front",)
    np.testing.assert_array_equal(rear.v[:, 0], front)
    (log,) = rear.window_log
    start = math.sqrt(log["start_objective"]["passive"] / T)  # the rear at 0 V
    assert free.cost * (1 - 5e-3) <= rear.cost <= start * (1 + 1e-12)
    with pytest.raises(InputError, match="not one of the half car's"):
        optimal_preview(road, T, vehicle=car, fixed={"fl": 0.0})
    with pytest.raises(InputError, match=r"in \[0, 5\] V"):
        optimal_preview(road, T, vehicle=car, fixed={"rear": 7.0})
