"""Many quarter-car runs in one compiled call: J1-J6 per window, no time series.

The batch engine integrates the quarter car (1) with the modified LuGre damper (2)-(3) for
thousands of parameter sets at once, with every standard law of the registry: a constant
voltage (0 V is ``passive``), the two-state laws (``skyhook-onoff``, ``add``, ``sh-add``), the
force-tracking laws with the inverse model (34) and the observer (17) (``skyhook``,
``groundhook``, ``hybrid``, ``lqr-clipped``) and the clipped H-infinity controller (``hinf``,
its discrete controller's states as rows of lanes); :func:`batch_law` says which controller is
which code (:data:`CONSTANT` .. :data:`FORCE_TRACKING`). The adaptive controllers and the
bound are not here (see :func:`batch_law`). Its scheme is the engine's
(:mod:`semiactive.sim.engine`): half a step of the damper state ``z`` (exact, (3) with ``x'``
frozen), RK4 of (1) with ``z`` frozen, half a step of ``z``; its control loop is the engine's
(a decision every ``n_ctrl`` steps, held, after ``n_delay`` steps); its indices are the
engine's (:mod:`semiactive.analysis.metrics`, trapezoid norms, accumulated from every step). It
equals :func:`semiactive.simulate` run by run to 1e-10 (``tests/test_batch.py``); any other
controller or vehicle goes through :func:`semiactive.simulate` itself (see
:mod:`semiactive.studies.sweep`).

Speed comes from running :data:`LANES` runs side by side in one loop: every per-run quantity is
a row of ``LANES`` numbers in one work vector (layout :data:`LANE_ROWS`), so LLVM turns the loop
over the lanes into SIMD instructions, and the blocks of ``LANES`` runs are spread over the
cores by threads that each call the one compiled kernel, which releases the GIL
(:func:`run_batch_kernel`); the lanes, the ``z`` decay and the indices are
:mod:`semiactive.sim.lanes`'.

A run that leaves its bounds (a non-finite state, checked at every step; a velocity beyond 50
m/s, a stroke or tyre deflection beyond 1 m, checked every
:data:`~semiactive.sim.loop.CHECK_EVERY` steps; like the engine) gets its
:class:`~semiactive.core.errors.Outcome`, classified and described as the engine does
(:mod:`semiactive.sim.failures`), and the time; its indices are NaN.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import njit

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.control.controllers import (
    FT_INPUTS,
    QUARTER_MEAS,
    ConstantVoltage,
    ForceTrackingController,
    Passive,
)
from semiactive.control.corners import QUARTER_WIRING
from semiactive.control.laws import ADD as AddLaw
from semiactive.control.laws import (
    SHADD,
    HookController,
    LQRClipped,
    ModalSkyhook,
    SkyhookOnOff,
)
from semiactive.core.errors import InputError, Outcome
from semiactive.core.jit import njit_cached, stack_like
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import LUGRE_ARRAY
from semiactive.models.vehicles import (
    GRAVITY,
    LINEAR_VELOCITY_BOUND,
    STROKE_BOUND,
    TYRE_DEFLECTION_BOUND,
    QuarterCar,
    Vehicle,
)
from semiactive.sim.failures import (
    ST_INDEX,
    ST_OUTCOME,
    ST_STEP,
    ST_VALUE,
    STATUS,
    classify_state,
    describe_failure,
)
from semiactive.sim.lanes import (
    KERNEL_OPTIONS,
    LANES,
    N_CHANNELS,
    close_segment,
    decay_rows,
    keep_boundary,
    lane_indices,
)
from semiactive.sim.loop import CHECK_EVERY

__all__ = [
    "RUN",
    "ADD",
    "CONSTANT",
    "FORCE_TRACKING",
    "HINF_ORDER",
    "HOOK",
    "LQR",
    "SH_ADD",
    "SKYHOOK_ONOFF",
    "LANES",
    "BatchResult",
    "batch_law",
    "run_batch",
    "run_batch_kernel",
    "run_lanes",
    "run_row",
    "runs_in_batch",
    "warm_up",
    "window_boundaries",
]

HINF_ORDER = 5
"""The largest order of a clipped linear controller
(:class:`~semiactive.control.controllers.ForceTrackingController`) the batch engine runs: that
of the registry's ``hinf`` (:func:`~semiactive.control.hinf.design_quarter_car_hinf`)."""
_NY = FT_INPUTS
RUN = Layout(m1=1, m2=1, c=1, k1=1, k2=1, sigma_a=1, sigma_0=1, sigma_1=1, sigma_2=1,
             sigma_b=1, a0=1, v_max=1, controller=1, voltage=1, alpha=1,
             model=LUGRE_ARRAY.size, model_v_max=1, blend=1, c_sky=1, c_gnd=1, K=4,
             Ad=HINF_ORDER * HINF_ORDER, Bd=HINF_ORDER * _NY, Cd=HINF_ORDER,
             Dd=_NY)  # fmt: skip
