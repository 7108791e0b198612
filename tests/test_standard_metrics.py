"""ISO 2631-1 Wk against the standard's one-third-octave table, a_w and VDV of sinusoids in
closed form, and the road-holding metrics on a run."""

import math

import numpy as np
import pytest

from semiactive import simulate
from semiactive.analysis.metrics import comfort_indices, iso2631_wk, standard_indices, wk_weighted
from semiactive.control.registry import make_controller
from semiactive.models.roads import ISO8608Road

# ISO 2631-1:1997 Table 3, Wk weighting factors x 1000 at the nominal one-third-octave band
# centre frequencies [Hz], 0.1-160 Hz (the bands above are outside a vehicle's range)
WK_TABLE = {0.1: 31.2, 0.125: 48.6, 0.16: 79.0, 0.2: 121, 0.25: 182, 0.315: 263, 0.4: 352,
            0.5: 418, 0.63: 459, 0.8: 477, 1: 482, 1.25: 484, 1.6: 494, 2: 531, 2.5: 631,
            3.15: 804, 4: 967, 5: 1039, 6.3: 1054, 8: 1036, 10: 988, 12.5: 902, 16: 768,
            20: 636, 25: 513, 31.5: 405, 40: 314, 50: 246, 63: 186, 80: 132, 100: 88.7,
            125: 54.0, 160: 28.5}  # fmt: skip


def _units_off_the_table(response, table: dict) -> np.ndarray:
    """How far ``|response(f)|`` is from a table of weighting factors x 1000, in units of the
    table's last (third significant) digit."""
    f = np.array(list(table))
    values = np.array(list(table.values())) / 1000.0
    unit = 10.0 ** (np.floor(np.log10(values)) - 2)
    return np.abs(np.abs(response(f)) - values) / unit


def test_wk_matches_the_standards_table():
    # the table has three significant digits; ours is within one unit of the last digit
    # everywhere (within half a unit except at 1.25 Hz, 484.5 for 484, and 16 Hz, 768.7 for 768:
    # at most 0.09 %, the table's own rounding)
    off = _units_off_the_table(iso2631_wk, WK_TABLE)
    assert np.all(off <= 1.0), off
    assert np.sum(off > 0.5) <= 2
    assert abs(iso2631_wk(0.0)) == 0.0  # the band limit removes the mean


@pytest.mark.parametrize("f_hz", [0.8, 4.0, 12.5])
def test_a_w_and_vdv_of_a_sinusoid(f_hz):
    """a_w = |Wk(f)| A / sqrt 2 and VDV = |Wk(f)| A (3 T / 8)^(1/4) for A sin(2 pi f t) over a
    whole number of periods (well after the filter's transient: a long record)."""
    dt, T = 1e-3, 200.0
    t = np.arange(0.0, T, dt)
    amp = 1.7
    res = comfort_indices(amp * np.sin(2 * np.pi * f_hz * t), dt)
    g = abs(iso2631_wk(f_hz))
    assert res["a_w"] == pytest.approx(g * amp / math.sqrt(2), rel=5e-3)
    assert res["vdv"] == pytest.approx(g * amp * (3 * T / 8) ** 0.25, rel=5e-3)


def test_standard_indices_of_a_run():
    res = simulate(ISO8608Road("C", seed=2), make_controller("constant", voltage=2.0),
                   duration=8.0)  # fmt: skip
    ind = standard_indices(res)
    car = res.vehicle
    stroke = res.x2 - res.x1
    assert ind["susp_peak"] == pytest.approx(np.max(np.abs(stroke)))
    assert ind["susp_rms"] == pytest.approx(np.sqrt(np.mean(stroke**2)), rel=1e-12)
    assert ind["power"] == pytest.approx(2.0**2 / 5.0)  # 2 V on 5 ohm, every sample
    tyre = car.k1 * (res.x1 - res.d)
    assert ind["tyre_load"] == pytest.approx(np.sqrt(np.mean(tyre**2)) / car.weight)
    # comfort weighting: a_w below the unweighted RMS on a road whose energy is low-frequency
    assert 0 < ind["a_w"] < np.sqrt(np.mean(res.x2_ddot**2))


def _wk_lti():
    """The Wk filter of ISO 2631-1:1997 Annex A (Table A.2 parameters for Wk) as a SciPy LTI
    system, multiplied out from the standard's factors: high-pass Hh = s^2 / (s^2 + w1 s / Q1
    + w1^2) and low-pass Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2) (Butterworth, Q1 = Q2 = 1/sqrt2),
    acceleration-velocity transition Ht = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2), upward
    step Hs = (w5 / w6)^2 (1 + s / (Q5 w5) + s^2 / w5^2) / (1 + s / (Q6 w6) + s^2 / w6^2); the
    frequencies written here from the standard, not read from the code."""
    from scipy import signal

    w1, w2, w3, w4, w5, w6 = (2 * math.pi * f for f in (0.4, 100.0, 12.5, 12.5, 2.37, 3.35))
    q12, q4, q5, q6 = 1 / math.sqrt(2), 0.63, 0.91, 0.91
    num = np.polymul(
        np.polymul([1.0, 0.0, 0.0], [w2**2]),
        np.polymul(
            np.array([1.0 / w3, 1.0]), (w5 / w6) ** 2 * np.array([1 / w5**2, 1 / (q5 * w5), 1.0])
        ),
    )
    den = np.polymul(
        np.polymul([1.0, w1 / q12, w1**2], [1.0, w2 / q12, w2**2]),
        np.polymul([1 / w4**2, 1 / (q4 * w4), 1.0], [1 / w6**2, 1 / (q6 * w6), 1.0]),
    )
    return signal.lti(num, den)


