"""The standard semi-active laws: each on scripted measurements with hand-checked voltages, the
inverse model tracking a feasible wanted force, the LQR design against its Riccati equation,
and the body accelerometer reading what the engine integrates."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from semiactive import QuarterCar, simulate
from semiactive.control.controllers import QUARTER_MEAS
from semiactive.control.laws import ADD, HOOK_PARAMS, SHADD, HookController, SkyhookOnOff, lqr_gain
from semiactive.control.registry import CONTROLLERS, make_controller
from semiactive.models.dampers import default_damper
from semiactive.models.roads import BumpRoad, ISO8608Road

from probes import SQUARE, Probe

LAWS = ("skyhook-onoff", "skyhook", "groundhook", "hybrid", "add", "sh-add", "lqr-clipped")


def meas(x1=0.0, x2=0.0, x1d=0.0, x2d=0.0, d=0.0, a2=0.0):
    return QUARTER_MEAS.pack(x1=x1, x2=x2, x1_dot=x1d, x2_dot=x2d, d=d, stroke=x2 - x1,
                             stroke_dot=x2d - x1d, f_meas=0.0, x2_ddot=a2, x1_ddot=0.0)  # fmt: skip


def step(ctrl, m, s=None, dt=1e-4):
    v, rec = np.zeros(1), np.zeros(len(ctrl.record_names))
    s = ctrl.initial_state() if s is None else s
    ctrl.kernel(0, 0.0, dt, m, ctrl.params(), s, v, rec)
    return float(v[0]), rec


def test_every_law_is_in_the_registry_with_its_sensors_documented():
    import semiactive.control.laws as laws

    assert set(LAWS) <= set(CONTROLLERS.names(tag="benchmark"))
    for name in LAWS:
        assert f"``{name}``" in laws.__doc__ and make_controller(name).name == name


@pytest.mark.parametrize(
    ("x2d", "x1d", "expected"),
    [(0.3, 0.1, 5.0), (0.3, 0.5, 0.0), (-0.3, -0.1, 5.0), (-0.3, -0.5, 0.0), (0.0, -1.0, 0.0),
     (0.2, 0.2, 0.0)],
)  # fmt: skip
def test_skyhook_onoff(x2d, x1d, expected):
    """v_max exactly when x2' (x2' - x1') > 0 (0 on the boundary)."""
    assert step(SkyhookOnOff(5.0), meas(x1d=x1d, x2d=x2d))[0] == expected


@pytest.mark.parametrize(
    ("a2", "x2d", "x1d", "expected"),
    [(1.0, 0.0, -0.1, 5.0), (1.0, 0.5, 0.6, 0.0), (-2.0, 0.1, 0.3, 5.0), (-2.0, -0.1, -0.3, 0.0),
     (0.0, 0.2, 0.0, 0.0)],
)  # fmt: skip
def test_add(a2, x2d, x1d, expected):
    """v_max exactly when x2'' (x2' - x1') > 0: the accelerometer, not the velocity, decides."""
    assert step(ADD(5.0), meas(a2=a2, x1d=x1d, x2d=x2d))[0] == expected


def test_sh_add_switches_at_alpha():
    ctrl = SHADD(5.0, alpha=2.0)
    # slow: |x2''| = 1 < alpha |x2'| = 2 -> skyhook rule (x2' x' = 1 * 1 > 0 -> on), although
    # ADD would say off (x2'' x' < 0)
    v, rec = step(ctrl, meas(a2=-1.0, x2d=1.0, x1d=0.0))
    assert v == 5.0 and rec.tolist() == [1.0, 0.0]
    # fast: |x2''| = 3 > 2 -> ADD rule (x2'' x' = -3 < 0 -> off), although skyhook says on
    v, rec = step(ctrl, meas(a2=-3.0, x2d=1.0, x1d=0.0))
    assert v == 0.0 and rec.tolist() == [0.0, 1.0]
    v, rec = step(ctrl, meas(a2=3.0, x2d=1.0, x1d=0.0))
    assert v == 5.0 and rec.tolist() == [1.0, 1.0]
    # the default car and damper: the measured crossing; an option overrides it
    assert SHADD.from_setup(_setup("sh-add")).alpha == pytest.approx(2 * math.pi * 2.616)


def _setup(name):
    from semiactive.control.registry import ControllerSetup

    return ControllerSetup(name, QuarterCar(), default_damper(), 1e-4)


