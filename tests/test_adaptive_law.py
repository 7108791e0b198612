"""The adaptive law (10)-(13), (22), (24) against its plain NumPy twin (``tests/naive.py``), for
both objectives, at random states; and the literal voltage is the least-squares solution of
(13). A sign flip of chi, of an adaptation law, or a dropped gain changes the law at almost every
state, so these tests fail on each of those mutations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semiactive import QuarterCar, default_damper
from semiactive.control.adaptive import (
    STATE,
    AdaptiveController,
    AdaptiveGains,
    adaptive_law,
    true_estimates,
)
from semiactive.control.controllers import QUARTER_MEAS

import naive

CAR, DAMPER = QuarterCar(), default_damper()
TRUTH = true_estimates(CAR, DAMPER)


def _f(lo, hi):
    """Floats in [lo, hi] without subnormal numbers (no physical state is 1e-320 m, and their
    precision is not that of a float)."""
    return st.floats(lo, hi, allow_subnormal=False)


states = st.fixed_dictionaries({
    "x1": _f(-0.03, 0.03), "x2": _f(-0.05, 0.05), "x1d": _f(-1.0, 1.0),
    "x2d": _f(-1.0, 1.0), "d": _f(-0.03, 0.03), "zf": _f(-1.0, 1.0),
    "zeta": st.tuples(*(_f(-1e-3, 1e-3),) * 3),
    "err": st.lists(_f(-0.5, 0.5), min_size=10, max_size=10),
})  # fmt: skip


def _pack(state):
    s = np.zeros(STATE.size)
    est = TRUTH * (1.0 + np.array(state["err"]))
    s[STATE.slice("estimates")] = est
    s[STATE.slice("z_hat")] = state["zf"] / DAMPER.a0
    s[STATE.slice("zeta")] = state["zeta"]
    meas = QUARTER_MEAS.pack(x1=state["x1"], x2=state["x2"], x1_dot=state["x1d"],
                             x2_dot=state["x2d"], d=state["d"], stroke=state["x2"] - state["x1"],
                             stroke_dot=state["x2d"] - state["x1d"], f_meas=0.0,
                             x2_ddot=0.0, x1_ddot=0.0)  # fmt: skip
    return meas, s, est


def _close(a, b, size, rtol=1e-9):
    """``a`` and ``b`` agree to ``rtol`` of ``size``, the magnitude of the terms they are sums
    of (a difference of large terms cannot be compared relative to itself)."""
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    # (plus 1e-250: products of tiny inputs underflow differently in the two orders of
    # operations, far below any physical scale)
    return np.all(np.abs(a - b) <= rtol * (np.maximum(np.abs(a), np.abs(b)) + size) + 1e-250)


def _term_sizes(state, est, gains, v):
    """Magnitudes of the terms of v_cmd, H^T r and each estimate rate (sums of absolute
    values)."""
    x1, x2, x1d, x2d, d = (abs(state[k]) for k in ("x1", "x2", "x1d", "x2d", "d"))
    a1, a2 = gains.alpha
    r = np.array([x1d + a1 * x1, x2d + a2 * x2])
    ya = np.array([[a1 * x1d, 0.0, x1d + x2d, d + x1, x1 + x2],
                   [0.0, a2 * x2d, x1d + x2d, 0.0, x1 + x2]])  # fmt: skip
    zh, xd = abs(state["zf"]) / DAMPER.a0, x1d + x2d
    zeta = np.abs(state["zeta"])
    e = np.abs(est)
    chi = e[5] * zh + e[7] * xd * zh + e[8] * xd
    rhs = np.array(gains.K) * r + chi + ya @ e[:5] + e[5] * zeta[0] + e[7] * xd * zeta[2]
    beta = max(gains.beta_min, abs(e[6] * zh) + e[9] * xd + e[6] * zeta[1])
    htr = r.sum()
    dphi = np.array(gains.gamma_phi) * (ya.T @ r)
    g1, g2, g3 = gains.gamma_1
    av = abs(v)
    dth1 = np.array([g1 * (zh + zeta[0]), g2 * av * (zh + zeta[1]), g3 * xd * (zh + zeta[2])])
    dth2 = np.array(gains.gamma_2) * np.array([xd, av * xd])
    return rhs.sum() / beta, htr, np.concatenate([dphi, dth1 * htr, dth2 * htr])


@pytest.mark.parametrize("objective", ["both", "body", "body+layer"])
@pytest.mark.parametrize("clip", [False, True])
@settings(max_examples=150, deadline=None)
@given(state=states)
def test_compiled_law_equals_its_numpy_twin(objective, clip, state):
    gains = AdaptiveGains()
    layer = objective == "body+layer"
    objective = objective.removesuffix("+layer")
    ctrl = AdaptiveController(CAR, DAMPER, gains, objective=objective, boundary_layer=layer)
    meas, s, est = _pack(state)
    v, v_cmd, beta, htr, dest, u1, u2, u3 = adaptive_law(meas, ctrl.params(), s, clip)
    tw = naive.adaptive_law(
        {"x1": state["x1"], "x2": state["x2"], "x1d": state["x1d"], "x2d": state["x2d"],
         "d": state["d"]}, est, state["zf"] / DAMPER.a0, np.array(state["zeta"]), gains,
        objective, DAMPER.a0, DAMPER.v_max if clip else None, layer)  # fmt: skip
    t_vcmd, t_v, t_beta, t_htr, t_dest, t_inputs = tw
    v_size, htr_size, dest_size = _term_sizes(state, est, gains, v)
    assert _close(v_cmd, t_vcmd, v_size) and _close(v, t_v, v_size)
    assert _close(beta, t_beta, 0.0) and _close(htr, t_htr, htr_size)
    for i in range(10):  # each estimate's rate against the size of its own terms
        assert _close(dest[i], t_dest[i], dest_size[i]), (i, dest[i], t_dest[i])
    assert _close((u1, u2, u3), t_inputs, htr_size * max(1.0, abs(v)))


@pytest.mark.parametrize("law", ["literal", "smooth"])
@settings(max_examples=100, deadline=None)
@given(state=states)
def test_literal_voltage_minimises_the_residual_of_13(law, state):
    """v_cmd (objective "both", no clip) minimises ||H v beta - rhs|| over v: a scalar
    minimisation by SciPy (bounded Brent) finds the same v, and moving v either way raises the
    residual. ``smooth`` (adaptive-smooth's law: body row, voltage penalty): v_cmd minimises
    ``(beta v - rhs_2)^2 + delta^2 v^2``."""
    from scipy.optimize import minimize_scalar

    gains = AdaptiveGains()
    smooth = law == "smooth"
    ctrl = AdaptiveController(CAR, DAMPER, gains, objective="body" if smooth else "both",
                              boundary_layer=smooth)  # fmt: skip
    meas, s, est = _pack(state)
    v, v_cmd, beta, *_ = adaptive_law(meas, ctrl.params(), s, False)
    # rhs of (13) from the equations, independently of both implementations' v formula
    H = np.array([-1.0, 1.0])
    x1, x2, x1d, x2d, d = (state[k] for k in ("x1", "x2", "x1d", "x2d", "d"))
    a1, a2 = gains.alpha
    r = np.array([x1d + a1 * x1, x2d + a2 * x2])
    Y = np.array([[a1 * x1d, 0.0, x2d - x1d, d - x1, x2 - x1],
                  [0.0, a2 * x2d, x1d - x2d, 0.0, x1 - x2]])  # fmt: skip
    zh, xd = state["zf"] / DAMPER.a0, x2d - x1d
    z1, _, z3 = state["zeta"]
    chi = -est[5] * zh + est[7] * abs(xd) * zh - est[8] * xd
    rhs = np.diag(gains.K) @ r + H * chi + Y @ est[:5] + H * (-est[5] * z1 + est[7] * abs(xd) * z3)

    def residual(u):
        if smooth:
            return float((u * beta - rhs[1]) ** 2 + (gains.beta_layer * u) ** 2)
        return float(np.sum((H * u * beta - rhs) ** 2))

    scale = abs(v_cmd) + 1.0
    best = minimize_scalar(residual, bounds=(v_cmd - 10 * scale, v_cmd + 10 * scale),
                           method="bounded", options={"xatol": 1e-10 * scale})  # fmt: skip
    assert best.x == pytest.approx(v_cmd, abs=1e-6 * scale)
    step = 1e-3 * scale
    assert residual(v_cmd) <= min(residual(v_cmd + step), residual(v_cmd - step))


def _kernel_step(ctrl, meas, s, t=0.0, dt=1e-4):
    v, rec = np.zeros(1), np.zeros(len(ctrl.record_names))
    ctrl.kernel(0, t, dt, meas, ctrl.params(), s, v, rec)
    return v[0]


@pytest.mark.parametrize("factor, bound", [(10.0, 2.0), (0.1, 0.5)])
def test_projection_clips_every_estimate_to_half_and_twice_its_initial_value(factor, bound):
    """adaptive-composite projects each estimate onto [0.5, 2] times its initial value (the
    docstring's bounds): estimates put at 10 (0.1) times their initial values are at exactly 2
    (0.5) times them after one step of adaptation (all but a few the update moves inside);
    adaptive-body, without projection, keeps
    them near where they were."""
    meas = QUARTER_MEAS.pack(x1=0.001, x2=0.002, x1_dot=0.05, x2_dot=-0.02, d=0.0005,
                             stroke=0.001, stroke_dot=-0.07, f_meas=120.0, x2_ddot=0.3,
                             x1_ddot=0.0)  # fmt: skip
    for name, projected in (("adaptive-composite", True), ("adaptive-body", False)):
        ctrl = AdaptiveController.variant(name, CAR, DAMPER)
        init = ctrl.initial_estimates()
        s = ctrl.initial_state()
        s[STATE.slice("estimates")] = factor * init
        _kernel_step(ctrl, meas, s)
        est = s[STATE.slice("estimates")]
        if projected:  # (the update itself may move a few inside the bounds)
            assert np.all((est >= 0.5 * init * (1 - 1e-15)) & (est <= 2.0 * init * (1 + 1e-15)))
            assert np.sum(est == bound * init) >= 7, est / init
        else:
            assert np.all(np.abs(est / (factor * init) - 1) < 0.05)


def test_the_filters_24_integrate_their_inputs_exactly_over_a_step():
    """zeta_i' = -a0 |x'| zeta_i + u_i with (24)'s inputs u = (-r2, -v r2, |x'| r2) for the body
    objective (r2 = x2' + a2 x2, a2 = 20 1/s; v the applied voltage), held over the step:
    zeta_i(dt) = zeta_i e^(-lam dt) + u_i (1 - e^(-lam dt)) / lam, lam = a0 |x'|."""
    x2, x2d, x1d, dt = 0.01, 0.1, -0.05, 1e-4  # a state where v = v_max
    meas = QUARTER_MEAS.pack(x1=0.001, x2=x2, x1_dot=x1d, x2_dot=x2d, d=0.0005, stroke=0.001,
                             stroke_dot=x2d - x1d, f_meas=0.0, x2_ddot=0.0,
                             x1_ddot=0.0)  # fmt: skip
    ctrl = AdaptiveController.variant("adaptive-body", CAR, DAMPER)
    s = ctrl.initial_state()
    zeta0 = np.array([2e-4, -3e-4, 5e-4])
    s[STATE.slice("zeta")] = zeta0
    v = _kernel_step(ctrl, meas, s, dt=dt)
    r2, axd = x2d + 20.0 * x2, abs(x2d - x1d)
    u = np.array([-r2, -v * r2, axd * r2])
    lam = DAMPER.a0 * axd
    want = zeta0 * np.exp(-lam * dt) + u * (1 - np.exp(-lam * dt)) / lam
    assert v == DAMPER.v_max  # the voltage term of u2 counts
    np.testing.assert_allclose(s[STATE.slice("zeta")], want, rtol=1e-12)
