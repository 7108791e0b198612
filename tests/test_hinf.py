"""Tests of :mod:`semiactive.control.robust` and :mod:`semiactive.control.hinf`: our H-infinity
norm, the verified
synthesis, the quarter car.

Every check compares with an answer obtained independently of the code under test: closed
forms, a dense frequency sweep, SLICOT's AB13DD through ``control.norm``, the transfer-function
formula of the LFT, the scalar Riccati conditions of a problem with a known optimum, and the
quarter car of :mod:`semiactive.vehicle`.
"""

from __future__ import annotations

import math
import sys

import control
import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov
from scipy.optimize import brentq

from semiactive.control.hinf import (
    DEFAULT_WEIGHTS,
    HinfWeights,
    design_quarter_car_hinf,
    quarter_car_hinf_plant,
)
from semiactive.control.robust import (
    HinfResult,
    HinfSynthesisError,
    SlycotMissingError,
    closed_loop_norm,
    hinf_fixed_gamma,
    hinf_norm,
    hinf_synthesis,
    lft_lower,
    verify_gamma,
)
from semiactive.core.errors import InputError
from semiactive.models.vehicles import QuarterCar

# the module fixture runs once: every test of this module on one xdist worker
pytestmark = pytest.mark.xdist_group("hinf")

# ------------------------------------------------------------------------------------------
# helpers (independent of the module under test)
# ------------------------------------------------------------------------------------------


def freqresp(A, B, C, D, s):
    """``C (s I - A)^-1 B + D`` for one complex ``s`` (plain numpy)."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (A, B, C, D))
    if A.shape[0] == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


def sweep_max(sys_, w):
    """Largest singular value over the frequencies ``w`` (stacked numpy solves)."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (sys_.A, sys_.B, sys_.C, sys_.D))
    M = 1j * np.asarray(w)[:, None, None] * np.eye(A.shape[0]) - A
    G = C @ np.linalg.solve(M, np.broadcast_to(B, (len(w), *B.shape))) + D
    return float(np.linalg.svd(G, compute_uv=False)[:, 0].max())


def h2_norm(A, B, C):
    """H2 norm of a strictly proper stable system from the controllability Gramian."""
    X = solve_continuous_lyapunov(A, -B @ B.T)
    return float(np.sqrt(np.trace(C @ X @ C.T)))


def random_stable(rng, n, m, p):
    """Random stable system, poles shifted to Re <= -margin (possibly lightly damped)."""
    M = rng.normal(size=(n, n))
    margin = rng.uniform(0.05, 1.0)
    A = M - (np.max(np.linalg.eigvals(M).real) + margin) * np.eye(n)
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(p, n))
    D = rng.normal(size=(p, m)) * rng.integers(0, 2)
    return control.ss(A, B, C, D)


def scalar_plant(a):
    """x' = a x + w1 + u, z = [x; u], y = x + w2 (inputs [w1, w2, u], outputs [z1, z2, y])."""
    A = [[a]]
    B = [[1.0, 0.0, 1.0]]
    C = [[1.0], [0.0], [1.0]]
    D = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
    return control.ss(A, B, C, D)


def riccati_x(gamma, a):
    """Stabilising root of the scalar H-inf Riccati equation of :func:`scalar_plant`.

    With B1 = [1, 0], B2 = 1, C1 = [1; 0], D12 = [0; 1] the X equation is
    ``2 a X - (1 - gamma^-2) X^2 + 1 = 0``; its root with ``a - (1 - gamma^-2) X < 0`` is
    ``(a + s) / (1 - gamma^-2) = 1 / (s - a)``, ``s = sqrt(a^2 + 1 - gamma^-2)``. By symmetry
    ``Y = X``; the optimum is where ``rho(X Y) = X^2`` reaches ``gamma^2``.
    """
    s = math.sqrt(a * a + 1.0 - gamma**-2)
    return 1.0 / (s - a)


def optimal_gamma(a):
    # domain of the stabilising root: s > max(a, 0)
    g_min = 1.0 if a >= 0 else 1.0 / math.sqrt(1.0 + a * a)
    return brentq(lambda g: riccati_x(g, a) - g, g_min * (1 + 1e-12), 50.0, xtol=1e-14)