def test_hook_forces_are_wanted_only_where_dissipative():
    d = default_damper()
    sky = HookController(d, alpha=1.0, c_sky=2000.0, c_gnd=1000.0)
    gnd = HookController(d, alpha=0.0, c_sky=2000.0, c_gnd=1000.0, name="groundhook")
    hyb = HookController(d, alpha=0.25, c_sky=2000.0, c_gnd=1000.0, name="hybrid")
    m = meas(x2d=0.2, x1d=-0.1)  # x' = 0.3: sky force 2000*0.2 = 400 N, gnd -1000*-0.1 = 100 N
    assert step(sky, m)[1][0] == pytest.approx(400.0)
    assert step(gnd, m)[1][0] == pytest.approx(100.0)
    assert step(hyb, m)[1][0] == pytest.approx(0.25 * 400 + 0.75 * 100)
    m = meas(x2d=0.2, x1d=0.5)  # x' = -0.3: sky wants +400 N (not dissipative) -> 0; gnd
    assert step(sky, m)[1][0] == 0.0  # wants -500 N, dissipative
    assert step(gnd, m)[1][0] == pytest.approx(-500.0)
    assert step(hyb, m)[1][0] == pytest.approx(0.75 * -500.0)
    # the voltage is the inverse model's (34) for the wanted force with z^ = 0 here
    f_c = 400.0
    v, _ = step(sky, meas(x2d=0.2, x1d=-0.1))
    assert v == pytest.approx(d.inverse(f_c, 0.0, 0.3))
    p = HOOK_PARAMS.unpack(sky.params())
    assert p["alpha"] == 1.0 and p["c_sky"] == 2000.0 and p["v_max"] == d.v_max


def test_default_hook_gains_damp_the_modes_at_0707():
    car = QuarterCar()
    ctrl = make_controller("skyhook")
    assert ctrl.c_sky == pytest.approx(2 / math.sqrt(2) * math.sqrt(car.k2 * car.m2))
    assert ctrl.c_gnd == pytest.approx(2 / math.sqrt(2) * math.sqrt(car.k1 * car.m1))
    assert make_controller("hybrid").alpha == 0.5 and make_controller("groundhook").alpha == 0.0


def test_continuous_skyhook_produces_its_wanted_force_where_feasible():
    """Where the wanted force needs a voltage strictly inside (0, v_max), the damper's force
    (the engine's, with the true z) equals it up to the observer's error."""
    res = simulate(ISO8608Road("C", seed=5), make_controller("skyhook"), duration=5.0)
    v, f, fc = res.v, res.f, res.record["f_c"]
    inside = (v > 0.05) & (v < res.damper.v_max - 0.05)
    assert inside.sum() > 1000
    err = np.abs(f[inside] - fc[inside])
    assert np.max(err) < 0.02 * np.max(np.abs(f)), np.max(err)


def test_lqr_gain_solves_its_riccati_equation():
    """K = R^-1 (B^T P + N^T) with P from SciPy's CARE (an independent solver), and the
    closed loop with the ideal LQR force is stable and better than passive in its own cost."""
    from scipy.linalg import solve_continuous_are

    from semiactive.control.hinf import HinfWeights

    car, w = QuarterCar(), HinfWeights()
    K = lqr_gain(car, w)
    M, C, Ks, H, L = car.matrices()
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ Ks, -Minv @ C]])
    B = np.vstack([np.zeros((2, 1)), -Minv @ H])
    Cz = np.vstack([w.acc * A[3], w.susp * np.array([-1.0, 1, 0, 0]),
                    w.tyre * np.array([1.0, 0, 0, 0])])  # fmt: skip
    Dz = np.vstack([w.acc * B[3], [[0.0]], [[0.0]]])
    Q, N, R = Cz.T @ Cz, Cz.T @ Dz, Dz.T @ Dz + w.force**2
    P = solve_continuous_are(A, B, Q, R, s=N)
    np.testing.assert_allclose(K, (np.linalg.solve(R, B.T @ P + N.T)).ravel(), rtol=1e-8)
    assert np.all(np.linalg.eigvals(A - B @ K[None, :]).real < 0)
    # better than passive (f = 0) in its own cost from every initial state: P0 - P >= 0, with
    # P0 the cost of the passive car (a Lyapunov equation, no Riccati solver involved)
    from scipy.linalg import solve_continuous_lyapunov

    P0 = solve_continuous_lyapunov(A.T, -Q)
    assert np.linalg.eigvalsh(P0 - P).min() > -1e-9 * np.abs(P0).max()
    assert np.linalg.eigvalsh(P0 - P).max() > 1e-3 * np.abs(P0).max()  # strictly, somewhere