"""One run's packed parameters (:func:`run_row` packs them from a car, a damper and a
controller): the car [kg, N s/m, N/m]; the damper (2)-(3) (SI, as
:class:`~semiactive.models.dampers.ModifiedLuGre`); the controller's code (:data:`CONSTANT` ..
:data:`FORCE_TRACKING`), its voltage [V] (the two-state laws' ``v_on``) and SH-ADD's switching
frequency ``alpha`` [rad/s]; for the force-tracking laws the damper model of their inverse (34)
and observer (17) (:data:`~semiactive.models.damper_kernels.LUGRE_ARRAY`, its ``v_max`` [V]),
the hooks' ``blend`` (1 = skyhook, 0 = groundhook) and gains ``c_sky``, ``c_gnd`` [N s/m], the
LQR gain ``K`` on ``[x1 - d, x2 - d, x1', x2']`` and the discrete linear controller ``Ad, Bd,
Cd, Dd`` (row-major, zero-padded to :data:`HINF_ORDER`) on ``y = [x1, x2, x1', x2', d]``."""
_DAMPER_FIELDS = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0", "v_max")
CONSTANT, SKYHOOK_ONOFF, ADD, SH_ADD, HOOK, LQR, FORCE_TRACKING = (float(i) for i in range(7))
"""Controller codes of :data:`RUN`, the laws of :mod:`semiactive.control.laws` and
:mod:`semiactive.control.controllers` (``x' = x2' - x1'``):

* constant ``voltage`` (0 V = passive);
* two-state skyhook (``voltage`` when ``x2' x' > 0``, else 0);
* ADD (``voltage`` when ``x2'' x' > 0``);
* SH-ADD (the skyhook rule where ``x2''^2 <= alpha^2 x2'^2``, else ADD's), with ``x2''`` the
  accelerometer's reading at the decision, with the voltage then at the damper (as the
  engine's measurements);
* ``HOOK``: skyhook, groundhook and hybrid, the wanted force ``blend c_sky x2' [x2' x' > 0] -
  (1 - blend) c_gnd x1' [-x1' x' > 0]``;
* ``LQR``: ``f = -K [x1 - d, x2 - d, x1', x2']`` where ``f x' > 0``, else 0;
* ``FORCE_TRACKING``: the discrete linear controller ``x_k+1 = Ad x_k + Bd y_k``, ``f = Cd x_k +
  Dd y_k`` (``hinf``).

The last three turn their force into a voltage with the inverse model (34) at the observer's
``z^`` (17), which advances over the control period. Every voltage is clipped to [0,
``v_max``]."""

