"""Many quarter-car runs in one compiled call: J1-J6 per window, no time series.

The batch engine integrates the quarter car (1) with the modified LuGre damper (2)-(3) for
thousands of parameter sets at once, with the two-state controllers: a constant voltage (0 V
is ``passive``), the two-state skyhook (``skyhook-onoff``: its ``v_on`` when ``x2' (x2' -
x1') > 0``, else 0), ADD and SH-ADD (:data:`CONSTANT` .. :data:`SH_ADD`). Its scheme is the
engine's (:mod:`semiactive.sim.engine`): half a step of the
damper state ``z`` (exact, (3) with ``x'`` frozen), RK4 of (1) with ``z`` frozen, half a step of
``z``; its indices are the engine's (:mod:`semiactive.analysis.metrics`, trapezoid norms,
accumulated
from every step). It equals :func:`semiactive.simulate` run by run to about 1e-14
(``tests/test_batch.py``); any other controller or vehicle goes through
:func:`semiactive.simulate` itself (see :mod:`semiactive.studies.sweep`).

Speed comes from running :data:`LANES` runs side by side in one loop: every per-run quantity is
a row of ``LANES`` numbers in one work vector (layout :data:`LANE_ROWS`), so LLVM turns the loop
over the lanes into SIMD instructions, and the blocks of ``LANES`` runs are spread over the
cores with ``prange``. ``exp`` has no SIMD form in numba, so the ``z`` half step uses its Taylor
polynomial of degree 15 wherever every lane's exponent is at most :data:`EXP_POLY_MAX` (error
below 1e-18) and ``math.exp`` otherwise.

A run that leaves its bounds (a non-finite state, checked at every step; a velocity beyond 50
m/s, a stroke or tyre deflection beyond 1 m, checked every
:data:`~semiactive.sim.loop.CHECK_EVERY` steps; like the engine) gets its
:class:`~semiactive.core.errors.Outcome`, classified and described as the engine does
(:mod:`semiactive.sim.failures`), and the time; its indices are NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, TypedDict

import numpy as np
from numba import njit, prange

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.core.errors import Outcome
from semiactive.core.jit import FASTMATH, njit_cached, stack_like
from semiactive.core.layout import Layout
from semiactive.models.vehicles import GRAVITY, LINEAR_VELOCITY_BOUND, QuarterCar
from semiactive.sim.failures import (
    ST_INDEX,
    ST_OUTCOME,
    ST_STEP,
    ST_VALUE,
    STATUS,
    classify_state,
    describe_failure,
)
from semiactive.sim.loop import CHECK_EVERY

__all__ = [
    "RUN",
    "ADD",
    "CONSTANT",
    "SH_ADD",
    "SKYHOOK_ONOFF",
    "LANES",
    "BatchResult",
    "run_batch",
    "run_batch_kernel",
    "run_batch_serial",
    "run_row",
    "warm_up",
    "window_boundaries",
]

RUN = Layout(m1=1, m2=1, c=1, k1=1, k2=1, sigma_a=1, sigma_0=1, sigma_1=1, sigma_2=1,
             sigma_b=1, a0=1, v_max=1, controller=1, voltage=1, alpha=1)  # fmt: skip
"""One run's packed parameters: the car [kg, N s/m, N/m], the damper (2)-(3) (SI, as
:class:`~semiactive.models.dampers.ModifiedLuGre`), the controller's code, its voltage [V] and
(SH-ADD) its switching frequency ``alpha`` [rad/s]."""
_DAMPER_FIELDS = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0", "v_max")
CONSTANT, SKYHOOK_ONOFF, ADD, SH_ADD = 0.0, 1.0, 2.0, 3.0
"""Controller codes of :data:`RUN`: constant ``voltage`` (0 V = passive); two-state skyhook
(``voltage`` when ``x2' x' > 0``, else 0); ADD (``voltage`` when ``x2'' x' > 0``); SH-ADD (the
skyhook rule where ``x2''^2 <= alpha^2 x2'^2``, else ADD's); ``x' = x2' - x1'``, ``x2''`` the
accelerometer's reading at the decision, with the voltage then at the damper (as the engine's
measurements, :mod:`semiactive.control.laws`). The voltage is clipped to [0, ``v_max``]."""
LANES = 32
"""Runs integrated side by side in one block (the SIMD loop's length; 16 is 20 % slower)."""
EXP_POLY_MAX = 0.5
"""Largest exponent ``a0 |x'| dt / 2`` of the ``z`` half step evaluated by the polynomial
(about 2.5 m/s of stroke velocity at dt = 1e-4 s with the identified ``a0``)."""

LANE_ROWS = Layout(sa=1, s0=1, s1=1, s2=1, sb=1, c=1, k1=1, k2=1, vc=1, code=1, alpha2=1,
                   s1a0=1, za=1, im1=1, im2=1, a0h=1, iw=1, x1=1, x2=1, u1=1, u2=1, z=1, v=1,
                   arg=1, dec=1, status=1, step=1, where=1, value=1, e=6, ch=6)  # fmt: skip
"""Rows of a block's work vector, each :data:`LANES` long: the run's constants (the controller's
code, ``alpha2 = alpha^2``, ``s1a0 =
sigma_1 a0``, ``za = 1/a0``, ``im = 1/m``, ``a0h = a0 dt/2``, ``iw = 1/weight``), its state
``x1, x2, x1', x2', z``, this step's voltage, the ``z`` decay's exponent and value, the run's
:data:`~semiactive.sim.failures.STATUS` (outcome, step, index, value), the six per-run index
channels summed over the current segment (``e``) and their values at this step (``ch``): x2^2,
stroke^2, x1^2, x2''^2, v^2, max |f|/weight."""
_NW = LANE_ROWS.size * LANES
_R = {k: LANE_ROWS.offset(k) * LANES for k in LANE_ROWS.sizes}
_SA, _S0, _S1, _S2, _SB, _C, _K1, _K2 = (_R[k] for k in ("sa", "s0", "s1", "s2", "sb", "c",
                                                          "k1", "k2"))  # fmt: skip
_VC, _CODE, _AL2, _S1A0, _ZA, _IM1, _IM2, _A0H, _IW = (
    _R[k] for k in ("vc", "code", "alpha2", "s1a0", "za", "im1", "im2", "a0h", "iw")
)
_X1, _X2, _U1, _U2, _Z, _V, _ARG, _DEC = (_R[k] for k in ("x1", "x2", "u1", "u2", "z", "v",
                                                          "arg", "dec"))  # fmt: skip
_ST, _STK, _SIX, _SVAL = _R["status"], _R["step"], _R["where"], _R["value"]
_E, _CH = _R["e"], _R["ch"]
_E0, _E1, _E2, _E3, _E4, _E5 = (_E + i * LANES for i in range(6))
_C0, _C1, _C2, _C3, _C4, _C5 = (_CH + i * LANES for i in range(6))
_NC = 8
"""Index channels per segment: d^2, the six per-run ones (``e``), the step count; the per-run
channel ``c`` is segment channel ``_CHANNEL[c]``."""
_CHANNEL = (1, 2, 3, 4, 5, 7)
_CNT = 6

_P_M1, _P_M2, _P_C, _P_K1, _P_K2 = (RUN.offset(k) for k in ("m1", "m2", "c", "k1", "k2"))
_P_SA, _P_S0, _P_S1, _P_S2, _P_SB, _P_A0 = (
    RUN.offset(k) for k in ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")
)
_P_VMAX, _P_CTRL, _P_VOLT = RUN.offset("v_max"), RUN.offset("controller"), RUN.offset("voltage")
_P_ALPHA = RUN.offset("alpha")


class _Options(TypedDict):
    """The numba options of every kernel here (typed, so that ``**_KW`` matches ``njit``)."""

    fastmath: set[str]
    error_model: Literal["numpy"]


_KW: _Options = {"fastmath": FASTMATH, "error_model": "numpy"}


@njit(inline="always", **_KW)
def _exp_neg(x):
    """``exp(-x)`` for ``0 <= x <=`` :data:`EXP_POLY_MAX`: Taylor to degree 15 by Horner
    (truncation below 0.5^16/16! = 7e-19), written out so that the lane loop vectorises."""
    y = -x
    p = 1.0 + y * (1.0 / 15.0)
    p = 1.0 + y * (1.0 / 14.0) * p
    p = 1.0 + y * (1.0 / 13.0) * p
    p = 1.0 + y * (1.0 / 12.0) * p
    p = 1.0 + y * (1.0 / 11.0) * p
    p = 1.0 + y * (1.0 / 10.0) * p
    p = 1.0 + y * (1.0 / 9.0) * p
    p = 1.0 + y * (1.0 / 8.0) * p
    p = 1.0 + y * (1.0 / 7.0) * p
    p = 1.0 + y * (1.0 / 6.0) * p
    p = 1.0 + y * (1.0 / 5.0) * p
    p = 1.0 + y * (1.0 / 4.0) * p
    p = 1.0 + y * (1.0 / 3.0) * p
    p = 1.0 + y * (1.0 / 2.0) * p
    return 1.0 + y * p


@njit(inline="always", **_KW)
def _decay(w):
    """``dec = exp(-arg)`` for every lane: the polynomial if every ``arg`` allows it."""
    mx = 0.0
    for j in range(LANES):
        mx = max(mx, w[_ARG + j])
    if mx <= EXP_POLY_MAX:
        for j in range(LANES):
            w[_DEC + j] = _exp_neg(w[_ARG + j])
    else:
        for j in range(LANES):
            w[_DEC + j] = math.exp(-w[_ARG + j])


@njit(inline="always", **_KW)
def _acc(kz, s1, s1a0, cv, c, k1, k2, im1, im2, x1, x2, u1, u2, z, d):
    """Accelerations of (1) and the force (2) with ``z`` frozen: ``kz = sigma_a + sigma_0 v``,
    ``cv = sigma_2 + sigma_b v``, ``s1a0 = sigma_1 a0``, ``im = 1/m``.

    The force is a second copy of :func:`~semiactive.models.damper_formulas.lugre_force`, with
    the voltage's coefficients computed once per step: calling the one source here makes the
    SIMD lanes round differently from one another (``tests/test_batch.py`` holds them equal bit
    for bit); ``tests/test_formulas.py`` holds this copy equal to the paper's (2)."""
    xd = u2 - u1
    f = kz * z + s1 * xd - s1a0 * abs(xd) * z + cv * xd
    fs = c * (u1 - u2) + k2 * (x1 - x2)
    return (-k1 * (x1 - d) - fs + f) * im1, (fs - f) * im2, f


@njit(inline="always", **_KW)
def _z_half_step(w, j, u1, u2, z):
    """(3) over half a step with ``x'`` frozen, exactly: ``z -> zs + (z - zs) exp(-a0 |x'|
    dt/2)``, ``zs = sign(x') / a0`` (``z`` unchanged when ``x' = 0``)."""
    xd = u2 - u1
    za = w[_ZA + j]
    zs = za if xd > 0.0 else (-za if xd < 0.0 else 0.0)
    dec = w[_DEC + j] if xd != 0.0 else 1.0
    return zs + (z - zs) * dec


@njit_cached(**_KW)
def _load(p, w, hh):
    """The block's constants from its :data:`RUN` rows ``p`` (fewer than LANES rows: the rest
    are copies of the last)."""
    for j in range(LANES):
        r = p[min(j, p.shape[0] - 1)]
        a0 = r[_P_A0]
        w[_SA + j], w[_S0 + j], w[_S1 + j] = r[_P_SA], r[_P_S0], r[_P_S1]
        w[_S2 + j], w[_SB + j] = r[_P_S2], r[_P_SB]
        w[_C + j], w[_K1 + j], w[_K2 + j] = r[_P_C], r[_P_K1], r[_P_K2]
        w[_VC + j] = min(max(r[_P_VOLT], 0.0), r[_P_VMAX])
        w[_CODE + j], w[_AL2 + j] = r[_P_CTRL], r[_P_ALPHA] * r[_P_ALPHA]
        w[_S1A0 + j], w[_ZA + j] = r[_P_S1] * a0, 1.0 / a0
        w[_IM1 + j], w[_IM2 + j] = 1.0 / r[_P_M1], 1.0 / r[_P_M2]
        w[_A0H + j], w[_IW + j] = a0 * hh, 1.0 / ((r[_P_M1] + r[_P_M2]) * GRAVITY)


@njit(inline="always", **_KW)
def _finite(w):
    """Whether every lane not yet failed has a finite state (one comparison an element)."""
    ok = True
    for j in range(LANES):
        ok &= (w[_ST + j] != Outcome.SUCCESS.value) | (
            (abs(w[_X1 + j]) < np.inf) & (abs(w[_X2 + j]) < np.inf)
            & (abs(w[_U1 + j]) < np.inf) & (abs(w[_U2 + j]) < np.inf))  # fmt: skip
    return ok


@njit_cached(**_KW)
def _check(w, d, k, bounds):
    """The engine's state checks for every lane not yet failed, classified as the engine does
    (:func:`~semiactive.sim.failures.classify_state`): the bounds if ``bounds`` (every
    :data:`~semiactive.sim.loop.CHECK_EVERY` steps), else only a non-finite state."""
    q, u = stack_like((0.0, 0.0)), stack_like((0.0, 0.0))
    stroke, tyre = stack_like((0.0,)), stack_like((0.0,))
    vel_max = stack_like((0.0, 0.0))
    vel_max[0], vel_max[1] = LINEAR_VELOCITY_BOUND, LINEAR_VELOCITY_BOUND
    for j in range(LANES):
        if w[_ST + j] != Outcome.SUCCESS.value:
            continue
        q[0], q[1], u[0], u[1] = w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j]
        if not bounds and (np.isfinite(q[0]) and np.isfinite(q[1]) and np.isfinite(u[0])
                           and np.isfinite(u[1])):  # fmt: skip
            continue
        stroke[0], tyre[0] = q[1] - q[0], q[0] - d
        code, where, value = classify_state(q, u, stroke, tyre, vel_max)
        if code != Outcome.SUCCESS.value:
            w[_ST + j], w[_STK + j], w[_SIX + j], w[_SVAL + j] = code, k, where, value