def ideal_loop(car, K):
    """Linear car of vehicle.py with the ideal force f = K y, y = [x1, x2, x1', x2', d].

    Inputs: road d [m]; outputs: [x2, f]; built from ``car.state_space()`` only.
    """
    G = car.state_space()
    A, B = np.asarray(G.A), np.asarray(G.B)
    Ak, Bk, Ck, Dk = (np.asarray(x) for x in (K.A, K.B, K.C, K.D))
    Cy = np.vstack([np.eye(4), np.zeros((1, 4))])
    Dy = np.array([[0.0], [0.0], [0.0], [0.0], [1.0]])
    Bd, Bf = B[:, :1], B[:, 1:]
    Acl = np.block([[A + Bf @ Dk @ Cy, Bf @ Ck], [Bk @ Cy, Ak]])
    Bcl = np.vstack([Bd + Bf @ Dk @ Dy, Bk @ Dy])
    Cx2 = np.zeros((1, Acl.shape[0]))
    Cx2[0, 1] = 1.0
    Cf = np.hstack([Dk @ Cy, Ck])
    return Acl, Bcl, np.vstack([Cx2, Cf]), np.vstack([[0.0], Dk @ Dy])


ROAD_W0 = 2 * math.pi * 20.0 * 0.1
ROAD_B = math.sqrt(16e-6 * 20.0)


@pytest.fixture(scope="module")
def design():
    return design_quarter_car_hinf(QuarterCar())


# ------------------------------------------------------------------------------------------
# hinf_norm
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("a", [0.5, 2.0, 10.0])
def test_norm_first_order(a):
    assert hinf_norm(control.ss([[-a]], [[1.0]], [[1.0]], [[0.0]])) == pytest.approx(1 / a, 1e-9)


@pytest.mark.parametrize("zeta", [0.01, 0.05, 0.2, 0.5, 0.7])
@pytest.mark.parametrize("wn", [1.0, 30.0])
def test_norm_second_order(zeta, wn):
    sys_ = control.ss(control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2]))
    expected = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2))
    assert hinf_norm(sys_) == pytest.approx(expected, rel=1e-7)


def test_norm_mimo_diagonal_and_static():
    A = np.diag([-1.0, -2.0])
    sys_ = control.ss(A, np.eye(2), np.diag([1.0, 3.0]), np.zeros((2, 2)))
    assert hinf_norm(sys_) == pytest.approx(1.5, rel=1e-9)  # max(1/1, 3/2)
    D = np.array([[1.0, 2.0], [0.0, 3.0]])
    assert hinf_norm(control.ss([], [], [], D)) == pytest.approx(np.linalg.norm(D, 2), 1e-12)
    # D dominates: G = 2 + 1/(s+1) has its peak 3 at omega = 0, |G(j inf)| = 2
    assert hinf_norm(control.ss([[-1.0]], [[1.0]], [[1.0]], [[2.0]])) == pytest.approx(3.0)
    # peak at infinity: G = 2 - 1/(s+1): |G(0)| = 1, sup = 2
    assert hinf_norm(control.ss([[-1.0]], [[1.0]], [[-1.0]], [[2.0]])) == pytest.approx(2.0)


def test_norm_unstable_and_marginal_are_inf():
    assert hinf_norm(control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]])) == math.inf
    assert hinf_norm(control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])) == math.inf
    undamped = control.ss(control.tf([1.0], [1.0, 0.0, 4.0]))
    assert hinf_norm(undamped) == math.inf


def test_norm_random_against_sweep_and_ab13dd():
    rng = np.random.default_rng(20240611)
    w = np.logspace(-3, 3, 20000)
    for _ in range(25):
        n, m, p = (int(x) for x in rng.integers(1, 6, size=3))
        sys_ = random_stable(rng, n, m, p)
        ours = hinf_norm(sys_)
        ref = control.norm(sys_, "inf", tol=1e-10)  # SLICOT AB13DD, an independent code
        assert ours == pytest.approx(ref, rel=1e-6)
        # documented guarantee lb <= ||G|| <= (1 + 2 tol) lb, tol = 1e-8 ...
        dense = sweep_max(sys_, w)
        assert dense <= ours * (1 + 2e-8 + 1e-12)
        # ... and a dense sweep gets close to it from below
        assert dense >= ours * (1 - 5e-3)