_NH = HINF_ORDER
LANE_ROWS = Layout(sa=1, s0=1, s1=1, s2=1, sb=1, c=1, k1=1, k2=1, vc=1, code=1, alpha2=1,
                   s1a0=1, za=1, im1=1, im2=1, a0h=1, iw=1, x1=1, x2=1, u1=1, u2=1, z=1, v=1,
                   arg=1, dec=1, status=1, step=1, where=1, value=1, e=6, ch=6, cmd=1, fc=1, vmax=1,
                   model=LUGRE_ARRAY.size, mvmax=1, blend=1, csky=1, cgnd=1, K=4,
                   ad=_NH * _NH, bd=_NH * _NY, cd=_NH, dd=_NY, mza=1, zh=1, argo=1, deco=1, xk=_NH,
                   xn=_NH)  # fmt: skip
"""Rows of a block's work vector, each :data:`LANES` long: the run's constants (the controller's
code, ``alpha2 = alpha^2``, ``s1a0 =
sigma_1 a0``, ``za = 1/a0``, ``im = 1/m``, ``a0h = a0 dt/2``, ``iw = 1/weight``), its state
``x1, x2, x1', x2', z``, this step's voltage, the ``z`` half step's decay (exponent and value),
the run's
:data:`~semiactive.sim.failures.STATUS` (outcome, step, index, value), the six per-run index
channels summed over the current segment (``e``) and their values at this step (``ch``): x2^2,
stroke^2, x1^2, x2''^2, v^2, max |f|/weight; the decision's command ``cmd`` and the damper's
``vmax`` [V]; the
force-tracking laws' constants (:data:`RUN`'s ``model`` .. ``Dd``, the matrices row-major) and
states: the model's ``mza = 1/a0``, the observer's ``zh`` (17) and its decay's exponent and
value (``argo``, ``deco``) and the linear controller's ``xk`` (``xn``: its next
value)."""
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
_VMAX, _FC = _R["vmax"], _R["fc"]
_CMD, _MODEL, _MVMAX, _BLEND, _CSKY, _CGND, _KK, _ZH = (
    _R[k] for k in ("cmd", "model", "mvmax", "blend", "csky", "cgnd", "K", "zh")
)
_AD, _BD, _CD, _DD, _XK, _XN = (_R[k] for k in ("ad", "bd", "cd", "dd", "xk", "xn"))
_MZA, _ARGO, _DECO = _R["mza"], _R["argo"], _R["deco"]
_MSA, _MS0, _MS1, _MS2, _MSB, _MA0 = (_MODEL + i * LANES for i in range(LUGRE_ARRAY.size))
_E0, _E1, _E2, _E3, _E4, _E5 = (_E + i * LANES for i in range(6))
_C0, _C1, _C2, _C3, _C4, _C5 = (_CH + i * LANES for i in range(6))
_NC = N_CHANNELS
"""Index channels per segment (:data:`~semiactive.sim.loop.ACC`)."""

_P_M1, _P_M2, _P_C, _P_K1, _P_K2 = (RUN.offset(k) for k in ("m1", "m2", "c", "k1", "k2"))
_P_SA, _P_S0, _P_S1, _P_S2, _P_SB, _P_A0 = (
    RUN.offset(k) for k in ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")
)
_P_VMAX, _P_CTRL, _P_VOLT = RUN.offset("v_max"), RUN.offset("controller"), RUN.offset("voltage")
_P_ALPHA = RUN.offset("alpha")
_P_LAW = RUN.offset("model")
_N_LAW = RUN.size - _P_LAW
"""The force-tracking laws' fields: from ``model`` to the end of :data:`RUN`, in the order of
their rows ``model`` .. ``dd`` of :data:`LANE_ROWS` (one row a field)."""
assert [LANE_ROWS.offset(k) - LANE_ROWS.offset("model") for k in ("mvmax", "dd", "mza")] == [
    RUN.offset(k) - _P_LAW for k in ("model_v_max", "Dd")] + [_N_LAW]  # fmt: skip


_KW = KERNEL_OPTIONS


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


