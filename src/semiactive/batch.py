"""Many quarter-car runs in one compiled call (issue 12, first part: the batch kernel).

WORK IN PROGRESS (branch issue-12): a specialised kernel for the quarter car with the modified
LuGre damper (2)-(3) and the two simplest controllers (constant voltage, two-state skyhook),
the engine's split scheme written out for two coordinates, J1-J6 accumulated per window, no
time series; ``prange`` over the runs. Checked against :func:`semiactive.simulate` in
``tests/test_batch.py``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .layout import Layout
from .vehicles import GRAVITY

__all__ = ["RUN", "CONSTANT", "SKYHOOK_ONOFF", "run_batch_kernel", "window_boundaries"]

RUN = Layout(m1=1, m2=1, c=1, k1=1, k2=1, sigma_a=1, sigma_0=1, sigma_1=1, sigma_2=1,
             sigma_b=1, a0=1, v_max=1, controller=1, voltage=1)  # fmt: skip
"""One run's packed parameters: the car, the damper, the controller's code and voltage [V]."""
CONSTANT, SKYHOOK_ONOFF = 0.0, 1.0
"""Controller codes of :data:`RUN`: constant ``voltage`` (0 V = passive); two-state skyhook
(``v_max`` when ``x2' (x2' - x1') > 0``)."""

_M1, _M2, _C, _K1, _K2 = (RUN.offset(k) for k in ("m1", "m2", "c", "k1", "k2"))
_SA, _S0, _S1, _S2, _SB, _A0 = (RUN.offset(k) for k in ("sigma_a", "sigma_0", "sigma_1",
                                                        "sigma_2", "sigma_b", "a0"))  # fmt: skip
_VMAX, _CTRL, _VOLT = RUN.offset("v_max"), RUN.offset("controller"), RUN.offset("voltage")


@njit(inline="always", fastmath=True)
def _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, x1, x2, u1, u2, z, d):
    """Accelerations of (1) and the force (2) with ``z`` frozen, from the run's constants:
    ``kz = sigma_a + sigma_0 v``, ``cv = sigma_2 + sigma_b v``, ``s1a0 = sigma_1 a0``,
    ``im = 1/m``."""
    xd = u2 - u1
    f = kz * z + s1 * xd - s1a0 * abs(xd) * z + cv * xd
    fs = c * (u1 - u2) + k2 * (x1 - x2)
    return (-k1 * (x1 - d) - fs + f) * im1, (fs - f) * im2, f