def test_norm_rejects_bad_input():
    with pytest.raises(InputError):
        hinf_norm(control.tf([1.0], [1.0, 1.0]))
    with pytest.raises(InputError):
        hinf_norm(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 0.1))
    with pytest.raises(InputError):
        hinf_norm(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), tol=0.0)
    with pytest.raises(TypeError):
        hinf_norm(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), rtol=1e-3)


# ------------------------------------------------------------------------------------------
# lower LFT and the achieved-norm checks
# ------------------------------------------------------------------------------------------


def test_lft_lower_matches_transfer_formula():
    rng = np.random.default_rng(7)
    nmeas, ncon, m1, p1 = 2, 1, 2, 3
    P = random_stable(rng, 4, m1 + ncon, p1 + nmeas)
    P = control.ss(P.A, P.B, P.C, rng.normal(size=(p1 + nmeas, m1 + ncon)))  # D22 != 0
    K = control.ss(
        -np.eye(2) * 3.0,
        rng.normal(size=(2, nmeas)),
        rng.normal(size=(ncon, 2)),
        0.1 * rng.normal(size=(ncon, nmeas)),
    )
    CL = lft_lower(P, K, nmeas, ncon)
    CL_control = P.lft(K, nu=ncon, ny=nmeas)
    for w in (0.0, 0.3, 2.0, 40.0):
        Pj = freqresp(P.A, P.B, P.C, P.D, 1j * w)
        Kj = freqresp(K.A, K.B, K.C, K.D, 1j * w)
        P11, P12 = Pj[:p1, :m1], Pj[:p1, m1:]
        P21, P22 = Pj[p1:, :m1], Pj[p1:, m1:]
        expected = P11 + P12 @ Kj @ np.linalg.solve(np.eye(nmeas) - P22 @ Kj, P21)
        np.testing.assert_allclose(
            freqresp(CL.A, CL.B, CL.C, CL.D, 1j * w), expected, rtol=1e-9, atol=1e-12
        )
        np.testing.assert_allclose(
            freqresp(CL_control.A, CL_control.B, CL_control.C, CL_control.D, 1j * w),
            expected,
            rtol=1e-9,
            atol=1e-12,
        )


def test_verify_gamma_catches_a_controller_that_misses_its_claim():
    P = scalar_plant(0.0)
    res = hinf_synthesis(P, 1, 1)
    K = res.controller
    claim = res.gamma
    assert verify_gamma(P, K, claim, 1, 1)
    assert not verify_gamma(P, K, 0.99 * claim, 1, 1)

    # the same controller with a 3x output gain: still stabilising, but misses the claim
    K3 = control.ss(K.A, K.B, 3.0 * np.asarray(K.C), 3.0 * np.asarray(K.D))
    assert math.isfinite(closed_loop_norm(P, K3, 1, 1))
    assert closed_loop_norm(P, K3, 1, 1) > claim * 1.01
    assert not verify_gamma(P, K3, claim, 1, 1)

    # a mistuned static gain u = -0.1 y: T_zw(0) = [[10, -1], [-1, 0]] by hand
    Kbad = control.ss([], [], [], [[-0.1]])
    t0 = np.linalg.svd(np.array([[10.0, -1.0], [-1.0, 0.0]]), compute_uv=False)[0]
    assert closed_loop_norm(P, Kbad, 1, 1) >= t0 * (1 - 1e-9)
    assert not verify_gamma(P, Kbad, claim, 1, 1)

    # u = +2 y: closed-loop pole at +2, unstable
    Kunst = control.ss([], [], [], [[2.0]])
    assert closed_loop_norm(P, Kunst, 1, 1) == math.inf
    assert not verify_gamma(P, Kunst, 1e9, 1, 1)


