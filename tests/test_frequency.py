"""Savaresi's frequency-domain gains: for a linear car they are the moduli of its transfer
functions (python-control), and the nonlinear MR car's are reported per controller."""

import numpy as np
import pytest

from semiactive import InputError, LinearDamper, QuarterCar
from semiactive.control.registry import make_controller
from semiactive.studies.frequency import frequency_response


def test_linear_car_gains_are_its_transfer_functions():
    import control

    car, c = QuarterCar(), 1500.0
    f = np.array([0.7, 1.2, 3.0, 8.0, 11.0, 20.0])
    fr = frequency_response(make_controller("passive"), f, damper=LinearDamper(c))
    M, C, K, H, L = car.matrices()
    Minv = np.linalg.inv(M)
    Ct = C + c * (H @ H.T)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ Ct]])
    B = np.vstack([np.zeros((2, 1)), -Minv @ L])
    out = np.vstack([A[3], car.k1 / car.weight * np.array([1.0, 0, 0, 0])])
    D = np.vstack([B[3], [[-car.k1 / car.weight]]])
    sys_ = control.ss(A, B, out, D)
    resp = sys_(2j * np.pi * f)  # (outputs, inputs, freqs)
    np.testing.assert_allclose(fr.acc, np.abs(resp[0, 0]), rtol=1e-3)
    # the road amplitudes: 0.02 m/s of road velocity at every frequency, A = 0.02 / (2 pi f)
    np.testing.assert_allclose(fr.amplitude, 0.02 / (2 * np.pi * f), rtol=1e-15)
    np.testing.assert_allclose(fr.tyre, np.abs(resp[1, 0]), rtol=1e-3)


def test_bad_frequencies():
    with pytest.raises(InputError, match="positive numbers"):
        frequency_response(make_controller("passive"), [1.0, -2.0])


def _resp(f, acc, tyre=None):
    from semiactive.studies.frequency import FrequencyResponse

    f = np.asarray(f, dtype=float)
    acc = np.asarray(acc, dtype=float)
    return FrequencyResponse(
        f, 0.02 / (2 * np.pi * f), acc, acc if tyre is None else np.asarray(tyre, dtype=float)
    )


def test_crossing_frequency_by_hand():
    from semiactive.studies.frequency import crossing_frequency

    f = [1.0, 2.0, 4.0, 8.0]
    low = _resp(f, [1.0, 1.0, 1.0, 1.0])
    # high is worse (x e) at 1 and 2 Hz, better (x 1/e) at 4 and 8 Hz: the log ratio goes
    # 1 -> -1 between 2 and 4 Hz, so the crossing is at the log-midpoint sqrt(8) Hz
    high = _resp(f, np.exp([1.0, 1.0, -1.0, -1.0]))
    assert crossing_frequency(low, high) == pytest.approx(np.sqrt(8.0))
    # the other way round there is no frequency above which the second law is better
    with pytest.raises(InputError, match="never becomes the better"):
        crossing_frequency(high, low)


def test_crossing_frequency_picks_the_crossing_that_pays():
    from semiactive.studies.frequency import crossing_frequency

    f = np.geomspace(0.5, 20.0, 9)
    low = _resp(f, np.ones(9))
    # a one-point dip of `high` at the second frequency, then better from the sixth on: the
    # first crossing would switch to `high` where it is mostly worse
    r = np.array([1, -0.1, 1, 1, 1, -1, -1, -1, -1], dtype=float)
    fx = crossing_frequency(low, _resp(f, np.exp(r)))
    assert f[4] < fx < f[5]


def test_band_indices_are_one_for_passive_and_scale():
    from semiactive.studies.frequency import band_indices

    f = np.geomspace(0.5, 25.0, 12)
    p = _resp(f, np.linspace(1.0, 3.0, 12), np.linspace(2.0, 1.0, 12))
    assert band_indices(p, p) == pytest.approx({"comfort": 1.0, "road_holding": 1.0})
    half = _resp(f, 0.5 * p.acc, 2.0 * p.tyre)
    assert band_indices(half, p) == pytest.approx({"comfort": 0.5, "road_holding": 2.0})


@pytest.mark.slow
def test_shadd_default_is_the_measured_crossing():
    """The constant behind sh-add's default alpha is what the measurement gives today."""
    from semiactive.control.laws import SHADD_CROSSING_HZ
    from semiactive.studies.frequency import shadd_crossing

    assert shadd_crossing() == pytest.approx(SHADD_CROSSING_HZ, abs=5e-3)


def test_band_indices_weight_comfort_by_wk_from_the_standards_table():
    """Two frequencies, 1 and 5 Hz, where ISO 2631-1 Table 3 gives |Wk| = 0.482 and 1.039. A
    response equal to passive's at 1 Hz and zero at 5 Hz: with the trapezoidal rule on two
    points the widths cancel, so comfort^2 = Wk(1)^2 / (Wk(1)^2 + Wk(5)^2) = 0.232324 /
    (0.232324 + 1.079521) = 0.177097, comfort = 0.42083 (0.70711 without the weighting). Road
    holding is not weighted: the same pattern gives sqrt(1/2). The table's three digits bound
    the error at about 0.2 %."""
    from semiactive.studies.frequency import band_indices

    f = [1.0, 5.0]
    passive = _resp(f, [1.0, 1.0], [1.0, 1.0])
    resp = _resp(f, [1.0, 0.0], [1.0, 0.0])
    got = band_indices(resp, passive)
    assert got["comfort"] == pytest.approx(0.42083, rel=2e-3)
    assert got["road_holding"] == pytest.approx(np.sqrt(0.5), rel=1e-12)
    # the other way round: comfort^2 = 1.079521 / 1.311845 = 0.822903
    got = band_indices(_resp(f, [0.0, 1.0], [0.0, 1.0]), passive)
    assert got["comfort"] == pytest.approx(np.sqrt(0.822903), rel=2e-3)
    assert got["road_holding"] == pytest.approx(np.sqrt(0.5), rel=1e-12)