def test_the_oracle_filter_matches_the_standards_table():
    """The SciPy filter of _wk_lti is the weighting of Table 3 (so that it can judge the
    time-domain filtering below): within one unit of the table's last digit."""
    from scipy import signal

    f = np.array(list(WK_TABLE))
    table = np.array(list(WK_TABLE.values())) / 1000.0
    _, h = signal.freqs(_wk_lti().num, _wk_lti().den, worN=2 * np.pi * f)
    unit = 10.0 ** (np.floor(np.log10(table)) - 2)
    assert np.all(np.abs(np.abs(h) - table) <= unit)


def test_wk_weighting_of_a_transient_from_rest_is_scipys_lsim():
    """A 0.6 s record (eight sines of 3-15 Hz with random phases: not periodic on the record)
    weighted by the FFT filter against SciPy's lsim of the standard's filter started from rest.
    The time series agrees within 0.77 % of its peak and a_w within 0.06 % (measured); a filter
    without its zero padding (circular convolution: the record's end leaks into its start, as if
    the filter were in periodic steady state) is off by 100 % of the peak and 4.9 % in a_w."""
    from scipy import signal

    dt = 1e-3
    t = np.arange(0.0, 0.6, dt)
    rng = np.random.default_rng(2)
    f, phase = rng.uniform(3.0, 15.0, 8), rng.uniform(0.0, 2 * np.pi, 8)
    a = np.sum(np.sin(2 * np.pi * f[:, None] * t[None, :] + phase[:, None]), axis=0)
    _, ref, _ = signal.lsim(_wk_lti(), a, t)
    ours = wk_weighted(a, dt)
    assert np.max(np.abs(ours - ref)) <= 0.05 * np.max(np.abs(ref))
    res = comfort_indices(a, dt)
    assert res["a_w"] == pytest.approx(np.sqrt(np.mean(ref**2)), rel=5e-3)
    assert res["vdv"] == pytest.approx((np.sum(ref**4) * dt) ** 0.25, rel=5e-3)


def test_standard_indices_of_a_window():
    """A window [2, 5] s: the road-holding metrics of its samples only (NumPy on the recorded
    series), the power of v^2 / R at the given resistance, and a_w of the whole record
    Wk-weighted from rest and then cut to the window (the filter is not restarted: a_w of the
    window's samples weighted alone is different)."""
    from semiactive.models.roads import ISO8608Road

    res = simulate(ISO8608Road("C", seed=2), make_controller("skyhook"), duration=6.0)
    ind = standard_indices(res, 2.0, 5.0, resistance=4.0)
    m = (res.t >= 2.0) & (res.t <= 5.0)
    car, stroke = res.vehicle, (res.x2 - res.x1)[m]
    assert ind["susp_rms"] == pytest.approx(np.sqrt(np.mean(stroke**2)), rel=1e-12)
    assert ind["susp_peak"] == pytest.approx(np.max(np.abs(stroke)), rel=1e-12)
    tyre = car.k1 * (res.x1 - res.d)[m] / ((car.m1 + car.m2) * 9.80665)
    assert ind["tyre_load"] == pytest.approx(np.sqrt(np.mean(tyre**2)), rel=1e-12)
    assert ind["power"] == pytest.approx(np.mean(res.v[m] ** 2) / 4.0, rel=1e-12)
    aw = wk_weighted(res.x2_ddot, res.record_dt)[m]
    assert ind["a_w"] == pytest.approx(np.sqrt(np.mean(aw**2)), rel=1e-12)
    assert ind["vdv"] == pytest.approx((np.sum(aw**4) * res.record_dt) ** 0.25, rel=1e-12)
    alone = comfort_indices(res.x2_ddot[m], res.record_dt)["a_w"]
    assert abs(alone / ind["a_w"] - 1) > 1e-3


# ISO 2631-1:1997 Table 4 (additional weightings), We (rotational) x 1000 at the nominal
# one-third-octave band centre frequencies [Hz], 0.1-80 Hz
WE_TABLE = {0.1: 62.5, 0.125: 97.5, 0.16: 159, 0.2: 245, 0.25: 368, 0.315: 536, 0.4: 723,
            0.5: 862, 0.63: 939, 0.8: 941, 1: 880, 1.25: 772, 1.6: 632, 2: 512, 2.5: 409,
            3.15: 323, 4: 253, 5: 202, 6.3: 160, 8: 125, 10: 100, 12.5: 80.1, 16: 62.5,
            20: 50.0, 25: 39.9, 31.5: 31.6, 40: 24.7, 50: 19.4, 63: 14.8, 80: 10.5}  # fmt: skip


