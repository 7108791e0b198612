"""The adaptive controller (4)-(26): the Lyapunov identity, invariants, identifiability."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from semiactive import ConstantVoltage, ModifiedLuGre, QuarterCar, default_damper, simulate
from semiactive.control.adaptive import (
    ESTIMATE_NAMES,
    STATE,
    AdaptiveController,
    AdaptiveGains,
    adaptive_law,
    true_estimates,
)
from semiactive.control.controllers import QUARTER_MEAS
from semiactive.models.roads import PaperRoad

DAMPER = default_damper()
CAR = QuarterCar()


def _one_dof_rates(state, true, ctrl):
    """Closed-loop right-hand sides of the 1-DOF analogue: mass m on spring k, damping c and
    the MR damper to ground (the body row with the wheel held at 0), with the controller's own
    law (no clip). Returns (derivatives dict, intermediate values)."""
    x, xd, z, zh, z1, z2, z3 = (state[k] for k in ("x", "xd", "z", "zh", "z1", "z2", "z3"))
    est = state["est"]
    p = ctrl.params()
    s = np.zeros(STATE.size)
    s[STATE.slice("estimates")] = est
    s[STATE.slice("z_hat")] = zh
    s[STATE.slice("zeta")] = (z1, z2, z3)
    meas = QUARTER_MEAS.pack(x1=0.0, x2=x, x1_dot=0.0, x2_dot=xd, d=0.0, stroke=x,
                             stroke_dot=xd, f_meas=0.0, x2_ddot=0.0, x1_ddot=0.0)  # fmt: skip
    v, v_cmd, beta, htr, dest, u1, u2, u3 = adaptive_law(meas, p, s, False)
    m, c, k = true["m2"], true["c"], true["k2"]
    th11, th12, th13, th21, th22 = (true[n] for n in ESTIMATE_NAMES[5:])
    a0 = ctrl.damper_estimate.a0
    f = th11 * z + th12 * v * z - th13 * abs(xd) * z + th21 * xd + th22 * v * xd
    lam = a0 * abs(xd)
    rates = {
        "x": xd,
        "xd": (-c * xd - k * x - f) / m,
        "z": xd - lam * z,  # (3)
        "zh": xd - lam * zh,  # (17)
        "z1": -lam * z1 + u1,  # (24)
        "z2": -lam * z2 + u2,
        "z3": -lam * z3 + u3,
        "est": np.array(dest),
    }
    return rates, {"v": v, "beta": beta, "r": htr}


@pytest.mark.parametrize("layer", [False, True])
@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(-0.05, 0.05),
    xd=st.floats(-1.0, 1.0).filter(lambda u: abs(u) > 1e-3),
    zf=st.floats(-1.0, 1.0),
    zhf=st.floats(-1.0, 1.0),
    zetas=st.tuples(*(st.floats(-1e-3, 1e-3),) * 3),
    err=st.lists(st.floats(-0.5, 0.5), min_size=10, max_size=10),
)
def test_lyapunov_derivative_equals_equation_25(layer, x, xd, zf, zhf, zetas, err):
    """dV/dt of (19) by the chain rule from the closed-loop right-hand sides equals (25) <= 0.

    The 1-DOF analogue (one input, one equation) is where the paper's derivation is exact; the
    controller's own law (objective "body", no clip) supplies v and every estimate rate, so a
    wrong sign anywhere in (10)-(24) breaks the identity.

    With the voltage penalty of ``adaptive-smooth`` (``layer``) the identity becomes
    ``dV/dt = (25) - r e``, ``e = beta (v - num/beta)`` the force the law declines to ask for,
    with ``|e| = |num| delta^2 / (beta^2 + delta^2)``."""
    # the guard is not the subject here: a small beta_min, and states where it is inactive
    gains = AdaptiveGains(beta_min=1.0)
    ctrl = AdaptiveController(CAR, DAMPER, gains, objective="body", boundary_layer=layer)
    a0 = DAMPER.a0
    truth = true_estimates(CAR, DAMPER)
    true = dict(zip(ESTIMATE_NAMES, truth, strict=True))
    est = truth * (1.0 + np.array(err))
    state = {"x": x, "xd": xd, "z": zf / a0, "zh": zhf / a0, "z1": zetas[0], "z2": zetas[1],
             "z3": zetas[2], "est": est}  # fmt: skip
    rates, info = _one_dof_rates(state, true, ctrl)
    g = ctrl.gains
    assume(abs(info["beta"]) > 10 * g.beta_min)  # the guard is not active
    # the force the law declines to ask for (0 without the layer)
    exact = AdaptiveController(CAR, DAMPER, gains, objective="body")
    v_exact = _one_dof_rates(state, true, exact)[1]["v"]
    e = info["beta"] * (info["v"] - v_exact)
    if layer:
        num = info["beta"] * v_exact
        delta = g.beta_layer
        assert abs(e) == pytest.approx(abs(num) * delta**2 / (info["beta"] ** 2 + delta**2),
                                       rel=1e-9, abs=1e-12)  # fmt: skip
    else:
        assert e == 0.0
    m, r = true["m2"], info["r"]
    a2 = g.alpha[1]
    zt, zt_dot = state["z"] - state["zh"], rates["z"] - rates["zh"]
    r_dot = rates["xd"] + a2 * rates["x"]
    gam = np.array(list(g.gamma_phi) + [g.gamma_1[0], g.gamma_1[1], g.gamma_1[2]]
                   + list(g.gamma_2))  # fmt: skip
    tilde = truth - est
    tilde_dot = -rates["est"]
    th1 = truth[5:8]
    zeta = np.array([state["z1"], state["z2"], state["z3"]])
    zeta_dot = np.array([rates["z1"], rates["z2"], rates["z3"]])
    # (19) differentiated term by term (only m2, c, k2 of phi move: the 1-DOF parameters)
    moving = np.array([False, True, True, False, True] + [True] * 5)
    dV = (m * r * r_dot + zt * zt_dot + np.sum(tilde[moving] * tilde_dot[moving] / gam[moving])
          + np.sum(th1 * (zt - zeta) * (zt_dot - zeta_dot)))  # fmt: skip
    lam = a0 * abs(xd)
    eq25 = -g.K[1] * r**2 - lam * zt**2 - np.sum(th1 * lam * (zt - zeta) ** 2)
    scale = (abs(m * r * r_dot) + abs(zt * zt_dot)
             + np.sum(np.abs(tilde[moving] * tilde_dot[moving] / gam[moving]))
             + np.sum(np.abs(th1 * (zt - zeta) * (zt_dot - zeta_dot))))  # fmt: skip
    assert dV == pytest.approx(eq25 - r * e, abs=1e-9 * (scale + abs(r * e)) + 1e-15)
    assert eq25 <= 0.0
    # the estimates of m1 and k1 do not move on the body objective
    assert rates["est"][0] == 0.0 and rates["est"][3] == 0.0


def test_parameters_identifiable_only_up_to_scale():
    """Scaling M, C, K (with k1 in L) and the damper's sigmas by one factor changes nothing
    measurable: why no adaptation law can make the estimates converge without a force (or
    other absolute) reference."""
    road = PaperRoad(seed=3)
    alpha = 1.3
    scaled_car = QuarterCar(*(alpha * CAR.as_array()))
    d = DAMPER.to_dict()
    scaled_damper = ModifiedLuGre(**{k: (alpha * v if k.startswith("sigma") else v)
                                     for k, v in d.items()})  # fmt: skip
    a = simulate(road, ConstantVoltage(2.0), duration=22.0, dt=1e-4)
    b = simulate(road, ConstantVoltage(2.0), duration=22.0, dt=1e-4, vehicle=scaled_car,
                 damper=scaled_damper)  # fmt: skip
    for sig in ("x1", "x2", "x1_dot", "x2_dot", "x2_ddot"):
        np.testing.assert_allclose(getattr(b, sig), getattr(a, sig), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b.f, alpha * a.f, rtol=1e-9, atol=1e-9)  # only a load cell sees it


@pytest.mark.xdist_group("adaptive-engine")  # its engine compiled once, not per worker
@pytest.mark.parametrize(
    "name", ["adaptive", "adaptive-body", "adaptive-composite", "adaptive-smooth"]
)
def test_voltage_within_limits_and_estimates_frozen_after_adaptation(name):
    ctrl = AdaptiveController.variant(name, CAR, DAMPER)
    res = simulate(PaperRoad(seed=5), ctrl, duration=14.0, dt=1e-4)
    assert np.all((res.v >= 0.0) & (res.v <= DAMPER.v_max))
    after = res.t > ctrl.adapt_until + 1e-4
    for n in ESTIMATE_NAMES:
        assert np.all(res.record[n][after] == res.record[n][after][0]), n
    assert np.all(np.abs(res.record["z_hat"]) <= 1 / DAMPER.a0 * (1 + 1e-12))


def test_composite_estimates_converge_within_5_percent():
    ctrl = AdaptiveController.variant("adaptive-composite", CAR, DAMPER)
    res = simulate(PaperRoad(seed=7), ctrl, duration=11.0, dt=1e-4)
    est = np.array([res.record[n][-1] for n in ESTIMATE_NAMES])
    truth = true_estimates(CAR, DAMPER)
    assert np.all(np.abs(est / truth - 1) < 0.05), dict(zip(ESTIMATE_NAMES, est / truth - 1,
                                                            strict=True))  # fmt: skip
    # they started 15 % / 10 % off
    assert np.all(np.abs(ctrl.initial_estimates() / truth - 1) > 0.09)