@njit(inline="always", **_KW)
def _force_laws(w, d, hc, hook, lqr, lin):
    """The force-tracking laws' decision (:data:`HOOK`, :data:`LQR`, :data:`FORCE_TRACKING`) in
    every lane that runs one: the wanted force, its voltage by the inverse model (34) at the
    observer's ``zh`` (clipped to the model's ``v_max``, then to the damper's) into ``cmd``, the
    observer (17) over the control period ``hc`` and the linear controller's state. ``hook``,
    ``lqr``, ``lin``: whether some lane runs that law (the others are skipped).

    Each formula is a copy of the registry's kernel (:mod:`semiactive.control.laws`,
    :func:`~semiactive.models.damper_formulas.lugre_inverse_terms`,
    :func:`~semiactive.models.damper_kernels.lugre_inverse`), written per lane so that the lane
    loop vectorises; ``tests/test_batch.py`` holds them equal to :func:`semiactive.simulate`."""
    for j in range(LANES):  # the wanted force, one short loop per law
        w[_FC + j] = 0.0
    if hook:  # the body force -c_sky x2', the wheel force -c_gnd x1', where dissipative
        for j in range(LANES):
            u1, u2 = w[_U1 + j], w[_U2 + j]
            xd = u2 - u1
            sky = w[_CSKY + j] * u2 if u2 * xd > 0.0 else 0.0
            gnd = -w[_CGND + j] * u1 if -u1 * xd > 0.0 else 0.0
            b = w[_BLEND + j]
            fh = b * sky + (1.0 - b) * gnd
            w[_FC + j] = fh if w[_CODE + j] == HOOK else w[_FC + j]
    if lqr:  # the LQR force, clipped to the dissipative set
        for j in range(LANES):
            x1, x2, u1, u2 = w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j]
            kk = _KK + j
            fl = -(w[kk] * (x1 - d) + w[kk + LANES] * (x2 - d) + w[kk + 2 * LANES] * u1
                   + w[kk + 3 * LANES] * u2)  # fmt: skip
            fl = fl if fl * (u2 - u1) > 0.0 else 0.0
            w[_FC + j] = fl if w[_CODE + j] == LQR else w[_FC + j]
    if lin:  # f = Cd x_k + Dd y_k, y = [x1, x2, x1', x2', d]
        for j in range(LANES):
            ft = 0.0
            for i in range(_NH):
                ft += w[_CD + i * LANES + j] * w[_XK + i * LANES + j]
            dd = _DD + j
            ft += w[dd] * w[_X1 + j]
            ft += w[dd + LANES] * w[_X2 + j]
            ft += w[dd + 2 * LANES] * w[_U1 + j]
            ft += w[dd + 3 * LANES] * w[_U2 + j]
            ft += w[dd + 4 * LANES] * d
            w[_FC + j] = ft if w[_CODE + j] == FORCE_TRACKING else w[_FC + j]
    for j in range(LANES):
        u1, u2, code, fc = w[_U1 + j], w[_U2 + j], w[_CODE + j], w[_FC + j]
        xd = u2 - u1
        # (34): the force is f0 + den v at the observer's z^
        zh, axd = w[_ZH + j], abs(xd)
        s1, a0 = w[_MS1 + j], w[_MA0 + j]
        f0 = w[_MSA + j] * zh - s1 * a0 * axd * zh + (s1 + w[_MS2 + j]) * xd
        den = w[_MS0 + j] * zh + w[_MSB + j] * xd
        mv = w[_MVMAX + j]
        if abs(den) > 1e-12:
            vv = (fc - f0) / den
        else:
            vv = mv if (fc - f0) * den > 0.0 else 0.0
        vv = 0.0 if not vv > 0.0 else (mv if vv > mv else vv)
        vv = w[_VMAX + j] if vv > w[_VMAX + j] else vv  # the amplifier
        w[_CMD + j] = vv if code >= HOOK else w[_CMD + j]
        w[_ARGO + j] = a0 * axd * hc
    decay_rows(w, _ARGO, _DECO, LANES)
    for j in range(LANES):  # (17) over the period, exactly (z^ kept where x' = 0)
        xd = w[_U2 + j] - w[_U1 + j]
        zh, za = w[_ZH + j], w[_MZA + j]
        zs = za if xd > 0.0 else -za
        zn = zs + (zh - zs) * w[_DECO + j] if xd != 0.0 else zh
        w[_ZH + j] = zn if w[_CODE + j] >= HOOK else zh
    if lin:  # x_k+1 = Ad x_k + Bd y_k
        for i in range(_NH):
            for j in range(LANES):
                acc = 0.0
                for m in range(_NH):
                    acc += w[_AD + (i * _NH + m) * LANES + j] * w[_XK + m * LANES + j]
                bd = _BD + i * _NY * LANES + j
                acc += w[bd] * w[_X1 + j]
                acc += w[bd + LANES] * w[_X2 + j]
                acc += w[bd + 2 * LANES] * w[_U1 + j]
                acc += w[bd + 3 * LANES] * w[_U2 + j]
                acc += w[bd + 4 * LANES] * d
                w[_XN + i * LANES + j] = acc
        for i in range(_NH * LANES):
            w[_XK + i] = w[_XN + i]


