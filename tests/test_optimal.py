"""The bound optimal-preview (CasADi, IPOPT): its three checks on a road it was not developed on,
the replay controller on a hand-checked sequence, and its bad input."""

import math

import numpy as np
import pytest

from semiactive import InputError, simulate
from semiactive.controllers import make_controller
from semiactive.optimal import VoltageSchedule, bound_cost, optimal_preview, wk_state_space
from semiactive.registry import CONTROLLERS
from semiactive.roads import make_road

# the module fixture runs once: every test of this module on one xdist worker
pytestmark = pytest.mark.xdist_group("optimal")

pytest.importorskip("casadi")

ROAD, SEED, T = "iso-C", 7, 0.6  # a seed not used while the bound was developed (3)


@pytest.fixture(scope="module")
def bound():
    return optimal_preview(make_road(ROAD, seed=SEED), T)


def test_schedule_replays_by_hand():
    sched = VoltageSchedule((1.0, 2.0, 3.0), interval=2e-4)
    v, rec = np.zeros(1), np.zeros(1)
    got = []
    for k in range(8):  # dt = 1e-4: two steps per value, the last one held after the end
        sched.kernel(k, k * 1e-4, 1e-4, np.zeros(9), sched.params(), np.zeros(0), v, rec)
        got.append(v[0])
    assert got == [1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 3.0, 3.0]
    with pytest.raises(InputError, match="voltages >= 0"):
        VoltageSchedule((1.0, -0.5), 1e-3)


def test_wk_state_space_is_the_analog_weighting():
    from semiactive.metrics import iso2631_wk

    A, B, C, D = wk_state_space()
    f = np.array([0.5, 1.0, 5.0, 12.5, 40.0])
    h = [(C @ np.linalg.solve(2j * np.pi * fi * np.eye(8) - A, B) + D)[0, 0] for fi in f]
    np.testing.assert_allclose(h, iso2631_wk(f), rtol=1e-9)


@pytest.mark.slow
def test_bound_below_every_causal_controller(bound):
    road = make_road(ROAD, seed=SEED)
    names = ["passive", *CONTROLLERS.names(tag="benchmark"), "hinf"]
    costs = {n: bound_cost(simulate(road, make_controller(n), duration=T)) for n in names}
    for v in (1.0, 2.5, 5.0):
        costs[f"{v} V"] = bound_cost(simulate(road, make_controller("constant", voltage=v),
                                              duration=T))  # fmt: skip
    best = min(costs, key=costs.get)
    assert bound.cost < costs[best], (bound.cost, best, costs[best])
    assert np.all((bound.v >= 0) & (bound.v <= 5.0))


@pytest.mark.slow
def test_bound_replayed_in_the_engine_reproduces_its_cost(bound):
    res = simulate(make_road(ROAD, seed=SEED), bound.controller(), duration=T)
    assert bound_cost(res) == pytest.approx(bound.cost, rel=0.02)
    # the voltage of interval i at every one of its 20 steps: the first and the last
    v = res.signals["v"][:-1]  # (the last sample starts no step)
    n = v.size // 20
    np.testing.assert_array_equal(v[::20][:n], bound.v[:n])
    np.testing.assert_array_equal(v[19::20][:n], bound.v[:n])


@pytest.mark.slow
def test_refining_the_discretization_changes_the_cost_by_under_1_percent(bound):
    fine = optimal_preview(make_road(ROAD, seed=SEED), T, interval=1e-3, substeps=2)
    assert fine.cost == pytest.approx(bound.cost, rel=0.01)
    assert fine.cost <= bound.cost * (1 + 1e-3)  # more freedom can only help (to tolerance)


@pytest.mark.slow
def test_weighted_variant_trades_comfort_for_road_holding(bound):
    """The comfort / road-holding weighted variant (rho > 0): its own cost is reproduced by the
    replay, its tyre load is lower than the comfort bound's and its a_w not lower."""
    road = make_road(ROAD, seed=SEED)
    mixed = optimal_preview(road, T, rho=2.0)
    res_c = simulate(road, bound.controller(), duration=T)
    res_m = simulate(road, mixed.controller(), duration=T)
    assert bound_cost(res_m, rho=2.0) == pytest.approx(mixed.cost, rel=0.02)

    def tyre(res):
        car = res.vehicle
        return math.sqrt(np.mean((car.k1 * (res.x1 - res.d)) ** 2))

    assert tyre(res_m) < tyre(res_c)
    assert bound_cost(res_m) >= bound_cost(res_c) * (1 - 1e-3)


@pytest.mark.slow
def test_literal_objective_integral_of_body_acceleration_squared():
    """wk=False minimises the integral of x2''^2 itself (J4^2): below every causal law's J4."""
    road = make_road(ROAD, seed=SEED)
    b = optimal_preview(road, 0.3, wk=False)
    res = simulate(road, b.controller(), duration=0.3)
    assert bound_cost(res, wk=False) == pytest.approx(b.cost, rel=0.02)
    for name in ("passive", "skyhook", "add", "lqr-clipped"):
        other = simulate(road, make_controller(name), duration=0.3)
        assert b.cost < bound_cost(other, wk=False), name


def test_bad_input():
    road = make_road("bump")
    with pytest.raises(InputError, match="duration"):
        optimal_preview(road, -1.0)
    with pytest.raises(InputError, match="substeps"):
        optimal_preview(road, 1.0, substeps=0)
    with pytest.raises(InputError, match="offline bound"):
        make_controller("optimal-preview")