def test_we_matches_the_standards_table():
    from semiactive.analysis.metrics import iso2631_we

    # three significant digits: within one unit of the last one (the table's nominal band
    # centres are rounded: 1.25 for 10^0.1, ...)
    off = _units_off_the_table(iso2631_we, WE_TABLE)
    assert np.all(off <= 1.0), off
    assert abs(iso2631_we(0.0)) == 0.0
    # We is not Wk: a 1 Hz rotation counts almost twice as much as a 1 Hz heave
    assert abs(iso2631_we(1.0)) > 1.8 * abs(iso2631_wk(1.0))


@pytest.mark.parametrize("f_hz", [0.5, 1.0, 6.3])
def test_we_weighted_sinusoid(f_hz):
    """RMS of the We-weighted ``A sin(2 pi f t)`` = ``|We(f)| A / sqrt 2`` (closed form)."""
    from semiactive.analysis.metrics import iso2631_we, we_weighted

    dt, T, amp = 1e-3, 200.0, 2.3
    t = np.arange(0.0, T, dt)
    aw = we_weighted(amp * np.sin(2 * np.pi * f_hz * t), dt)
    assert np.sqrt(np.mean(aw**2)) == pytest.approx(abs(iso2631_we(f_hz)) * amp / math.sqrt(2),
                                                    rel=5e-3)  # fmt: skip


def test_vehicle_indices_by_hand():
    from semiactive.analysis.metrics import SeatPoint, vehicle_indices, we_weighted
    from semiactive.models.vehicles import GRAVITY, FullCar

    car = FullCar()
    roads = [ISO8608Road("C", seed=3), ISO8608Road("C", seed=4)]
    res = simulate(roads, make_controller("skyhook", vehicle=car), duration=4.0, vehicle=car,
                   record_dt=1e-3)  # fmt: skip
    s, dt = res.signals, 1e-3
    seat = SeatPoint(x=0.5, y=-0.4)  # ahead of the centre of gravity, on the right
    ind = vehicle_indices(res, 1.0, 4.0, seat=seat)
    m = (res.t >= 1.0) & (res.t <= 4.0)
    acc = s["heave_ddot"] + 0.5 * s["pitch_ddot"] - 0.4 * s["roll_ddot"]
    aw = wk_weighted(acc, dt)[m]
    assert ind["seat_a_w"] == pytest.approx(np.sqrt(np.mean(aw**2)), rel=1e-12)
    assert ind["seat_vdv"] == pytest.approx((np.sum(aw**4) * dt) ** 0.25, rel=1e-12)
    pitch = 0.40 * we_weighted(s["pitch_ddot"], dt)[m]
    roll = 0.63 * we_weighted(s["roll_ddot"], dt)[m]
    assert ind["pitch_a_w"] == pytest.approx(np.sqrt(np.mean(pitch**2)), rel=1e-12)
    assert ind["roll_a_w"] == pytest.approx(np.sqrt(np.mean(roll**2)), rel=1e-12)
    assert ind["a_v"] == pytest.approx(math.sqrt(ind["seat_a_w"] ** 2 + ind["pitch_a_w"] ** 2
                                                 + ind["roll_a_w"] ** 2), rel=1e-12)  # fmt: skip
    assert ind["roll_rms"] == pytest.approx(np.sqrt(np.mean(s["roll"][m] ** 2)), rel=1e-12)
    # the front-left tyre: k_tyre (x_fl - d_fl) over its static load
    static = GRAVITY * (0.5 * car.m_body * car.b / (car.a + car.b) + car.m_front)
    load = car.k_tyre * (s["x_fl"][m] - s["d_fl"][m])
    assert ind["tyre_load_fl"] == pytest.approx(np.sqrt(np.mean(load**2)) / static, rel=1e-12)
    # the rear-right stroke: the body point above it minus its wheel
    y = s["heave"] - car.b * s["pitch"] - car.track_rear / 2 * s["roll"]
    stroke = y[m] - s["x_rr"][m]
    assert ind["stroke_peak_rr"] == pytest.approx(np.max(np.abs(stroke)), rel=1e-12)
    assert ind["stroke_rms_rr"] == pytest.approx(np.sqrt(np.mean(stroke**2)), rel=1e-12)
    assert ind["power"] == pytest.approx(sum(np.mean(s[f"v_{n}"][m] ** 2) / 5.0
                                             for n in car.damper_names), rel=1e-12)  # fmt: skip
    # the quarter car's: the standard indices under other names
    q = simulate(roads[0], make_controller("skyhook"), duration=4.0, record_dt=1e-3)
    qi, si = vehicle_indices(q), standard_indices(q)
    assert (qi["seat_a_w"], qi["tyre_load"], qi["stroke_peak"]) == (
        si["a_w"], si["tyre_load"], si["susp_peak"])  # fmt: skip
    assert "pitch_a_w" not in qi