@njit(inline="always", **_KW)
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
        w[_VMAX + j] = r[_P_VMAX]
        for i in range(_N_LAW):
            w[_MODEL + i * LANES + j] = r[_P_LAW + i]
        w[_MZA + j] = 1.0 / w[_MA0 + j] if w[_MA0 + j] > 0.0 else 0.0


@njit(inline="always", **_KW)
def _finite(w):
    """Whether every lane not yet failed has a finite state (one comparison an element)."""
    ok = True
    for j in range(LANES):
        ok &= (w[_ST + j] != Outcome.SUCCESS.value) | (
            (abs(w[_X1 + j]) < np.inf) & (abs(w[_X2 + j]) < np.inf)
            & (abs(w[_U1 + j]) < np.inf) & (abs(w[_U2 + j]) < np.inf))  # fmt: skip
    return ok


@njit(inline="always", **_KW)
def _inside(w, d):
    """Whether every lane not yet failed is surely within the engine's bounds (finite, the
    velocities, the stroke and the tyre deflection; the comparisons of
    :func:`~semiactive.sim.failures.classify_state`), in one pass that vectorises: only
    otherwise does :func:`_check` look at each lane."""
    ok = True
    for j in range(LANES):
        x1, x2, u1, u2 = w[_X1 + j], w[_X2 + j], w[_U1 + j], w[_U2 + j]
        ok &= (w[_ST + j] != Outcome.SUCCESS.value) | (
            (abs(x1) < np.inf) & (abs(x2) < np.inf)
            & (abs(u1) <= LINEAR_VELOCITY_BOUND) & (abs(u2) <= LINEAR_VELOCITY_BOUND)
            & (abs(x2 - x1) <= STROKE_BOUND) & (abs(x1 - d) <= TYRE_DEFLECTION_BOUND))  # fmt: skip
    return ok


@njit(inline="always", **_KW)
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