@njit_cached(**_KW)
def _close(seg, cur, ed, cnt, w):
    """Store the current segment's sums."""
    for j in range(LANES):
        seg[cur, 0, j] = ed
        seg[cur, _CNT, j] = cnt
        for c in range(6):
            seg[cur, _CHANNEL[c], j] = w[_E + c * LANES + j]


@njit_cached(**_KW)
def _block(p, road, dt, n, n_ctrl, n_delay, bnd, wi, out, status):
    """Up to :data:`LANES` runs (rows ``p``) of ``n`` steps on ``road`` (samples at half steps).

    The controller decides at the steps divisible by ``n_ctrl``; its command reaches the damper
    ``n_delay`` steps later and is held until the next one (0 V before the first), as in the
    engine (:func:`semiactive.sim.loop.run_chunk`).

    ``bnd`` = the sorted window-boundary steps, ``wi[w] = (i0, i1)`` window ``w``'s first and
    last boundary; ``out[j, w] = J1..J6``; ``status[j]`` = run ``j``'s
    :data:`~semiactive.sim.failures.STATUS`. Per step the index
    channels are summed into the segment between two boundaries and kept at each boundary
    step: a window's sums are its segments' plus its last step's, and its trapezoid norms
    subtract half of its two end steps (as the engine's ``_window_indices``).
    """
    nb = bnd.shape[0]
    seg = np.zeros((nb, _NC, LANES))
    pt = np.zeros((nb, _NC, LANES))
    w = np.zeros(_NW)
    h, hh = dt, 0.5 * dt
    _load(p, w, hh)
    accel = False  # whether a lane's law reads the accelerometer (ADD, SH-ADD)
    for j in range(LANES):
        accel |= w[_CODE + j] >= ADD
    ring = np.zeros((n_delay // n_ctrl + 1, LANES))  # the commands on their way
    n_ring = ring.shape[0]
    next_dec, next_arr, row_out, row_in = 0, n_delay, 0, 0
    ib, cur = 0, -1
    ed, cnt = 0.0, 0.0  # the road's channels are the same in every lane
    for k in range(n + 1):
        d = road[2 * k]
        boundary = ib < nb and k == bnd[ib]
        if boundary:
            if cur >= 0:
                _close(seg, cur, ed, cnt, w)
            ed, cnt = 0.0, 0.0
            for i in range(6 * LANES):
                w[_E + i] = 0.0
        if k == next_dec:  # the controller: at once, or into the ring
            next_dec += n_ctrl
            for j in range(LANES):
                x1, x2, u1, u2, z = w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j], w[_Z + j]
                code, xd = w[_CODE + j], u2 - u1
                a2 = 0.0
                if accel:  # the accelerometer: x2'' with the voltage at the damper now
                    v0 = w[_V + j]
                    kz, cv = w[_SA + j] + w[_S0 + j] * v0, w[_S2 + j] + w[_SB + j] * v0
                    _, a2, _ = _acc(kz, w[_S1 + j], w[_S1A0 + j], cv, w[_C + j], w[_K1 + j],
                                    w[_K2 + j], w[_IM1 + j], w[_IM2 + j], x1, x2, u1, u2, z,
                                    d)  # fmt: skip
                sky = u2 * xd > 0.0
                on_add = a2 * xd > 0.0
                if code == SH_ADD:
                    on = on_add if a2 * a2 - w[_AL2 + j] * u2 * u2 > 0.0 else sky
                elif code == ADD:
                    on = on_add
                else:
                    on = sky | (code == CONSTANT)
                v = w[_VC + j] if on else 0.0
                if n_delay == 0:
                    w[_V + j] = v
                else:
                    ring[row_out, j] = v
            row_out = 0 if row_out + 1 == n_ring else row_out + 1
        if n_delay > 0 and k == next_arr:  # a command arriving at the damper
            next_arr += n_ctrl
            for j in range(LANES):
                w[_V + j] = ring[row_in, j]
            row_in = 0 if row_in + 1 == n_ring else row_in + 1
        for j in range(LANES):  # the outputs of (1)-(2), the index channels
            x1, x2, u1, u2, z = w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j], w[_Z + j]
            v = w[_V + j]
            kz, cv = w[_SA + j] + w[_S0 + j] * v, w[_S2 + j] + w[_SB + j] * v
            _, a2, f = _acc(kz, w[_S1 + j], w[_S1A0 + j], cv, w[_C + j], w[_K1 + j],
                            w[_K2 + j], w[_IM1 + j], w[_IM2 + j], x1, x2, u1, u2, z, d)  # fmt: skip
            s = x2 - x1
            c0, c1, c2, c3, c4 = x2 * x2, s * s, x1 * x1, a2 * a2, v * v
            c5 = abs(f) * w[_IW + j]
            w[_E0 + j] += c0
            w[_E1 + j] += c1
            w[_E2 + j] += c2
            w[_E3 + j] += c3
            w[_E4 + j] += c4
            w[_E5 + j] = max(w[_E5 + j], c5)
            w[_C0 + j], w[_C1 + j], w[_C2 + j] = c0, c1, c2
            w[_C3 + j], w[_C4 + j], w[_C5 + j] = c3, c4, c5
            w[_ARG + j] = w[_A0H + j] * abs(u2 - u1)
        ed += d * d
        cnt += 1.0
        if boundary:
            for j in range(LANES):
                pt[ib, 0, j], pt[ib, _CNT, j] = d * d, 1.0
                for c in range(6):
                    pt[ib, _CHANNEL[c], j] = w[_CH + c * LANES + j]
            cur = ib
            ib += 1
        bounds = k % CHECK_EVERY == 0  # the bounds as the engine: NaN at every step
        if bounds or not _finite(w):
            _check(w, d, k, bounds)
        if k == n:
            if cur >= 0:
                _close(seg, cur, ed, cnt, w)
            break
        # 1. half step of z (exact); 2. RK4 of (1) with z frozen; 3. half step of z
        _decay(w)
        dm, de = road[2 * k + 1], road[2 * k + 2]
        for j in range(LANES):
            x1, x2, u1, u2 = w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j]
            z = _z_half_step(w, j, u1, u2, w[_Z + j])
            v = w[_V + j]
            kz, cv = w[_SA + j] + w[_S0 + j] * v, w[_S2 + j] + w[_SB + j] * v
            s1, s1a0 = w[_S1 + j], w[_S1A0 + j]
            c, k1, k2, im1, im2 = w[_C + j], w[_K1 + j], w[_K2 + j], w[_IM1 + j], w[_IM2 + j]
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
            w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j], w[_Z + j] = x1, x2, u1, u2, z
            w[_ARG + j] = w[_A0H + j] * abs(u2 - u1)
        _decay(w)
        for j in range(LANES):
            w[_Z + j] = _z_half_step(w, j, w[_U1 + j], w[_U2 + j], w[_Z + j])
    tot = np.zeros(_NC)
    for j in range(p.shape[0]):
        status[j, ST_OUTCOME], status[j, ST_STEP] = w[_ST + j], w[_STK + j]
        status[j, ST_INDEX], status[j, ST_VALUE] = w[_SIX + j], w[_SVAL + j]
        for iw in range(wi.shape[0]):
            i0, i1 = wi[iw, 0], wi[iw, 1]
            for c in range(_NC):
                tot[c] = pt[i1, c, j]
            for sgi in range(i0, i1):
                for c in range(_NC - 1):
                    tot[c] += seg[sgi, c, j]
                tot[_NC - 1] = max(tot[_NC - 1], seg[sgi, _NC - 1, j])
            for c in range(4):  # trapezoid: the two end steps count half
                tot[c] -= 0.5 * (pt[i0, c, j] + pt[i1, c, j])
            nd = math.sqrt(tot[0] * dt)
            out[j, iw, 0] = math.sqrt(tot[1] * dt) / nd
            out[j, iw, 1] = math.sqrt(tot[2] * dt) / nd
            out[j, iw, 2] = math.sqrt(tot[3] * dt) / nd
            out[j, iw, 3] = math.sqrt(tot[4] / tot[_CNT])
            out[j, iw, 4] = tot[_NC - 1]
            out[j, iw, 5] = math.sqrt(tot[5] / tot[_CNT])


