"""ISO 2631-1 Wk against the standard's one-third-octave table, a_w and VDV of sinusoids in
closed form, and the road-holding metrics on a run."""

import math

import numpy as np
import pytest

from semiactive import simulate
from semiactive.controllers import make_controller
from semiactive.metrics import comfort_indices, iso2631_wk, standard_indices
from semiactive.roads import ISO8608Road

# ISO 2631-1:1997 Table 3, Wk weighting factors x 1000 at the nominal one-third-octave band
# centre frequencies [Hz], 0.1-160 Hz (the bands above are outside a vehicle's range)
WK_TABLE = {0.1: 31.2, 0.125: 48.6, 0.16: 79.0, 0.2: 121, 0.25: 182, 0.315: 263, 0.4: 352,
            0.5: 418, 0.63: 459, 0.8: 477, 1: 482, 1.25: 484, 1.6: 494, 2: 531, 2.5: 631,
            3.15: 804, 4: 967, 5: 1039, 6.3: 1054, 8: 1036, 10: 988, 12.5: 902, 16: 768,
            20: 636, 25: 513, 31.5: 405, 40: 314, 50: 246, 63: 186, 80: 132, 100: 88.7,
            125: 54.0, 160: 28.5}  # fmt: skip


def test_wk_matches_the_standards_table():
    f = np.array(list(WK_TABLE))
    table = np.array(list(WK_TABLE.values())) / 1000.0
    ours = np.abs(iso2631_wk(f))
    # the table has three significant digits; ours is within one unit of the last digit
    # everywhere (within half a unit except at 1.25 Hz, 484.5 for 484, and 16 Hz, 768.7 for 768:
    # at most 0.09 %, the table's own rounding)
    unit = 10.0 ** (np.floor(np.log10(table)) - 2)
    assert np.all(np.abs(ours - table) <= unit), np.abs(ours - table) / unit
    assert np.sum(np.abs(ours - table) > 0.5 * unit) <= 2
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
    assert ind["power"] == pytest.approx(2.0**2 / 5.0)  # 2 V on 5 ohm, every sample
    tyre = car.k1 * (res.x1 - res.d)
    assert ind["tyre_load"] == pytest.approx(np.sqrt(np.mean(tyre**2)) / car.weight)
    # comfort weighting: a_w below the unweighted RMS on a road whose energy is low-frequency
    assert 0 < ind["a_w"] < np.sqrt(np.mean(res.x2_ddot**2))