@njit(inline="always", **_KW)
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
    accel, hook, lqr, lin = False, False, False, False  # whether a lane runs such a law
    for j in range(LANES):
        code = w[_CODE + j]
        accel |= (code == ADD) | (code == SH_ADD)  # reads the accelerometer
        hook |= code == HOOK
        lqr |= code == LQR
        lin |= code == FORCE_TRACKING
    hc = n_ctrl * dt  # the control period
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
                close_segment(seg, cur, ed, cnt, w, _E)
            ed, cnt = 0.0, 0.0
            for i in range(6 * LANES):
                w[_E + i] = 0.0
        if k == next_dec:  # the controller: at once, or into the ring
            next_dec += n_ctrl
            for j in range(LANES):  # the two-state laws and the constant voltage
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
                w[_CMD + j] = w[_VC + j] if on else 0.0
            if hook or lqr or lin:
                _force_laws(w, d, hc, hook, lqr, lin)
            for j in range(LANES):
                if n_delay == 0:
                    w[_V + j] = w[_CMD + j]
                else:
                    ring[row_out, j] = w[_CMD + j]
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
        ed += d * d
        cnt += 1.0
        if boundary:
            keep_boundary(pt, ib, d * d, w, _CH)
            cur = ib
            ib += 1
        if k % CHECK_EVERY == 0:  # the bounds as the engine (NaN at every step)
            if not _inside(w, d):
                _check(w, d, k, True)
        elif not _finite(w):
            _check(w, d, k, False)
        if k == n:
            if cur >= 0:
                close_segment(seg, cur, ed, cnt, w, _E)
            break
        # 1. half step of z (exact); 2. RK4 of (1) with z frozen; 3. half step of z
        if k == 0:  # later, the last step's second half step left exp(-a0 |x'| dt/2) here
            for j in range(LANES):
                w[_ARG + j] = w[_A0H + j] * abs(w[_U2 + j] - w[_U1 + j])
            decay_rows(w, _ARG, _DEC, LANES)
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
        decay_rows(w, _ARG, _DEC, LANES)
        for j in range(LANES):
            w[_Z + j] = _z_half_step(w, j, w[_U1 + j], w[_U2 + j], w[_Z + j])
    for j in range(p.shape[0]):
        status[j, ST_OUTCOME], status[j, ST_STEP] = w[_ST + j], w[_STK + j]
        status[j, ST_INDEX], status[j, ST_VALUE] = w[_SIX + j], w[_SVAL + j]
    lane_indices(seg, pt, wi, p.shape[0], dt, out)


