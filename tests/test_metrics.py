import math

import numpy as np
import pytest

from semiactive import InputError
from semiactive.analysis.metrics import improvement, improvement_table, indices


def _signals(t, **kw):
    base = {name: np.zeros_like(t) for name in ("d", "x1", "x2", "x2_ddot", "f", "v")}
    base.update(kw)
    return {"t": t, **base}


def test_indices_on_hand_checkable_signals():
    """Sines of known amplitude: L2 ratios are amplitude ratios, RMS is A/sqrt(2)."""
    t = np.linspace(0.0, 2.0, 200001)  # two whole periods of 1 Hz
    s = np.sin(2 * np.pi * t)
    sig = _signals(
        t, d=0.02 * s, x2=0.01 * s, x1=0.005 * s, x2_ddot=3.0 * s,
        f=np.concatenate([np.full(100000, 50.0), np.full(100001, -400.0)]),
        v=np.full_like(t, 2.0),
    )  # fmt: skip
    j = indices(sig, weight=1000.0)
    assert j["J1"] == pytest.approx(0.5, rel=1e-9)
    assert j["J2"] == pytest.approx(0.25, rel=1e-9)  # |x2 - x1| = 0.005 s
    assert j["J3"] == pytest.approx(0.25, rel=1e-9)
    assert j["J4"] == pytest.approx(3.0 / math.sqrt(2), rel=3e-5)
    assert j["J5"] == pytest.approx(0.4)
    assert j["J6"] == pytest.approx(2.0)


def test_window_selects_samples():
    t = np.linspace(0.0, 10.0, 10001)
    sig = _signals(t, d=np.where(t < 5, 1.0, 2.0), x2=np.where(t < 5, 0.3, 0.0), v=t)
    j = indices(sig, 6.0, 8.0, weight=1.0)
    assert j["J1"] == 0.0
    assert j["J6"] == pytest.approx(math.sqrt(np.mean(t[(t >= 6) & (t <= 8)] ** 2)))
    assert indices(sig, 0.0, 4.0, weight=1.0)["J1"] == pytest.approx(0.3)


def test_zero_road_gives_nan_not_warning():
    t = np.linspace(0, 1, 11)
    j = indices(_signals(t, x2=t), weight=1.0)
    assert math.isnan(j["J1"]) and j["J4"] == 0.0


def test_empty_window_rejected():
    t = np.linspace(0, 1, 11)
    with pytest.raises(InputError, match="fewer than 2 samples"):
        indices(_signals(t), 5.0, 6.0, weight=1.0)


def test_improvement_sign_convention():
    assert improvement(2.0, 1.0) == 50.0
    assert improvement(1.0, 1.5) == -50.0
    assert math.isnan(improvement(0.0, 1.0))
    table = {"a": {"s": {"J1": 1.0}}, "b": {"s": {"J1": 0.8}}}
    assert improvement_table(table, "a", names=("J1",))["b"]["s"]["J1"] == pytest.approx(20.0)