# ------------------------------------------------------------------------------------------
# synthesis on a problem with a known optimum
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("a", [0.0, 1.0, -1.0])
def test_known_optimum_riccati_root(a):
    # X(gamma) = gamma  <=>  gamma^2 - 2 a gamma - 2 = 0 (square s = a + 1/gamma)
    assert optimal_gamma(a) == pytest.approx(a + math.sqrt(a * a + 2.0), rel=1e-12)


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("a", [0.0, 1.0, -1.0])
def test_known_optimum_synthesis(a, force):
    P = scalar_plant(a)
    g_opt = optimal_gamma(a)
    res = hinf_synthesis(P, 1, 1, _force_bisection=force)
    assert isinstance(res, HinfResult)
    assert res.method == ("sb10fd-bisection" if force else "hinfsyn")
    assert res.controller.ninputs == 1 and res.controller.noutputs == 1
    assert np.max(np.linalg.eigvals(res.closed_loop.A).real) < 0
    assert g_opt * (1 - 1e-6) <= res.gamma <= g_opt * 1.01
    # the returned gamma is the achieved norm, recomputed here from scratch
    assert res.gamma == pytest.approx(closed_loop_norm(P, res.controller, 1, 1), rel=1e-9)
    assert res.gamma == pytest.approx(control.norm(res.closed_loop, "inf", tol=1e-10), rel=1e-6)


def test_fixed_gamma_meets_request_and_fails_below_optimum():
    P = scalar_plant(0.0)
    res = hinf_fixed_gamma(P, 1, 1, 2.0)
    assert res.method == "sb10fd" and res.reported_gamma == 2.0
    assert math.sqrt(2.0) * (1 - 1e-6) <= res.gamma <= 2.0 * (1 + 1e-6)
    assert verify_gamma(P, res.controller, 2.0, 1, 1)
    with pytest.raises(HinfSynthesisError):
        hinf_fixed_gamma(P, 1, 1, 1.3)  # below sqrt(2)


def test_synthesis_argument_validation(monkeypatch):
    P = scalar_plant(0.0)
    for nmeas, ncon in [(0, 1), (1, 0), (1.0, 1), (True, 1), (1, 3), (3, 1)]:
        with pytest.raises(InputError):
            hinf_synthesis(P, nmeas, ncon)
    with pytest.raises(InputError):
        hinf_synthesis(control.tf([1.0], [1.0, 1.0]), 1, 1)
    with pytest.raises(InputError):
        hinf_synthesis(control.ss(P.A, P.B, P.C, P.D, 0.01), 1, 1)
    with pytest.raises(InputError):
        hinf_synthesis(P, 1, 1, gamma_tol=0.0)
    with pytest.raises(InputError):
        hinf_synthesis(P, 1, 1, max_bisections=-1)
    with pytest.raises(TypeError):
        hinf_synthesis(P, 1, 1, gamma_tolerance=1e-3)
    monkeypatch.setitem(sys.modules, "slycot", None)
    with pytest.raises(SlycotMissingError) as info:
        hinf_synthesis(P, 1, 1)
    assert isinstance(info.value, ImportError)


# ------------------------------------------------------------------------------------------
# hinfsyn's misreported gamma: the quarter-car plant
# ------------------------------------------------------------------------------------------


def test_hinfsyn_misreport_is_caught_and_bisection_result_verified():
    P = quarter_car_hinf_plant(QuarterCar(), DEFAULT_WEIGHTS)
    _K0, _cl, reported, _rc = control.hinfsyn(P, 5, 1)
    res = hinf_synthesis(P, 5, 1)
    assert res.reported_gamma == pytest.approx(reported)
    # python-control 0.10.2: hinfsyn's controller achieves far more than it reports
    assert res.hinfsyn_gamma > 1.5 * res.reported_gamma
    assert res.method == "sb10fd-bisection" and res.iterations > 1
    recomputed = closed_loop_norm(P, res.controller, 5, 1)
    assert res.gamma == pytest.approx(recomputed, rel=1e-9)
    assert res.gamma == pytest.approx(control.norm(res.closed_loop, "inf", tol=1e-10), rel=1e-6)
    assert res.gamma < res.hinfsyn_gamma
    assert verify_gamma(P, res.controller, res.gamma, 5, 1)


# ------------------------------------------------------------------------------------------
# quarter car
# ------------------------------------------------------------------------------------------