@njit_cached(nogil=True, **_KW)
def run_batch_kernel(params, road, dt, n, n_ctrl, n_delay, bnd, wi, out, status):
    """Every run of ``params`` (one :data:`RUN` row each) on one road, in blocks of
    :data:`LANES`, on one core without the GIL: ``out[i, w] = J1..J6`` of run ``i`` in window
    ``w``, ``status[i]`` its :data:`~semiactive.sim.failures.STATUS` (see :func:`_block`).

    It is the one compiled function of the batch engine: :func:`_block` and everything it calls
    are inlined into it by numba, so that its machine code is the same compiled in this process
    or loaded from the cache (a separately compiled function that LLVM inlines when the caller
    is compiled in the same process, but calls when the caller comes from the cache, changed
    the last bits of some runs), and :func:`run_batch` spreads the blocks over threads that
    each call it rather than over a ``prange`` (a second compilation): a sweep's table is the
    same to the last bit in this process and on a cluster's workers."""
    for b in range((params.shape[0] + LANES - 1) // LANES):
        lo, hi = b * LANES, min((b + 1) * LANES, params.shape[0])
        _block(params[lo:hi], road, dt, n, n_ctrl, n_delay, bnd, wi, out[lo:hi], status[lo:hi])


def batch_law(controller) -> dict[str, object]:
    """The :data:`RUN` fields of ``controller``: its code and parameters.

    The batch engine runs these controllers (of exactly these classes; a subclass may change
    the law, so it goes through :func:`semiactive.simulate`):
    :class:`~semiactive.control.controllers.Passive`,
    :class:`~semiactive.control.controllers.ConstantVoltage`,
    :class:`~semiactive.control.laws.SkyhookOnOff`, :class:`~semiactive.control.laws.ADD`,
    :class:`~semiactive.control.laws.SHADD`, :class:`~semiactive.control.laws.HookController`
    (``skyhook``, ``groundhook``, ``hybrid``), :class:`~semiactive.control.laws.ModalSkyhook` (on
    the quarter car, where it is ``skyhook``), :class:`~semiactive.control.laws.LQRClipped` and
    :class:`~semiactive.control.controllers.ForceTrackingController` up to order
    :data:`HINF_ORDER` (``hinf``, ``hinf-offset``).

    Raises
    ------
    InputError
        For any other controller (the message says why).
    """
    zero = {k: 0.0 for k in ("voltage", "alpha", "model_v_max", "blend", "c_sky", "c_gnd")}
    law: dict[str, object] = {**zero, "model": np.zeros(LUGRE_ARRAY.size), "K": np.zeros(4),
                              "Ad": np.zeros((_NH, _NH)), "Bd": np.zeros((_NH, _NY)),
                              "Cd": np.zeros(_NH), "Dd": np.zeros(_NY)}  # fmt: skip
    kind = type(controller)
    wiring = getattr(controller, "wiring", QUARTER_WIRING)
    if wiring != QUARTER_WIRING:
        name = getattr(controller, "name", "?")
        raise InputError(f"the batch engine runs quarter-car controllers, not one built for "
                         f"the {wiring.vehicle} car ({name!r})")  # fmt: skip
    if kind is Passive:
        return {**law, "controller": CONSTANT}
    if kind is ConstantVoltage:
        return {**law, "controller": CONSTANT, "voltage": controller.voltage}
    two_state = {SkyhookOnOff: SKYHOOK_ONOFF, AddLaw: ADD, SHADD: SH_ADD}
    if kind in two_state:
        return {**law, "controller": two_state[kind], "voltage": controller.v_on,
                "alpha": float(getattr(controller, "alpha", 0.0))}  # fmt: skip
    if (kind is ModalSkyhook and np.array_equal(controller.distribution, np.ones((1, 1)))
            and tuple(controller.body) == (QUARTER_MEAS.offset("x2_dot"),)):  # fmt: skip
        kind = HookController  # on the quarter car modal-skyhook is skyhook, term for term
        controller = HookController(controller.damper, alpha=1.0, c_sky=controller.gains[0],
                                    c_gnd=0.0)  # fmt: skip
    if kind not in (HookController, LQRClipped, ForceTrackingController):
        raise InputError(f"the batch engine does not run {kind.__name__} "
                         f"({getattr(controller, 'name', '?')!r})")  # fmt: skip
    law.update(model=controller.damper.as_array(), model_v_max=controller.damper.v_max)
    if kind is HookController:
        law.update(controller=HOOK, blend=controller.alpha, c_sky=float(controller.c_sky),
                   c_gnd=float(controller.c_gnd))  # fmt: skip
    elif kind is LQRClipped:
        shift = controller.shift
        if shift is not None and not np.allclose(shift, 1.0, rtol=1e-12, atol=0.0):
            raise InputError("the batch engine runs lqr-clipped on xi = [x1 - d, x2 - d, x1', "
                             "x2'] (a static shift of ones), not this one's")  # fmt: skip
        law.update(controller=LQR, K=np.asarray(controller.K, dtype=float).reshape(4))
    else:
        Ad = np.atleast_2d(np.asarray(controller.Ad, dtype=float))
        nk = Ad.shape[0]
        if nk > _NH:
            raise InputError(f"the batch engine runs linear controllers up to order {_NH}, "
                             f"not {nk} ({controller.name!r})")  # fmt: skip
        pad = np.zeros((_NH, _NH))
        pad[:nk, :nk] = Ad
        bd = np.zeros((_NH, _NY))
        bd[:nk] = np.asarray(controller.Bd, dtype=float).reshape(nk, _NY)
        cd = np.zeros(_NH)
        cd[:nk] = np.asarray(controller.Cd, dtype=float).reshape(nk)
        law.update(controller=FORCE_TRACKING, Ad=pad, Bd=bd, Cd=cd,
                   Dd=np.asarray(controller.Dd, dtype=float).reshape(_NY))  # fmt: skip
    return law


def runs_in_batch(controller) -> bool:
    """Whether the batch engine runs ``controller`` (:func:`batch_law`)."""
    try:
        batch_law(controller)
    except InputError:
        return False
    return True


def run_row(car, damper, controller) -> np.ndarray:
    """One :data:`RUN` row: a :class:`~semiactive.models.vehicles.QuarterCar`, a
    :class:`~semiactive.models.dampers.ModifiedLuGre` (without coil lag) and a controller the
    batch engine runs (:func:`batch_law`; ``InputError`` for another)."""
    return RUN.pack(**car.to_dict(), **{k: getattr(damper, k) for k in _DAMPER_FIELDS},
                    **batch_law(controller))  # fmt: skip


def warm_up() -> None:
    """Compile (or load from numba's cache) the batch kernel once."""
    run_batch(np.ones((1, RUN.size)), np.zeros(5), 1e-4, {"all": (0, 2)}, parallel=False)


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
    vehicle: Vehicle = field(default_factory=QuarterCar)
    """The kind of car the runs drove (for the failures' messages)."""

    def reason(self, i: int) -> str:
        """One line on how run ``i`` ended ("" for a success): the engine's message
        (:func:`~semiactive.sim.failures.describe_failure`)."""
        if self.outcome[i] == Outcome.SUCCESS:
            return ""
        return describe_failure(self.vehicle, self.status[i], self.dt)[2]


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
        Spread the blocks of :data:`LANES` runs over ``numba.get_num_threads()`` threads, each
        calling :func:`run_batch_kernel` (else this thread alone). The indices are the same to
        the last bit either way.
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

    def kernel(p, road, n, bnd, wi, o, st):
        run_batch_kernel(p, road, dt, n, n_ctrl, n_delay, bnd, wi, o, st)

    return run_lanes(kernel, params, roads, np.ndim(road_samples) == 1, road_of_run, dt,
                     windows, parallel, n_ctrl, n_delay)  # fmt: skip


def run_lanes(kernel, params: np.ndarray, roads: np.ndarray, one_road: bool, road_of_run,
              dt: float, windows: dict[str, tuple[int, int]], parallel: bool, n_ctrl: int,
              n_delay: int, vehicle: Vehicle | None = None) -> BatchResult:  # fmt: skip
    """The driver of both batch engines: check the roads, the windows and the control loop,
    run the rows of ``params`` road by road through ``kernel(p, road, n, bnd, wi, out,
    status)`` in blocks of :data:`LANES` spread over the threads, and collect the
    :class:`BatchResult` (``roads``: one road's samples per row, the last axis the half steps;
    ``one_road``: every run drives ``roads[0]``)."""
    if one_road:
        road_of_run = np.zeros(params.shape[0], dtype=np.int64)
    if road_of_run is None or np.shape(road_of_run) != (params.shape[0],):
        raise ValueError("several roads need road_of_run, one road index per run")
    road_of_run = np.asarray(road_of_run, dtype=np.int64)
    if params.shape[0] and not 0 <= road_of_run.min() <= road_of_run.max() < roads.shape[0]:
        raise ValueError(f"road_of_run must index the {roads.shape[0]} roads")
    n = (roads.shape[-1] - 1) // 2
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
    threads = numba.get_num_threads() if parallel else 1
    with ThreadPoolExecutor(threads) as pool:
        for r in np.unique(road_of_run):
            sel = np.flatnonzero(road_of_run == r)
            o, st = np.zeros((sel.size, *out.shape[1:])), np.zeros((sel.size, STATUS.size))
            p, road = np.ascontiguousarray(params[sel]), np.ascontiguousarray(roads[r])

            def blocks(lo, hi, p=p, road=road, o=o, st=st):  # runs lo .. hi - 1, in this thread
                kernel(p[lo:hi], road, n, bnd, wi, o[lo:hi], st[lo:hi])

            starts = range(0, sel.size, LANES)
            if threads == 1 or len(starts) == 1:
                blocks(0, sel.size)
            else:  # one block a task: the threads take the next as they finish
                list(pool.map(lambda lo: blocks(lo, lo + LANES), starts))
            out[sel], status[sel] = o, st
    outcome = status[:, ST_OUTCOME].astype(int)
    failed = outcome != Outcome.SUCCESS
    out[failed] = np.nan
    t_fail = np.where(failed, status[:, ST_STEP] * dt, np.nan)
    return BatchResult(out, outcome, t_fail, tuple(windows), status, dt,
                       QuarterCar() if vehicle is None else vehicle)  # fmt: skip