def test_lqr_clipped_applies_its_gain_and_clips():
    ctrl = make_controller("lqr-clipped")
    K = ctrl.K
    m = meas(x1=0.01, x2=0.02, x1d=0.1, x2d=-0.2, d=0.005)
    xi = np.array([0.01 - 0.005, 0.02 - 0.005, 0.1, -0.2])
    _, rec = step(ctrl, m)
    assert rec[0] == pytest.approx(-K @ xi)
    xd = -0.3
    assert rec[1] == (rec[0] if rec[0] * xd > 0 else 0.0)


def test_the_accelerometer_reads_the_acceleration_at_t_k_with_the_previous_voltage():
    """The measured x2'' equals the engine's body acceleration of the state at t_k with the
    voltage of the step before (recorded x2_ddot uses the new voltage: they agree where the
    voltage did not change)."""
    from semiactive.control.controllers import M_A2

    spy = Probe(
        read=M_A2, program=SQUARE, a=2.5, b=0.0, c=50, record_name="a_meas", record_unit="m/s^2"
    )  # 2.5 V on every other block of 50 steps
    res = simulate(BumpRoad(), spy, duration=1.0)
    a_meas, a_rec, v = res.record["a_meas"], res.x2_ddot, res.v
    same = np.flatnonzero(np.diff(v) == 0) + 1  # steps where the voltage was kept
    np.testing.assert_allclose(a_meas[same], a_rec[same], rtol=1e-12, atol=1e-12)
    changed = np.flatnonzero(np.diff(v) != 0) + 1
    assert np.max(np.abs(a_meas[changed] - a_rec[changed])) > 1e-3  # the voltage's effect


# -- oracles written out from the equations, not from the kernels' helpers ---------------------
def _inverse_34(d, f_c, z, xd):
    """Equation (34) by hand from the damper's named fields, clipped to [0, v_max]."""
    f0 = d.sigma_a * z - d.sigma_1 * d.a0 * abs(xd) * z + (d.sigma_1 + d.sigma_2) * xd
    v = (f_c - f0) / (d.sigma_0 * z + d.sigma_b * xd)
    return min(max(v, 0.0), d.v_max)


def _observer_17(d, z, xd, dt):
    """z' = x' - a0 |x'| z with x' held over dt, solved in closed form: z -> z_ss + (z - z_ss)
    exp(-a0 |x'| dt), z_ss = sign(x') / a0."""
    z_ss = math.copysign(1.0 / d.a0, xd)
    return z_ss + (z - z_ss) * math.exp(-d.a0 * abs(xd) * dt)


def _lqr_and_hook():
    from semiactive.control.laws import LQRClipped

    d = default_damper()
    # K on xi = [x1 - d, x2 - d, x1', x2']; with xi = [1, 2, -10, 10] mm(/s):
    # f_lqr = -(1e5 * 0.001 - 1e5 * 0.002 - 5000 * -0.01 - 2e4 * 0.01) = -(100 - 200 + 50 - 200)
    # = 250 N, and x' = 0.02 m/s > 0: dissipative
    lqr = LQRClipped(K=np.array([1e5, -1e5, -5000.0, -2e4]), damper=d)
    # skyhook: c_sky x2' = 2.5e4 * 0.01 = 250 N where x2' x' > 0
    sky = HookController(d, alpha=1.0, c_sky=2.5e4, c_gnd=0.0)
    m = meas(x1=0.004, x2=0.005, x1d=-0.01, x2d=0.01, d=0.003)
    return d, m, {"lqr": (lqr, 2), "sky": (sky, 1)}


@pytest.mark.parametrize("law", ["lqr", "sky"])
def test_force_laws_invert_34_and_advance_the_observer_17_with_the_dampers_a0(law):
    """One step of the clipped-LQR and skyhook kernels from z^ = 1e-4 m: the voltage is (34)
    written out by hand for the wanted 250 N at that z^ (strictly inside (0, v_max)), the
    recorded z^ is the one used, and the observer state after the step is (17)'s closed form
    with the damper's own a0 (a wrong offset into the parameter vector reads sigma_b or v_max
    instead). A second wish of 5000 N is clipped at v_max."""
    d, m, laws = _lqr_and_hook()
    ctrl, iz = laws[law]
    z0, xd, dt = 1e-4, 0.02, 1e-3
    s = np.array([z0])
    v, rec = step(ctrl, m, s=s, dt=dt)
    want = _inverse_34(d, 250.0, z0, xd)
    assert 0.5 < want < d.v_max - 0.5  # the clip does not decide
    assert v == pytest.approx(want, rel=1e-12)
    assert rec[iz] == z0
    assert s[0] == pytest.approx(_observer_17(d, z0, xd, dt), rel=1e-12)
    assert abs(s[0] - z0) > 1e-6  # it moved (x' a0 dt = 0.08)
    # the next step uses the advanced z^
    z1 = s[0]
    v, rec = step(ctrl, m, s=s, dt=dt)
    assert rec[iz] == z1 and v == pytest.approx(_inverse_34(d, 250.0, z1, xd), rel=1e-12)
    # 20 times the force: beyond what 5 V gives, so v_max exactly
    from dataclasses import replace

    big = replace(ctrl, K=20 * ctrl.K) if law == "lqr" else replace(ctrl, c_sky=20 * ctrl.c_sky)
    assert step(big, m, s=np.array([z0]), dt=dt)[0] == d.v_max


