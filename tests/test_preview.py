"""The law wheelbase-preview: its road estimate written out by hand and exact with exact
sensors, its noise against the closed form, its preview gain optimal on the linear car with an
ideal actuator (a NumPy closed loop), which road input previews which, and bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from semiactive import simulate
from semiactive.control.laws import lqr_design, static_shift
from semiactive.control.preview import (
    estimate_noise,
    preview_gains,
    preview_sources,
    preview_weights,
    road_estimator,
)
from semiactive.control.registry import make_controller
from semiactive.core.errors import InputError
from semiactive.models.roads import make_road
from semiactive.models.vehicles import FullCar, HalfCar, QuarterCar

ROAD, SEED = "iso-C", 5


def test_road_estimate_is_the_front_wheels_force_balance_by_hand():
    """Half car: d^_front = x_w + (m_w x_w'' - k_f x - c_f x' - f) / k_t, from the front
    corner's sensors alone (its wheel, its damper's stroke, rod velocity and load cell, its
    wheel accelerometer), written out here; no body coordinate and no road is read, and the
    rear row is empty."""
    car = HalfCar()
    names = car.measurement_names()
    rng = np.random.default_rng(1)
    meas = rng.normal(size=len(names))
    m = dict(zip(names, meas, strict=True))
    want = m["x_front"] + (car.m_front * m["x_front_ddot"] - car.k_front * m["stroke_front"]
                           - car.c_front * m["stroke_dot_front"]
                           - m["f_meas_front"]) / car.k_tyre  # fmt: skip
    E = road_estimator(car)
    assert E[0] @ meas == pytest.approx(want, rel=1e-12)
    read = {names[k] for k in np.flatnonzero(E[0])}
    assert read == {"x_front", "x_front_ddot", "stroke_front", "stroke_dot_front", "f_meas_front"}
    assert np.all(E[1] == 0.0)
    # the noise: sqrt(sum of coefficient^2 sigma^2), here two sensors by hand
    noise = {"x_front": 1e-4, "f_meas_front": 10.0}
    by_hand = math.hypot(1e-4, 10.0 / car.k_tyre)
    assert estimate_noise(car, noise)[0] == pytest.approx(by_hand, rel=1e-12)


def test_each_rear_input_previews_its_own_tracks_front():
    """Full car: rear left from front left, rear right from front right, wheelbase / speed
    later in control periods; the quarter car has nothing to preview."""
    car = FullCar()
    source, lag = preview_sources(car, 1e-4)
    n = round((car.a + car.b) / car.speed / 1e-4)
    assert list(source) == [0, 1, 0, 1] and list(lag) == [0, 0, n, n]
    with pytest.raises(InputError, match="rear wheels"):
        preview_sources(QuarterCar(), 1e-4)
    with pytest.raises(InputError, match="designed for the half or full car"):
        make_controller("wheelbase-preview")
    with pytest.raises(InputError, match="preview_front must be true or false"):
        make_controller("wheelbase-preview", vehicle=HalfCar(), preview_front="yes")


def _closed_loop_cost(car, W, road, T: float, dt: float) -> float:
    """The LQR criterion of the linear car with an ideal force actuator, f = -K xi - the
    feed-forward of W on the exact rear road, in NumPy (exact discretisation of xi' = A xi + B
    f + E d' with f and d' held over each step)."""
    from scipy.linalg import expm

    design = lqr_design(car, preview_weights())
    S = static_shift(car)
    _, lag = preview_sources(car, dt)
    n_lag = int(lag[1])
    A, B = design.A, design.B
    n2 = A.shape[0]
    E = np.vstack([-S, np.zeros((n2 // 2, S.shape[1]))])
    big = np.zeros((n2 + B.shape[1] + 2, n2 + B.shape[1] + 2))
    big[:n2, :n2], big[:n2, n2 : n2 + B.shape[1]], big[:n2, n2 + B.shape[1] :] = A, B, E
    Phi = expm(big * dt)
    Ad, Bd, Ed = Phi[:n2, :n2], Phi[:n2, n2 : n2 + B.shape[1]], Phi[:n2, n2 + B.shape[1] :]
    t = np.arange(round(T / dt) + n_lag + 2) * dt
    front = road.profile(t)
    rear = np.concatenate([np.zeros(n_lag), front])[: t.size]
    xi, J = np.zeros(n2), 0.0
    for k in range(round(T / dt)):
        f = -design.K @ xi
        past = front[k - np.arange(n_lag + 1)] * (k - np.arange(n_lag + 1) >= 0)
        f = f - W[:, 1, :] @ past
        J += (xi @ design.Q @ xi + 2 * xi @ design.N @ f + f @ design.R @ f) * dt
        rate = np.array([front[k + 1] - front[k], rear[k + 1] - rear[k]]) / dt
        xi = Ad @ xi + Bd @ f + Ed @ rate
    return J / T


@pytest.mark.slow  # five closed-loop runs in NumPy (about 10 s)
def test_the_preview_gain_is_optimal_on_the_linear_car():
    """With an ideal actuator the feed-forward lowers the LQR criterion, and scaling it by
    0.7 or 1.3 (or flipping it) raises it again: W is the optimum, not merely a help."""
    car, dt, T = HalfCar(), 1e-3, 3.0
    road = make_road(ROAD, seed=SEED)
    W = preview_gains(car, dt, preview_weights())
    costs = {s: _closed_loop_cost(car, s * W, road, T, dt) for s in (0.0, 0.7, 1.0, 1.3, -1.0)}
    assert costs[1.0] < 0.9 * costs[0.0], costs  # (24 % lower on ISO C seeds 1, 2 at 1e-4 s)
    assert costs[1.0] < min(costs[0.7], costs[1.3]) and costs[-1.0] > costs[0.0], costs


@pytest.mark.slow  # two engine compilations
def test_with_exact_sensors_the_estimate_is_the_road_and_without_preview_it_is_lqr_clipped():
    """Exact sensors: the estimate under the front wheel is the road to rounding, under the
    rear the same road wheelbase / speed later; with the feed-forward set to zero the law's
    LQR force is lqr-clipped's (same weights) on the true road."""
    car = HalfCar()
    road = make_road(ROAD, seed=SEED)
    law = make_controller("wheelbase-preview", vehicle=car)
    res = simulate(road, law, duration=1.0, vehicle=car)
    scale = np.max(np.abs(res.signals["d_front"]))
    for k in ("front", "rear"):
        np.testing.assert_allclose(res.record[f"d_hat_{k}"], res.signals[f"d_{k}"], rtol=0,
                                   atol=1e-12 * scale)  # fmt: skip
    assert np.sqrt(np.mean(res.record["f_pre_rear"] ** 2)) > 10.0  # [N]: it does act
    assert np.all(res.record["f_pre_front"] == 0.0)
    plain = simulate(road, replace(law, W=np.zeros_like(law.W)), duration=1.0, vehicle=car)
    lqr = simulate(road, make_controller("lqr-clipped", vehicle=car, weights=preview_weights()),
                   duration=1.0, vehicle=car)  # fmt: skip
    for k in ("front", "rear"):
        f, g = plain.record[f"f_lqr_{k}"], lqr.record[f"f_lqr_{k}"]
        np.testing.assert_allclose(f, g, rtol=0, atol=1e-9 * np.max(np.abs(g)))