def test_band_indices_keep_only_the_band():
    """Frequencies outside the band do not count: with band (1, 5) Hz a response that differs
    from passive only at 0.5 and 20 Hz scores exactly 1."""
    from semiactive.studies.frequency import band_indices

    f = [0.5, 1.0, 2.0, 5.0, 20.0]
    passive = _resp(f, [1.0, 2.0, 3.0, 1.0, 4.0])
    resp = _resp(f, [9.0, 2.0, 3.0, 1.0, 0.1])
    assert band_indices(resp, passive, band=(1.0, 5.0)) == pytest.approx(
        {"comfort": 1.0, "road_holding": 1.0}, rel=1e-12
    )
    assert band_indices(resp, passive)["road_holding"] != pytest.approx(1.0)


@pytest.mark.parametrize("name", ["half", pytest.param("full", marks=pytest.mark.slow)])
def test_a_linear_vehicles_gains_are_its_transfer_functions_with_the_wheelbase_delay(name):
    """Linear dampers: the seat's, pitch's, roll's and each tyre's gains are the moduli of the
    car's transfer functions (python-control, from the matrices of (1) by hand), the rear
    inputs delayed by wheelbase / speed (and the right track in antiphase for roll)."""
    import control

    from semiactive import LinearDamper
    from semiactive.analysis.metrics import DRIVER_SEAT
    from semiactive.models.vehicles import GRAVITY, make_vehicle

    car, c = make_vehicle(name), 1500.0
    f = np.array([0.8, 1.5, 4.0, 11.0])
    fr = frequency_response(make_controller("passive", vehicle=car), f, vehicle=car,
                            damper=LinearDamper(c))  # fmt: skip
    M, C, K, H, L = car.matrices()
    n = car.n_dof
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ (C + c * H @ H.T)]])
    B = np.vstack([np.zeros((n, L.shape[1])), -Minv @ L])
    seat = np.zeros(n)
    seat[0], seat[1] = 1.0, DRIVER_SEAT.x
    if name == "full":
        seat[2] = DRIVER_SEAT.y
    rows = [seat @ A[n:], A[n + 1]] + ([A[n + 2]] if name == "full" else [])
    feed = [seat @ B[n:], B[n + 1]] + ([B[n + 2]] if name == "full" else [])
    sys_ = control.ss(A, B, np.vstack(rows), np.vstack(feed))
    resp = sys_(2j * np.pi * f)  # (outputs, inputs, freqs)
    delay = np.exp(-2j * np.pi * f * (car.a + car.b) / car.speed)
    # heave run: every wheel the same sine, the rear ones later
    front = [0] if name == "half" else [0, 1]
    rear = [1] if name == "half" else [2, 3]
    g = sum(resp[:, i] for i in front) + sum(resp[:, i] for i in rear) * delay
    np.testing.assert_allclose(fr.acc, np.abs(g[0]), rtol=2e-3)
    np.testing.assert_allclose(fr.channels["pitch"], np.abs(g[1]), rtol=2e-3)
    # the front-left (or front) tyre: k_tyre (x_wheel - d) over its static load
    w = car.wheel_coordinates[0]
    x_w = np.linalg.solve(2j * np.pi * f[:, None, None] * np.eye(2 * n) - A, B)  # (f, 2n, in)
    ins = np.array([1.0 if i in front else 0.0 for i in range(L.shape[1])])
    rear_ins = np.array([1.0 if i in rear else 0.0 for i in range(L.shape[1])])
    xw = x_w[:, w] @ ins + (x_w[:, w] @ rear_ins) * delay
    static = car.corner_loads()[0]
    tyre = car.k_tyre * np.abs(xw - 1.0) / static
    np.testing.assert_allclose(fr.channels[car.damper_signal("tyre", 0)], tyre, rtol=2e-3)
    share = car.m_body * car.b / (car.a + car.b) / (2 if name == "full" else 1)
    assert static == pytest.approx(GRAVITY * (share + car.m_front))
    if name == "full":  # roll run: the right track half a period behind the left
        side = np.array([1.0, -1.0, 1.0, -1.0])
        gr = (resp[:, 0] * side[0] + resp[:, 1] * side[1]
              + (resp[:, 2] * side[2] + resp[:, 3] * side[3]) * delay)  # fmt: skip
        np.testing.assert_allclose(fr.channels["roll"], np.abs(gr[2]), rtol=2e-3)
        np.testing.assert_allclose(fr.channels["seat_roll"], np.abs(gr[0]), rtol=2e-3)