@njit(fastmath=True)
def _one_run(p, road, dt, n, bnd, wi, out):
    """One run of ``n`` steps on ``road`` (samples at half steps). ``bnd`` = the sorted
    window-boundary steps, ``wi[w] = (i0, i1)`` window ``w``'s first and last boundary (steps
    ``bnd[i0] .. bnd[i1]``, both included); ``out[w] = J1..J6``.

    Per step the index channels (d^2, x2^2, stroke^2, x1^2, x2''^2, v^2, 1, |f|/weight) are
    summed into the segment between two boundaries, and kept at each boundary step: a window's
    sums are its segments' plus its last step's, and its trapezoid norms subtract half of its
    two end steps."""
    nb = bnd.shape[0]
    seg = np.zeros((nb, 8))
    pt = np.zeros((nb, 8))
    x1 = x2 = u1 = u2 = z = 0.0
    h, hh = dt, 0.5 * dt
    a0 = p[_A0]
    sa, s0, s1, s2, sb = p[_SA], p[_S0], p[_S1], p[_S2], p[_SB]
    c, k1, k2 = p[_C], p[_K1], p[_K2]
    im1, im2 = 1.0 / p[_M1], 1.0 / p[_M2]
    s1a0 = s1 * a0
    iw = 1.0 / ((p[_M1] + p[_M2]) * GRAVITY)
    vmax = p[_VMAX]
    v_const = min(max(p[_VOLT], 0.0), vmax)
    skyhook = p[_CTRL] == SKYHOOK_ONOFF
    ib, cur = 0, -1
    e0 = e1 = e2 = e3 = e4 = e5 = e6 = e7 = 0.0  # the current segment's sums (registers)
    xd_c, decay_c = 0.0, 1.0  # the last exp(-a0 |xd| h/2) (fastmath: no NaN sentinel)
    for k in range(n + 1):
        d = road[2 * k]
        if skyhook:
            v = vmax if u2 * (u2 - u1) > 0.0 else 0.0
        else:
            v = v_const
        kz, cv = sa + s0 * v, s2 + sb * v
        a1, a2, f = _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, x1, x2, u1, u2, z, d)
        s = x2 - x1
        c0, c1, c2, c3 = d * d, x2 * x2, s * s, x1 * x1
        c4, c5, c7 = a2 * a2, v * v, abs(f) * iw
        if ib < nb and k == bnd[ib]:  # a boundary: close the segment, keep this step
            if cur >= 0:
                seg[cur, 0], seg[cur, 1], seg[cur, 2], seg[cur, 3] = e0, e1, e2, e3
                seg[cur, 4], seg[cur, 5], seg[cur, 6], seg[cur, 7] = e4, e5, e6, e7
            e0 = e1 = e2 = e3 = e4 = e5 = e6 = e7 = 0.0
            pt[ib, 0], pt[ib, 1], pt[ib, 2], pt[ib, 3] = c0, c1, c2, c3
            pt[ib, 4], pt[ib, 5], pt[ib, 6], pt[ib, 7] = c4, c5, 1.0, c7
            cur = ib
            ib += 1
        e0 += c0
        e1 += c1
        e2 += c2
        e3 += c3
        e4 += c4
        e5 += c5
        e6 += 1.0
        if c7 > e7:
            e7 = c7
        if k == n:
            if cur >= 0:
                seg[cur, 0], seg[cur, 1], seg[cur, 2], seg[cur, 3] = e0, e1, e2, e3
                seg[cur, 4], seg[cur, 5], seg[cur, 6], seg[cur, 7] = e4, e5, e6, e7
            break
        # 1. half step of z (exact); 2. RK4 with z frozen; 3. half step of z
        xd = u2 - u1
        if xd != xd_c:
            xd_c, decay_c = xd, math.exp(-a0 * abs(xd) * hh)
        if xd != 0.0:
            zs = 1.0 / a0 if xd > 0.0 else -1.0 / a0
            z = zs + (z - zs) * decay_c
        dm, de = road[2 * k + 1], road[2 * k + 2]
        k1a, k1b, _ = _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, x1, x2, u1, u2, z, d)
        q1, q2, w1, w2 = x1 + hh * u1, x2 + hh * u2, u1 + hh * k1a, u2 + hh * k1b
        k2a, k2b, _ = _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, q1, q2, w1, w2, z, dm)
        q1, q2, y1, y2 = x1 + hh * w1, x2 + hh * w2, u1 + hh * k2a, u2 + hh * k2b
        k3a, k3b, _ = _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, q1, q2, y1, y2, z, dm)
        q1, q2, r1, r2 = x1 + h * y1, x2 + h * y2, u1 + h * k3a, u2 + h * k3b
        k4a, k4b, _ = _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, q1, q2, r1, r2, z, de)
        x1 += h / 6.0 * (u1 + 2.0 * w1 + 2.0 * y1 + r1)
        x2 += h / 6.0 * (u2 + 2.0 * w2 + 2.0 * y2 + r2)
        u1 += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        u2 += h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
        xd = u2 - u1
        if xd != xd_c:
            xd_c, decay_c = xd, math.exp(-a0 * abs(xd) * hh)
        if xd != 0.0:
            zs = 1.0 / a0 if xd > 0.0 else -1.0 / a0
            z = zs + (z - zs) * decay_c
    tot = np.zeros(8)
    for w in range(wi.shape[0]):
        i0, i1 = wi[w, 0], wi[w, 1]
        for c in range(8):
            tot[c] = pt[i1, c] if c != 7 else pt[i1, 7]
        for sgi in range(i0, i1):
            for c in range(7):
                tot[c] += seg[sgi, c]
            if seg[sgi, 7] > tot[7]:
                tot[7] = seg[sgi, 7]
        for c in range(4):  # trapezoid: the two end steps count half
            tot[c] -= 0.5 * (pt[i0, c] + pt[i1, c])
        nd = math.sqrt(tot[0] * dt)
        out[w, 0] = math.sqrt(tot[1] * dt) / nd if nd > 0.0 else np.nan
        out[w, 1] = math.sqrt(tot[2] * dt) / nd if nd > 0.0 else np.nan
        out[w, 2] = math.sqrt(tot[3] * dt) / nd if nd > 0.0 else np.nan
        out[w, 3] = math.sqrt(tot[4] / tot[6])
        out[w, 4] = tot[7]
        out[w, 5] = math.sqrt(tot[5] / tot[6])


@njit(parallel=True)
def run_batch_kernel(params, road, dt, n, bnd, wi, out):
    """Every run of ``params`` (one :data:`RUN` row each) on one road, in parallel:
    ``out[i, w] = J1..J6`` of run ``i`` in window ``w`` (see :func:`_one_run`)."""
    for i in prange(params.shape[0]):
        _one_run(params[i], road, dt, n, bnd, wi, out[i])


def window_boundaries(windows) -> tuple[np.ndarray, np.ndarray]:
    """``(bnd, wi)`` of :func:`run_batch_kernel` for windows given as step ranges ``[(k0, k1),
    ...]`` (both ends included)."""
    bnd = np.array(sorted({k for w in windows for k in w}), dtype=np.int64)
    index = {int(k): i for i, k in enumerate(bnd)}
    wi = np.array([[index[int(a)], index[int(b)]] for a, b in windows], dtype=np.int64)
    return bnd, wi
