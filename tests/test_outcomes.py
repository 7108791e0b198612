"""Every way a run can fail ends with its outcome, time and a one-line message."""

import re
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from numba import njit

from semiactive import (
    ConstantVoltage,
    InputError,
    Outcome,
    QuarterCar,
    SimulationError,
    simulate,
)
from semiactive.core.jit import kernel_type
from semiactive.models.damper_kernels import DamperKernel, register_damper_kernel
from semiactive.models.dampers import PLACEHOLDER_LUGRE, DamperModel
from semiactive.models.roads import BumpRoad, PaperRoad
from semiactive.sim.engine import largest_stable_step

from probes import NAN_AFTER, Probe


def NanAfter(t_nan):
    """1 V, then a NaN voltage from ``t_nan`` on."""
    return Probe(program=NAN_AFTER, a=t_nan, b=1.0, name="nan-after")


def test_nan_command_fails_the_run_at_its_time():
    with pytest.raises(SimulationError) as info:
        simulate(BumpRoad(), NanAfter(0.05), duration=0.2, dt=1e-4)
    err = info.value
    assert err.outcome == Outcome.NONFINITE_COMMAND
    assert err.t == pytest.approx(0.05, abs=1e-4)
    assert "non-finite voltage" in str(err) and "\n" not in str(err)
    assert err.result.t[-1] < 0.05 + 1e-4  # what was recorded before the failure
    assert np.all(np.isfinite(err.result.x2))


# a damper model whose force becomes NaN once the rod moves faster than a threshold
BrokenParams = kernel_type("BrokenParams", ("c", "threshold"), __name__)


@njit(inline="always")
def _broken_force(p, s, o, x, xd, v):
    return np.nan if abs(xd) > p.threshold else p.c * xd


@njit(inline="always")
def _broken_update(p, s, o, x, xd, v, h):
    pass


BROKEN = register_damper_kernel(DamperKernel("broken", BrokenParams, _broken_force,
                                             _broken_update))  # fmt: skip


@dataclass(frozen=True)
class BrokenDamper(DamperModel):
    threshold: float = 0.05
    kernel: ClassVar[DamperKernel] = BROKEN

    def kernel_params(self):
        return BrokenParams(1500.0, self.threshold)

    def linearization(self):
        return 0.0, 0.0, 1500.0


def test_nan_state_fails_the_run():
    """A damper model plugged in from outside the package (registered here) whose force turns
    NaN: the state becomes NaN and the run stops at the next step."""
    with pytest.raises(SimulationError) as info:
        simulate(BumpRoad(), duration=1.0, dt=1e-4, damper=BrokenDamper())
    err = info.value
    assert err.outcome == Outcome.NONFINITE_STATE and 0.0 < err.t < 1.0
    assert "NaN or infinite" in str(err)
    # the same model below its threshold runs cleanly: the engine took the new model unchanged
    res = simulate(BumpRoad(), duration=1.0, dt=1e-4, damper=BrokenDamper(threshold=10.0))
    np.testing.assert_allclose(res.f, 1500.0 * (res.x2_dot - res.x1_dot), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(
    "x0, outcome, needle",
    [
        ([0.0, 1.5, 0.0, 0.0], Outcome.STROKE_BOUND, "stroke"),
        ([1.2, 1.2, 0.0, 0.0], Outcome.TYRE_BOUND, "tyre deflection"),
        ([0.0, 0.0, 0.0, 80.0], Outcome.VELOCITY_BOUND, "velocity of x2"),
    ],
)
def test_state_beyond_its_bounds_fails_the_run(x0, outcome, needle):
    with pytest.raises(SimulationError) as info:
        simulate(BumpRoad(), duration=0.5, dt=1e-4, x0=x0)
    assert info.value.outcome == outcome and needle in str(info.value)
    assert info.value.t == 0.0


def test_step_beyond_the_stable_range_is_refused_before_the_run():
    dt_max, rate = largest_stable_step(QuarterCar(), (PLACEHOLDER_LUGRE,))
    with pytest.raises(SimulationError) as info:
        simulate(BumpRoad(), duration=1.0, dt=1.2 * dt_max, damper=PLACEHOLDER_LUGRE)
    err = info.value
    assert err.outcome == Outcome.STEP_TOO_LARGE and err.t is None and err.result is None
    named = float(re.search(r"needs dt <= ([0-9.e-]+) s", str(err)).group(1))
    assert named == pytest.approx(dt_max, rel=1e-2)


def test_a_step_just_inside_the_safe_range_runs_cleanly():
    """At 0.95 of the largest safe step, full voltage, on the bump and on the random road."""
    damper = PLACEHOLDER_LUGRE
    dt_max, _ = largest_stable_step(QuarterCar(), (damper,))
    dt = 0.95 * dt_max
    for road, duration in ((BumpRoad(), 3.0), (PaperRoad(seed=0), 22.0)):
        res = simulate(road, ConstantVoltage(5.0), duration=duration, dt=dt, damper=damper)
        assert np.all(np.isfinite(res.x2)) and np.max(np.abs(res.x2)) < 0.1


def test_the_step_limit_comes_from_the_stiffest_mode():
    """The bound comes from the pre-sliding stiffness at v_max: higher v_max, smaller step;
    a linear damper (no pre-sliding spring) allows a larger one, and for it (no internal state,
    so no splitting) the bound is RK4's own on the linear car's fastest mode."""
    from dataclasses import replace

    from semiactive import LinearDamper

    lo, _ = largest_stable_step(QuarterCar(), (replace(PLACEHOLDER_LUGRE, v_max=5.0),))
    hi, _ = largest_stable_step(QuarterCar(), (replace(PLACEHOLDER_LUGRE, v_max=1.0),))
    lin, rate = largest_stable_step(QuarterCar(), (LinearDamper(1000.0),))
    assert lo < hi < lin
    lams = np.linalg.eigvals(_closed_a(1000.0))
    assert rate == pytest.approx(np.max(np.abs(lams)), rel=1e-9)

    def rk4_gain(h):
        z = h * lams
        return np.max(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24))

    assert rk4_gain(0.999 * lin) <= 1.0 + 1e-9 < rk4_gain(1.01 * lin)


def test_beyond_the_limit_the_scheme_really_is_unstable(monkeypatch):
    """With the check switched off, 1.5 times the limit at full voltage blows the bump run up
    (J1 about 60 times too large), while just inside it the indices are right to 0.5 %."""
    import semiactive.sim.engine as engine
    from semiactive import default_damper

    dt_max, _ = largest_stable_step(QuarterCar(), (default_damper(),))
    ref = simulate(BumpRoad(), ConstantVoltage(5.0), duration=10.0, dt=1e-4)
    inside = simulate(BumpRoad(), ConstantVoltage(5.0), duration=10.0, dt=0.98 * dt_max)
    assert inside.indices["all"]["J1"] == pytest.approx(ref.indices["all"]["J1"], rel=5e-3)
    monkeypatch.setattr(engine, "check_step", lambda *a: None)
    beyond = simulate(BumpRoad(), ConstantVoltage(5.0), duration=10.0, dt=1.5 * dt_max)
    assert beyond.indices["all"]["J1"] > 10 * ref.indices["all"]["J1"]


def _closed_a(c_d):
    car = QuarterCar()
    sys = car.state_space()
    return sys.A + sys.B[:, [1]] @ np.array([[0.0, 0.0, -c_d, c_d]])


def test_meaningless_parameters_are_bad_input():
    for kw in ({"m2": 1e-9}, {"k1": 1e12}):
        with pytest.raises(InputError, match="physically meaningful"):
            QuarterCar(**kw)