@njit_cached(parallel=True)
def run_batch_kernel(params, road, dt, n, n_ctrl, n_delay, bnd, wi, out, status):
    """Every run of ``params`` (one :data:`RUN` row each) on one road, in blocks of
    :data:`LANES` spread over the cores: ``out[i, w] = J1..J6`` of run ``i`` in window ``w``,
    ``status[i]`` its :data:`~semiactive.sim.failures.STATUS` (see :func:`_block`)."""
    nblk = (params.shape[0] + LANES - 1) // LANES
    for b in prange(nblk):
        lo, hi = b * LANES, min((b + 1) * LANES, params.shape[0])
        _block(params[lo:hi], road, dt, n, n_ctrl, n_delay, bnd, wi, out[lo:hi], status[lo:hi])


@njit_cached(nogil=True)
def run_batch_serial(params, road, dt, n, n_ctrl, n_delay, bnd, wi, out, status):
    """:func:`run_batch_kernel` on one core, without the GIL (for threads that run batches
    side by side, e.g. a Dask worker's)."""
    for b in range((params.shape[0] + LANES - 1) // LANES):
        lo, hi = b * LANES, min((b + 1) * LANES, params.shape[0])
        _block(params[lo:hi], road, dt, n, n_ctrl, n_delay, bnd, wi, out[lo:hi], status[lo:hi])


def run_row(car, damper, controller: float, voltage: float, alpha: float = 0.0) -> np.ndarray:
    """One :data:`RUN` row: a :class:`~semiactive.models.vehicles.QuarterCar`, a
    :class:`~semiactive.models.dampers.ModifiedLuGre` (without coil lag), the controller's code
    (:data:`CONSTANT`, :data:`SKYHOOK_ONOFF`, :data:`ADD`, :data:`SH_ADD`), its voltage [V] and
    SH-ADD's ``alpha`` [rad/s]."""
    return RUN.pack(**car.to_dict(), **{k: getattr(damper, k) for k in _DAMPER_FIELDS},
                    controller=controller, voltage=voltage, alpha=alpha)  # fmt: skip


def warm_up() -> None:
    """Compile (or load from numba's cache) both batch kernels once."""
    for parallel in (False, True):
        run_batch(np.ones((1, RUN.size)), np.zeros(5), 1e-4, {"all": (0, 2)}, parallel=parallel)


def window_boundaries(windows) -> tuple[np.ndarray, np.ndarray]:
    """``(bnd, wi)`` of :func:`run_batch_kernel` for windows given as step ranges ``[(k0, k1),
    ...]`` (both ends included)."""
    bnd = np.array(sorted({int(k) for w in windows for k in w}), dtype=np.int64)
    index = {int(k): i for i, k in enumerate(bnd)}
    wi = np.array([[index[int(a)], index[int(b)]] for a, b in windows], dtype=np.int64)
    return bnd, wi


@dataclass
class BatchResult:
    """What :func:`run_batch` returns.

    Attributes
    ----------
    indices : ndarray, shape (runs, windows, 6)
        J1-J6 (:data:`~semiactive.analysis.metrics.INDEX_NAMES`) of every run in every window; NaN
        for a
        run that failed.
    outcome : ndarray of int, shape (runs,)
        :class:`~semiactive.core.errors.Outcome` code of every run (0: success).
    t_fail : ndarray, shape (runs,)
        When a failed run was stopped [s] (NaN for a success).
    windows : tuple of str
    status : ndarray, shape (runs, STATUS.size)
        Every run's :data:`~semiactive.sim.failures.STATUS` (outcome, step, index, value).
    dt : float
        The step [s].
    """

    indices: np.ndarray
    outcome: np.ndarray
    t_fail: np.ndarray
    windows: tuple[str, ...]
    status: np.ndarray
    dt: float

    def reason(self, i: int) -> str:
        """One line on how run ``i`` ended ("" for a success): the engine's message
        (:func:`~semiactive.sim.failures.describe_failure`)."""
        if self.outcome[i] == Outcome.SUCCESS:
            return ""
        return describe_failure(QuarterCar(), self.status[i], self.dt)[2]


def run_batch(params: np.ndarray, road_samples: np.ndarray, dt: float,
              windows: dict[str, tuple[int, int]], parallel: bool = True,
              road_of_run: np.ndarray | None = None, n_ctrl: int = 1,
              n_delay: int = 0) -> BatchResult:  # fmt: skip
    """Run every row of ``params`` (:data:`RUN`) from rest on one road, or each on one of
    several roads.

    Parameters
    ----------
    params : ndarray, shape (runs, RUN.size)
    road_samples : ndarray, shape (2 n + 1,) or (roads, 2 n + 1)
        The road [m] at every half step, ``t = i dt / 2`` for ``i = 0 .. 2 n`` (``n`` steps);
        several roads: one per row.
    dt : float
        Step [s]; its stability for each run is the caller's to check
        (:func:`semiactive.sim.engine.step_is_stable`).
    windows : dict of name -> (k0, k1)
        Index windows as step ranges, both ends included (``0 <= k0 < k1 <= n``).
    parallel : bool
        Spread the blocks over numba's threads (else one core, without the GIL).
    road_of_run : ndarray of int, optional
        With several roads: the row of ``road_samples`` each run drives (the runs of one road
        go through the kernel together).
    n_ctrl, n_delay : int
        The control period and the command's delay in steps (:func:`semiactive.sim.timegrid.
        control_steps`; default: every step, at once).

    Returns
    -------
    BatchResult
    """
    params = np.ascontiguousarray(params, dtype=float)
    if params.ndim != 2 or params.shape[1] != RUN.size:
        raise ValueError(f"params must have shape (runs, {RUN.size}), got {params.shape}")
    roads = np.atleast_2d(np.asarray(road_samples, dtype=float))
    if np.ndim(road_samples) == 1:
        road_of_run = np.zeros(params.shape[0], dtype=np.int64)
    if road_of_run is None or np.shape(road_of_run) != (params.shape[0],):
        raise ValueError("several roads need road_of_run, one road index per run")
    road_of_run = np.asarray(road_of_run, dtype=np.int64)
    if params.shape[0] and not 0 <= road_of_run.min() <= road_of_run.max() < roads.shape[0]:
        raise ValueError(f"road_of_run must index the {roads.shape[0]} roads")
    n = (roads.shape[1] - 1) // 2
    spans = list(windows.values())
    if not spans or any(not 0 <= a < b <= n for a, b in spans):
        raise ValueError(f"windows must be step ranges 0 <= k0 < k1 <= {n}, got {windows}")
    bnd, wi = window_boundaries(spans)
    if isinstance(n_ctrl, bool) or not isinstance(n_ctrl, int | np.integer) or n_ctrl < 1 \
            or isinstance(n_delay, bool) or not isinstance(n_delay, int | np.integer) \
            or n_delay < 0:  # fmt: skip
        raise ValueError(f"n_ctrl must be an int >= 1 and n_delay an int >= 0, got {n_ctrl!r} "
                         f"and {n_delay!r}")  # fmt: skip
    out = np.zeros((params.shape[0], len(spans), len(INDEX_NAMES)))
    status = np.zeros((params.shape[0], STATUS.size))
    kernel = run_batch_kernel if parallel else run_batch_serial
    for r in np.unique(road_of_run):
        sel = np.flatnonzero(road_of_run == r)
        o, st = np.zeros((sel.size, *out.shape[1:])), np.zeros((sel.size, STATUS.size))
        kernel(np.ascontiguousarray(params[sel]), np.ascontiguousarray(roads[r]), dt, n,
               int(n_ctrl), int(n_delay), bnd, wi, o, st)  # fmt: skip
        out[sel], status[sel] = o, st
    outcome = status[:, ST_OUTCOME].astype(int)
    failed = outcome != Outcome.SUCCESS
    out[failed] = np.nan
    t_fail = np.where(failed, status[:, ST_STEP] * dt, np.nan)
    return BatchResult(out, outcome, t_fail, tuple(windows), status, dt)
