import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semiactive import InputError, LinearDamper, ModifiedLuGre
from semiactive.dampers import PLACEHOLDER_LUGRE, damper_from_dict

from naive import lugre_force as naive_force
from naive import lugre_response as naive_response

D = PLACEHOLDER_LUGRE

params = st.builds(
    ModifiedLuGre,
    sigma_a=st.floats(0, 1e6),
    sigma_0=st.floats(0, 1e6),
    sigma_1=st.floats(0, 1e4),
    sigma_2=st.floats(0, 1e4),
    sigma_b=st.floats(0, 1e4),
    a0=st.floats(10.0, 1e5),
)


def test_negative_parameter_rejected():
    with pytest.raises(InputError, match="sigma_0 must be >= 0"):
        ModifiedLuGre(1e5, -1.0, 1.0, 1.0, 1.0, 100.0)
    with pytest.raises(InputError, match="a0 must be > 0"):
        ModifiedLuGre(1e5, 1.0, 1.0, 1.0, 1.0, 0.0)
    with pytest.raises(InputError, match="missing key.*a0"):
        damper_from_dict({"sigma_a": 1, "sigma_0": 1, "sigma_1": 1, "sigma_2": 1, "sigma_b": 1})


@settings(max_examples=60, deadline=None)
@given(
    d=params,
    xd=st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=200),
    dt=st.floats(1e-6, 1e-1),
    v=st.floats(0.0, 5.0),
)
def test_z_bounded_by_one_over_a0(d, xd, dt, v):
    """|z| <= 1/a0 for any velocity history, any step (exact update of (3))."""
    _, z = d.response(np.array(xd), v, dt)
    assert np.all(np.abs(z) <= 1.0 / d.a0 * (1 + 1e-12))


@pytest.mark.parametrize("xd", [-0.4, -0.02, 0.05, 0.8])
@pytest.mark.parametrize("v", [0.0, 1.3, 5.0])
def test_steady_state_force_closed_form(xd, v):
    """At constant velocity z -> sign(x')/a0: f -> (sa + s0 v)/a0 sign + (s2 + sb v) x'."""
    dt = 1e-4
    n = int(20.0 / (D.a0 * abs(xd)) / dt) + 10  # 20 time constants of (3)
    f, z = D.response(np.full(n, xd), v, dt)
    closed = (D.sigma_a + D.sigma_0 * v) / D.a0 * np.sign(xd) + (D.sigma_2 + D.sigma_b * v) * xd
    assert f[-1] == pytest.approx(closed, rel=2e-8)
    assert D.steady_state_force(xd, v) == pytest.approx(closed, rel=1e-12)


def test_force_matches_naive_twin():
    rng = np.random.default_rng(0)
    z, xd, v = rng.uniform(-1e-3, 1e-3, 50), rng.normal(size=50), rng.uniform(0, 5, 50)
    np.testing.assert_allclose(
        D.force(z, xd, v), [naive_force(D.as_array(), *a) for a in zip(z, xd, v, strict=True)]
    )


def test_response_kernel_matches_solve_ivp_and_converges():
    """The compiled exact-exponential z update vs solve_ivp on (3); error falls as dt^2."""
    amp, w = 0.01, 2 * np.pi * 2.0

    def xdot(t):
        return amp * w * np.cos(w * t)

    errs = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        t = np.arange(0, 1.0 + dt / 2, dt)
        f, z = D.response(xdot(t), 2.0, dt)
        f_ref, z_ref = naive_response(D.as_array(), t, xdot, lambda _: 2.0)
        errs.append(np.max(np.abs(f - f_ref)) / np.ptp(f_ref))
    assert errs[-1] < 3e-6
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(order > 1.6), (errs, order)


@settings(max_examples=40, deadline=None)
@given(
    d=params,
    amps=st.lists(st.floats(1e-4, 0.05), min_size=1, max_size=3),
    freq=st.floats(0.2, 5.0),
    v=st.floats(0.0, 5.0),
)
def test_damper_dissipates_over_every_closed_cycle(d, amps, freq, v):
    """For any v >= 0 the work done on the damper over a closed (periodic) cycle is >= 0."""
    period = 1.0 / freq
    dt = period / 4000
    t = np.arange(0, 6 * period + dt / 2, dt)
    w = 2 * np.pi * freq
    xd = sum(a * w * (k + 1) * np.cos((k + 1) * w * t + k) for k, a in enumerate(amps))
    f, _ = d.response(xd, v, dt)
    last = t >= 5 * period - 1e-12  # the sixth cycle, after the transient
    power = f[last] * xd[last]
    work = np.trapezoid(power, t[last])
    scale = np.trapezoid(np.abs(power), t[last])
    assert work >= -1e-6 * scale


def test_inverse_round_trips_forward_model():
    rng = np.random.default_rng(3)
    z = rng.uniform(-1, 1, 500) / D.a0
    xd = rng.normal(scale=0.3, size=500)
    v = rng.uniform(0, D.v_max, 500)
    f = D.force(z, xd, v)
    v_back = D.inverse(f, z, xd)
    ok = np.abs(D.sigma_0 * z + D.sigma_b * xd) > 1e-3
    np.testing.assert_allclose(v_back[ok], v[ok], rtol=1e-12, atol=1e-12)
    assert np.all((v_back >= 0) & (v_back <= D.v_max))


def test_inverse_clips_to_semi_active_range():
    z, xd = 0.5 / D.a0, 0.2  # extension: more voltage = more resisting force
    assert D.inverse(1e7, z, xd) == D.v_max
    assert D.inverse(-1e7, z, xd) == 0.0


def test_theta_form_equals_force():
    """f = rho1 . theta1 + rho2 . theta2 (the controller's linear-in-parameters form)."""
    rng = np.random.default_rng(5)
    z, xd, v = rng.uniform(-1e-3, 1e-3, 20), rng.normal(size=20), rng.uniform(0, 5, 20)
    th1, th2 = D.theta()
    rho1, rho2 = D.regressors(z, xd, v)
    np.testing.assert_allclose(rho1 @ th1 + rho2 @ th2, D.force(z, xd, v), rtol=1e-12)


def test_linear_damper_kernel_and_model():
    """The linear damper's engine kernel is f = c x' whatever its (absent) state and voltage."""
    lin = LinearDamper(1500.0)
    kernel = lin.kernel
    s = lin.initial_state()
    xd = np.linspace(-1, 1, 11)
    got = [kernel.force(lin.kernel_params(), s, 0, 0.01, x, 2.0) for x in xd]
    np.testing.assert_allclose(got, 1500.0 * xd, rtol=1e-15)
    np.testing.assert_allclose(lin.force(0.3, xd, 2.0), 1500.0 * xd)
    assert kernel.n_state == 0 and lin.v_max == 0.0 and lin.linearization() == (0.0, 0.0, 1500.0)
    with pytest.raises(InputError, match="c_damper"):
        LinearDamper(-1.0)