def _sh_add_by_hand(a2, x2d, x1d, alpha, v_on):
    """Savaresi and Spelta's rule written as a frequency test: for a sinusoid |x2''| = w |x2'|,
    so skyhook (x2' x' > 0) where |x2''| <= alpha |x2'|, ADD (x2'' x' > 0) above."""
    xd = x2d - x1d
    fast = abs(a2) > alpha * abs(x2d)
    on = a2 * xd > 0 if fast else x2d * xd > 0
    return (v_on if on else 0.0), fast


@settings(max_examples=200, deadline=None)
@given(
    a2=st.floats(-50.0, 50.0),
    x2d=st.floats(-1.0, 1.0),
    x1d=st.floats(-1.0, 1.0),
    alpha=st.floats(0.2, 60.0),
    v_on=st.floats(0.5, 5.0),
)
def test_sh_add_switches_where_the_acceleration_exceeds_alpha_times_the_velocity(
    a2, x2d, x1d, alpha, v_on
):
    """The kernel against the rule by hand at random measurements, with alpha below and above
    1 (where alpha x2'^2 and alpha^2 x2'^2 differ), away from the switching surface where
    rounding may decide either way."""
    assume(abs(abs(a2) - alpha * abs(x2d)) > 1e-6 * (1.0 + abs(a2)))
    assume(abs(a2 * (x2d - x1d)) > 1e-9 and abs(x2d * (x2d - x1d)) > 1e-9)
    v_want, fast = _sh_add_by_hand(a2, x2d, x1d, alpha, v_on)
    v, rec = step(SHADD(v_on, alpha=alpha), meas(a2=a2, x2d=x2d, x1d=x1d))
    assert v == v_want and rec.tolist() == [float(v_want > 0), float(fast)]


def test_sh_add_between_alpha_and_alpha_squared_and_on_the_switching_surface():
    """alpha = 2, x2' = 1, x2'' = -1.5: |x2''| = 1.5 < alpha |x2'| = 2, the skyhook rule (on);
    a rule with alpha x2'^2 = 2 < x2''^2 = 2.25 would take ADD (off). On the surface itself
    (x2'' = -2: x2''^2 - alpha^2 x2'^2 = 0) the docstring's rule is skyhook's (<= 0)."""
    for a2 in (-1.5, -2.0):
        v, rec = step(SHADD(5.0, alpha=2.0), meas(a2=a2, x2d=1.0, x1d=0.0))
        assert v == 5.0 and rec.tolist() == [1.0, 0.0], a2


@settings(max_examples=150, deadline=None)
@given(a2=st.floats(-50.0, 50.0), x2d=st.floats(-1.0, 1.0), x1d=st.floats(-1.0, 1.0))
def test_two_state_laws_at_random_measurements(a2, x2d, x1d):
    """Skyhook on-off is on exactly when x2' (x2' - x1') > 0 and ADD when x2'' (x2' - x1') > 0,
    the products written here from the measurements' meaning (body velocity 0.3 with wheel
    velocity -0.1 and the like: every sign combination of x1', x2', x2'')."""
    xd = x2d - x1d
    m = meas(a2=a2, x2d=x2d, x1d=x1d)
    assert step(SkyhookOnOff(4.0), m)[0] == (4.0 if x2d * xd > 0 else 0.0)
    assert step(ADD(4.0), m)[0] == (4.0 if a2 * xd > 0 else 0.0)


@pytest.mark.parametrize(("x2d", "x1d", "expected"), [(0.3, -0.1, 5.0), (-0.3, 0.1, 5.0)])
def test_skyhook_onoff_with_body_and_wheel_moving_apart(x2d, x1d, expected):
    """x2' and x1' of opposite signs: x2' x' = 0.3 * 0.4 > 0 (on), where x1' x' < 0."""
    assert step(SkyhookOnOff(5.0), meas(x1d=x1d, x2d=x2d))[0] == expected