@pytest.mark.slow  # one engine compilation
def test_noisy_sensors_give_the_predicted_estimate_noise():
    """With the sensor noise of a mismatch study the estimate's error is white noise of the
    closed-form standard deviation (within 5 %: 10 000 samples), at the front and, later, at
    the rear."""
    car = HalfCar()
    noise = {"x_front": 1e-4, "stroke_front": 1e-4, "x_front_dot": 5e-3,
             "stroke_dot_front": 5e-3, "f_meas_front": 10.0, "x_front_ddot": 0.05}  # fmt: skip
    want = estimate_noise(car, noise)[0]
    res = simulate(make_road(ROAD, seed=SEED), make_controller("wheelbase-preview", vehicle=car),
                   duration=1.0, vehicle=car, sensor_noise=noise, noise_seed=3)  # fmt: skip
    err = res.record["d_hat_front"] - res.signals["d_front"]
    assert np.std(err) == pytest.approx(want, rel=0.05)
    lag = preview_sources(car, 1e-4)[1][1]
    rear = res.record["d_hat_rear"][lag:] - res.signals["d_rear"][lag:]
    np.testing.assert_allclose(rear, err[: rear.size], rtol=0, atol=1e-12)


@pytest.mark.slow  # one engine compilation (the full car)
def test_full_car_rear_corners_preview_their_own_tracks():
    """Full car on two independent tracks, exact sensors: each corner's estimate is the road
    under its own wheel (the rear ones from the front of their own track), to rounding."""
    car = FullCar()
    res = simulate(make_road(ROAD, seed=SEED), make_controller("wheelbase-preview", vehicle=car),
                   duration=0.5, vehicle=car)  # fmt: skip
    assert not np.allclose(res.signals["d_fl"], res.signals["d_fr"])  # two tracks
    for c in car.damper_names:
        d = res.signals[f"d_{c}"]
        np.testing.assert_allclose(res.record[f"d_hat_{c}"], d, rtol=0,
                                   atol=1e-12 * np.max(np.abs(d)))  # fmt: skip
    assert np.all(res.record["f_pre_fl"] == 0.0) and np.any(res.record["f_pre_rr"] != 0.0)