def test_quarter_car_plant_structure():
    car = QuarterCar()
    W = HinfWeights()
    P = quarter_car_hinf_plant(car, W)
    G = car.state_space()  # inputs [d, f], outputs [x1, x2, x1', x2', x2'']
    A, B, C, D = (np.asarray(x) for x in (P.A, P.B, P.C, P.D))
    assert (P.nstates, P.ninputs, P.noutputs) == (5, 7, 10)
    np.testing.assert_allclose(A[:4, :4], G.A)
    np.testing.assert_allclose(A[:4, 4], np.asarray(G.B)[:, 0])  # road enters like vehicle.py
    np.testing.assert_allclose(B[:4, 6], np.asarray(G.B)[:, 1])  # force enters like vehicle.py
    assert A[4, 4] == pytest.approx(-ROAD_W0) and B[4, 0] == pytest.approx(ROAD_B)
    # z_acc = W.acc * x2'' (vehicle.py's fifth output, with d replaced by the state)
    np.testing.assert_allclose(C[0, :4], W.acc * np.asarray(G.C)[4])
    assert D[0, 6] == pytest.approx(W.acc * np.asarray(G.D)[4, 1])
    assert np.linalg.matrix_rank(D[:5, 6:]) == 1  # D12 full column rank
    assert np.linalg.matrix_rank(D[5:, :6]) == 5  # D21 full row rank
    np.testing.assert_allclose(C[5:], np.eye(5))
    with pytest.raises(InputError):
        HinfWeights(force=0.0)
    with pytest.raises(InputError):
        quarter_car_hinf_plant(car, {"acc": 1.0})


def test_quarter_car_design(design):
    car = QuarterCar()
    K = design.controller
    assert (K.ninputs, K.noutputs) == (5, 1)
    assert math.isfinite(design.gamma) and design.gamma > 0
    assert np.max(np.linalg.eigvals(design.result.closed_loop.A).real) < 0
    assert design.gamma == pytest.approx(closed_loop_norm(design.plant, K, 5, 1), rel=1e-9)
    assert (
        design.optimal.gamma <= design.gamma <= design.backoff * design.optimal.gamma * (1 + 1e-6)
    )
    # the ideal loop on vehicle.py's car is stable and holds the body better than a passive
    # car with 300 + 1500 N s/m, for the road filter (29)
    Acl, Bcl, Ccl, _ = ideal_loop(car, K)
    assert np.max(np.linalg.eigvals(Acl).real) < 0
    road_A = np.array([[-ROAD_W0]])
    road_B = np.array([[ROAD_B]])

    def body_h2(A_, B_, Cx2):  # road filter in series with d -> x2
        n = A_.shape[0]
        As = np.block([[road_A, np.zeros((1, n))], [B_, A_]])
        Bs = np.vstack([road_B, np.zeros((n, 1))])
        return h2_norm(As, Bs, np.hstack([[[0.0]], Cx2]))

    active = body_h2(Acl, Bcl, Ccl[:1])
    Gp = QuarterCar(c=300.0 + 1500.0).state_space()
    passive = body_h2(np.asarray(Gp.A), np.asarray(Gp.B)[:, :1], np.asarray(Gp.C)[1:2])
    assert active < 0.5 * passive


def test_quarter_car_discretization_matches_continuous(design):
    dt = 1e-4
    Ad, Bd, Cd, Dd = design.discretize(dt)
    K = design.controller
    assert Ad.shape == (K.nstates, K.nstates) and Bd.shape == (K.nstates, 5)
    assert Cd.shape == (1, K.nstates) and Dd.shape == (1, 5)
    assert np.max(np.abs(np.linalg.eigvals(Ad))) < 1
    for f in np.logspace(-1, 2, 40):
        w = 2 * math.pi * f
        z = np.exp(1j * w * dt)
        Gd = Cd @ np.linalg.solve(z * np.eye(Ad.shape[0]) - Ad, Bd) + Dd
        Gc = freqresp(K.A, K.B, K.C, K.D, 1j * w)
        assert np.linalg.norm(Gd - Gc) <= 5e-3 * np.linalg.norm(Gc)
    with pytest.raises(InputError):
        design.discretize(0.0)


