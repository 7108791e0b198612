"""Every form of the modified LuGre formulas equals the paper's at random states.

The force (2), the inverse model (34) and the exact z step of (3) are written once
(:mod:`semiactive.models.damper_formulas`); these tests hold every caller of them (the Python model,
the compiled kernels, the batch engine, the identification's regressors, the theta-form of the
adaptive law, CasADi's symbols) to the equations as the paper writes them, spelled out here
independently, at states with ``x'`` and ``z`` of both signs and zero.
"""

import math

import numpy as np
import pytest

from semiactive.models.damper_formulas import LuGreCoefficients, lugre_force
from semiactive.models.damper_kernels import (
    LUGRE_KERNEL,
    lugre_force_array,
    lugre_inverse,
    z_relax,
)
from semiactive.models.dampers import ModifiedLuGre

rng = np.random.default_rng(20240611)
DAMPER = ModifiedLuGre(1.3e5, 2.1e5, 180.0, 850.0, 420.0, 1400.0, v_max=5.0)
# states (z, x', v): every sign combination and zero, then random ones inside |z| <= 1/a0
_EDGE = [(z, xd, v) for z in (-5e-4, 0.0, 7e-4) for xd in (-0.4, 0.0, 0.25) for v in (0.0, 3.0)]
_RAND = [(float(rng.uniform(-1, 1) / DAMPER.a0), float(rng.normal(0, 0.3)),
          float(rng.uniform(0, 5))) for _ in range(20)]  # fmt: skip
STATES = np.array(_EDGE + _RAND)


def paper_force(d, z, xd, v):
    """(2) as printed: sa z + s0 z v + s1 z' + s2 x' + sb x' v, z' = x' - a0 |x'| z (3)."""
    zdot = xd - d.a0 * abs(xd) * z
    return (
        d.sigma_a * z + d.sigma_0 * z * v + d.sigma_1 * zdot + d.sigma_2 * xd + d.sigma_b * xd * v
    )


def _python_model(z, xd, v):
    return DAMPER.force(z, xd, v)


def _kernel(z, xd, v):
    s = np.array([z, np.nan, np.nan, 1.0])
    return LUGRE_KERNEL.force(DAMPER.kernel_params(), s, 0, 0.0, xd, v)


def _array_kernel(z, xd, v):
    return lugre_force_array(z, xd, v, DAMPER.as_array())


def _batch(z, xd, v):
    from semiactive.sim.batch import _acc

    # wheel at rest (u1 = 0, x1 = x2 = d = 0): the body row is -f / m2 with m2 = 1
    d = DAMPER
    kz, cv, s1a0 = d.sigma_a + d.sigma_0 * v, d.sigma_2 + d.sigma_b * v, d.sigma_1 * d.a0
    return _acc(kz, d.sigma_1, s1a0, cv, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, xd, z, 0.0)[2]


def _theta_form(z, xd, v):
    (th1, th2), (r1, r2) = DAMPER.theta(), DAMPER.regressors(z, xd, v)
    return float(r1 @ th1 + r2 @ th2)


def _casadi(z, xd, v):
    ca = pytest.importorskip("casadi")
    sz, sx, sa, sv = (ca.SX.sym(n) for n in ("z", "xd", "axd", "v"))
    f = ca.Function("f", [sz, sx, sa, sv], [lugre_force(DAMPER, sz, sx, sa, sv)])
    return float(f(z, xd, abs(xd), v))


def _coefficients(z, xd, v):
    return lugre_force(LuGreCoefficients(*DAMPER.as_array().tolist()), z, xd, abs(xd), v)


@pytest.mark.parametrize("form", [_python_model, _kernel, _array_kernel, _batch,
                                  _theta_form, _casadi, _coefficients])  # fmt: skip
def test_every_form_of_the_force_is_equation_2(form):
    for z, xd, v in STATES:
        want = paper_force(DAMPER, z, xd, v)
        got = form(z, xd, v)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-9), (form.__name__, z, xd, v)


def test_the_inverse_model_inverts_equation_2():
    p = DAMPER.as_array()
    for z, xd, v in STATES:
        den = DAMPER.sigma_0 * z + DAMPER.sigma_b * xd
        if abs(den) < 1.0:  # there the voltage barely acts: the clip decides (tested elsewhere)
            continue
        fc = paper_force(DAMPER, z, xd, v)
        assert lugre_inverse(fc, z, xd, p, DAMPER.v_max, 1e-12) == pytest.approx(v, abs=1e-9)
        # a wish beyond what 0 .. v_max can give is clipped to the nearer end
        high = paper_force(DAMPER, z, xd, 2 * DAMPER.v_max)
        low = paper_force(DAMPER, z, xd, -1.0)
        assert lugre_inverse(high, z, xd, p, DAMPER.v_max, 1e-12) == DAMPER.v_max
        assert lugre_inverse(low, z, xd, p, DAMPER.v_max, 1e-12) == 0.0
        assert DAMPER.inverse(fc, z, xd) == pytest.approx(v, abs=1e-9)


@pytest.mark.parametrize("xd", [-0.4, -1e-3, 0.0, 2e-3, 0.25])
@pytest.mark.parametrize("z0", [-7e-4, 0.0, 5e-4])
def test_the_z_step_solves_equation_3(xd, z0):
    from scipy.integrate import solve_ivp

    a0, h = DAMPER.a0, 2e-3
    sol = solve_ivp(lambda t, z: xd - a0 * abs(xd) * z, (0.0, h), [z0], rtol=1e-12, atol=1e-16)
    got = z_relax(z0, xd, a0, math.exp(-a0 * abs(xd) * h))
    assert got == pytest.approx(sol.y[0, -1], rel=1e-9, abs=1e-15)
    # the rig response and the engine's kernel update take the same step
    s = np.array([z0, np.nan, np.nan, 1.0])
    LUGRE_KERNEL.update(DAMPER.kernel_params(), s, 0, 0.0, xd, 0.0, h)
    assert s[0] == pytest.approx(got, rel=1e-14, abs=1e-20)  # numba's exp: within an ulp
    _, z = DAMPER.response(np.array([xd, xd]), 0.0, h, z0)
    assert z[1] == pytest.approx(got, rel=1e-14, abs=1e-20)


def test_the_identification_regressors_are_equation_2():
    from semiactive.ident.identification import _regressors
    from semiactive.ident.rigdata import RigTest

    n, dt = 400, 1e-3
    t = np.arange(n) * dt
    xd = 0.2 * np.sin(2 * np.pi * 3 * t)
    xd[::37] = 0.0  # x' = 0 exactly at some samples
    v = rng.uniform(0, 5, n)
    test = RigTest("probe", t, np.cumsum(xd) * dt, xd, np.zeros(n), v)
    cols = _regressors(test, DAMPER.a0)
    _, z = DAMPER.response(xd, v, dt)  # the internal state the regressors use
    assert np.any(z > 0) and np.any(z < 0)
    want = [paper_force(DAMPER, *s) for s in zip(z, xd, v, strict=True)]
    np.testing.assert_allclose(cols @ DAMPER.as_array()[:5], want, rtol=1e-12, atol=1e-9)