def test_design_backoff_one_returns_the_optimum_and_rejects_bad_backoff():
    d1 = design_quarter_car_hinf(QuarterCar(), backoff=1.0)
    assert d1.result is d1.optimal and d1.gamma == d1.optimal.gamma
    with pytest.raises(InputError):
        design_quarter_car_hinf(QuarterCar(), backoff=0.9)
    with pytest.raises(TypeError):
        design_quarter_car_hinf(QuarterCar(), gamma=1.0)


def test_docstring_examples():
    import doctest

    import semiactive.control.hinf

    result = doctest.testmod(semiactive.control.hinf, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0


def test_clipped_controller_kernel_steps_its_state_space_and_observer_by_hand():
    """One step of the clipped H-infinity kernel with a literal 2nd-order controller: the wanted
    force f_c = Cd x + Dd y (y = [x1, x2, x1', x2', d]), the state update x+ = Ad x + Bd y, the
    voltage of (34) written out from the damper's fields at the observer's z^ = 1e-4 m, and the
    observer (17) in closed form with the damper's a0: f_c = 100 + 150 = 250 N with x' = 0.02 m/s
    (dissipative, 0 < v < v_max)."""
    from semiactive.control.controllers import QUARTER_MEAS, ForceTrackingController
    from semiactive.models.dampers import default_damper

    d = default_damper()
    Ad = np.array([[0.9, 0.1], [-0.2, 0.8]])
    Bd = np.array([[1.0, 2.0, 3.0, 4.0, 5.0], [5.0, 4.0, 3.0, 2.0, 1.0]]) * 1e-2
    Cd = np.array([[300.0, -200.0]])
    Dd = np.array([[1e4, 3e4, 3000.0, 2000.0, -1e4]])
    x, z0, dt = np.array([0.5, 0.25]), 1e-4, 1e-3
    y = np.array([0.004, 0.005, -0.01, 0.01, 0.003])
    # Cd x = 150 - 50 = 100 N; Dd y = 40 + 150 - 30 + 20 - 30 = 150 N
    f_c = 250.0
    ctrl = ForceTrackingController(Ad, Bd, Cd, Dd, d)
    meas = QUARTER_MEAS.pack(
        x1=y[0],
        x2=y[1],
        x1_dot=y[2],
        x2_dot=y[3],
        d=y[4],
        stroke=y[1] - y[0],
        stroke_dot=0.02,
        f_meas=0.0,
        x2_ddot=0.0,
        x1_ddot=0.0,
    )
    s = np.concatenate([x, [z0], np.zeros(2)])
    v, rec = np.zeros(1), np.zeros(2)
    ctrl.kernel(0, 0.0, dt, meas, ctrl.params(), s, v, rec)
    assert rec[0] == pytest.approx(f_c, rel=1e-12) and rec[1] == z0
    f0 = d.sigma_a * z0 - d.sigma_1 * d.a0 * 0.02 * z0 + (d.sigma_1 + d.sigma_2) * 0.02
    v_want = (f_c - f0) / (d.sigma_0 * z0 + d.sigma_b * 0.02)
    assert 0.5 < v_want < d.v_max - 0.5 and v[0] == pytest.approx(v_want, rel=1e-12)
    # x+ by hand: 0.45 + 0.025 + 1e-2 (0.004 + 0.01 - 0.03 + 0.04 + 0.015) = 0.47539 and
    # -0.1 + 0.2 + 1e-2 (0.02 + 0.02 - 0.03 + 0.02 + 0.003) = 0.10033
    np.testing.assert_allclose(s[:2], [0.47539, 0.10033], rtol=1e-12)
    z_ss = 1.0 / d.a0
    assert s[2] == pytest.approx(z_ss + (z0 - z_ss) * math.exp(-d.a0 * 0.02 * dt), rel=1e-12)
    # a wish far beyond 5 V's force is clipped at v_max exactly
    big = ForceTrackingController(Ad, Bd, 30 * Cd, 30 * Dd, d)
    s = np.concatenate([x, [z0], np.zeros(2)])
    big.kernel(0, 0.0, dt, meas, big.params(), s, v, rec)
    assert v[0] == d.v_max
