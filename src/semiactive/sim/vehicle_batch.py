"""Many half- or full-car runs in one compiled call: J1-J6 per window, no time series.

The vehicle batch engine is :mod:`semiactive.sim.batch` for the half and the full car: it
integrates thousands of parameter sets of one kind of vehicle with lag-free modified LuGre
dampers (2)-(3) at once, each run driven by a constant voltage (0 V is ``passive``), a two-state
law (``skyhook-onoff``, ``add``, ``sh-add``) or a force law with the inverse model (34) and the
observer (17) per damper (``skyhook``, ``groundhook``, ``hybrid``, ``modal-skyhook``,
``lqr-clipped``), each damper from its own corner's sensors as the registry's laws read them
(:mod:`semiactive.control.corners`). :func:`vehicle_law` says which controller is which code.
Its scheme, control loop, checks and indices are the engine's (:mod:`semiactive.sim.engine`,
:mod:`semiactive.sim.loop`): half a step of every ``z`` (exact), RK4 of (1) with the ``z``
frozen, half a step of every ``z``; a decision every ``n_ctrl`` steps, held, after ``n_delay``
steps; J1-J6 of the vehicle accumulated from every step. It equals :func:`semiactive.simulate`
run by run to 1e-10 (``tests/test_vehicle_batch.py``).

The car's equations are taken in corner form, which is what makes them cheap: with the
coordinates ``q = [body (nb), wheels (m)]``, wheel ``k`` under damper ``k`` and road input ``k``
under wheel ``k`` (the half and the full car of :mod:`semiactive.models.vehicles`), (1) is

* strokes ``x = Hb^T q_body - q_wheel`` (``Hb``: the body rows of ``H``) and ``x' `` likewise;
* corner forces ``F = Ks x + Cs x' + f`` (``Ks``, ``Cs``: the suspension's stiffness and
  damping between the strokes, anti-roll bars included; ``f`` the dampers' forces (2));
* ``M_b q_b'' = -(Hb F)_b`` on the body, ``m_k w_k'' = F_k - k_t,k (w_k - d_k)`` on wheel
  ``k`` (``w_k = q_wheel,k``);

:func:`corner_form` derives ``Hb, Ks, Cs, k_t`` and the masses from the car's matrices and
refuses a car for which this is not (1) exactly (to 1e-12 of its largest entry). A stage costs
about half of the dense ``M^-1 K q`` of the engine, and its loops are short enough for LLVM to
unroll and vectorise over the lanes.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from semiactive.control.controllers import ConstantVoltage, Passive
from semiactive.control.corners import C_A2, C_X1D, C_X2D, C_XD
from semiactive.control.laws import ADD as AddLaw
from semiactive.control.laws import (
    SHADD,
    HookController,
    LQRClipped,
    ModalSkyhook,
    SkyhookOnOff,
    lqr_layout,
)
from semiactive.core.errors import InputError, Outcome
from semiactive.core.jit import njit_cached, stack_like
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import LUGRE_ARRAY
from semiactive.models.dampers import ModifiedLuGre, default_damper
from semiactive.models.vehicles import (
    STROKE_BOUND,
    TYRE_DEFLECTION_BOUND,
    FullCar,
    HalfCar,
    Vehicle,
)
from semiactive.sim.batch import BatchResult, run_lanes
from semiactive.sim.failures import (
    ST_INDEX,
    ST_OUTCOME,
    ST_STEP,
    ST_VALUE,
    classify_state,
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
    "ADD",
    "CONSTANT",
    "HOOK",
    "LQR",
    "MODAL",
    "SH_ADD",
    "SKYHOOK_ONOFF",
    "CornerForm",
    "Dims",
    "Rows",
    "corner_form",
    "dims_of",
    "run_layout",
    "run_vehicle_batch",
    "vehicle_law",
    "vehicle_run_row",
    "vehicle_batch_kernel",
    "vehicle_runs_in_batch",
    "warm_up",
]

CONSTANT, SKYHOOK_ONOFF, ADD, SH_ADD, HOOK, LQR, MODAL = (float(i) for i in range(7))
"""Controller codes of :func:`run_layout`'s ``controller`` (``x'_k`` damper ``k``'s rod
velocity, ``v2_k``, ``a2_k`` the body point above it and its acceleration as the law's wiring
reads them, ``v1_k`` its wheel's velocity):

* constant ``voltage`` (0 V = passive);
* two-state skyhook: ``voltage`` where ``v2_k x'_k > 0``, else 0;
* ADD: where ``a2_k x'_k > 0`` (the accelerometer at ``t_k`` with the voltages then acting);
* SH-ADD: the skyhook rule where ``a2_k^2 <= alpha_k^2 v2_k^2``, else ADD's;
* ``HOOK`` (skyhook, groundhook, hybrid): the force ``blend c_sky,k v2_k [v2_k x'_k > 0] - (1 -
  blend) c_gnd,k v1_k [-v1_k x'_k > 0]``;
* ``LQR``: ``f = -K [q - S d, q']`` where ``f_k x'_k > 0``, else 0;
* ``MODAL``: ``f = P (c * q_body')`` where ``f_k x'_k > 0``, else 0.

The force laws turn their force into a voltage with the inverse model (34) at their observer's
``z^`` (17), which advances over the control period. Every voltage is clipped to the damper's
``[0, v_max]``."""

Dims = namedtuple("Dims", "b m n")
"""Tuples of zeros whose lengths are the compile-time sizes: body coordinates, dampers (= wheels
= road inputs), coordinates."""

_NL = LUGRE_ARRAY.size


def run_layout(nb: int, m: int) -> Layout:
    """One run's packed parameters for a car of ``nb`` body coordinates and ``m`` dampers
    (:func:`vehicle_run_row` packs them).

    The car in corner form (:func:`corner_form`): ``hb`` (``nb x m``, row-major), ``ks``,
    ``cs`` (``m x m``) [N/m, N s/m], ``kt`` [N/m], the inverse masses ``imb`` (body) and ``imw``
    (wheels) [1/kg, 1/(kg m^2)], the corner loads ``corner`` [N] (J5), the velocity bounds
    ``vel_max``; each damper's (2)-(3) ``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]``
    (``damper``, damper-major) and ``v_max`` [V]; the controller's code (:data:`CONSTANT` ..
    :data:`MODAL`), its ``voltage`` [V] (the two-state laws' ``v_on``), ``alpha`` [rad/s] per
    corner (SH-ADD), the hooks' ``blend``, ``c_sky`` and ``c_gnd`` per corner [N s/m], ``cb``
    (``m x nb``: corner ``k``'s body point is ``cb[k] . q_body``, the geometry the law was built
    for), the LQR's ``K`` (``m x 2n``) and ``S`` (``n x m``), the modal law's ``P`` (``m x nb``)
    and gains ``c_modal``, and the force laws' damper model ``model`` and its ``model_v_max``."""
    n = nb + m
    return Layout(hb=nb * m, ks=m * m, cs=m * m, kt=m, imb=nb, imw=m, corner=m, vel_max=n,
                  damper=_NL * m, v_max=m, controller=1, voltage=1, alpha=m, blend=1, c_sky=m,
                  c_gnd=m, cb=m * nb, K=m * 2 * n, S=n * m, P=m * nb, c_modal=nb, model=_NL,
                  model_v_max=1)  # fmt: skip


Rows = namedtuple("Rows", "hb ks cs kt imb imw iw vel dmp code von alpha2 blend csky cgnd cb kk "
                         "ss pp cmod model mvmax mza q u z v arg dec zh argo deco cmd fc xd ab "
                         "st e ch size")  # fmt: skip
"""The offsets of a block's work vector by name (:func:`_rows`)."""


# -- the block's work vector: rows of LANES, offsets folded into constants by the compiler -----
@njit(inline="always")
def _rows(nb, m):
    """Offsets (in rows of :data:`LANES`) of a block's work vector for ``nb`` body coordinates
    and ``m`` dampers (``n = nb + m``); computed from the compile-time sizes, so that every
    offset is a constant of the compiled loop (which lets LLVM vectorise it). In order: the
    constants ``hb, ks, cs, kt, imb, imw, iw (1/corner), vel`` and per damper ``sa, s0, s1,
    s2, sb, s1a0, za (1/a0), a0h (a0 dt/2), vmax``; the controller's ``code, von, alpha2``
    (per corner), ``blend, csky, cgnd, cb, K, S, P, cmod``, its model ``msa .. ma0``,
    ``mvmax, mza``; the state ``q, u, z, v`` and the decay's ``arg, dec``, the observer's ``zh,
    argo, deco``, the decision's ``cmd, fc, xd, ab`` (body accelerations), the status ``st,
    stk, six, sval``, the index sums ``e`` and values ``ch`` (6 each)."""
    n = nb + m
    hb = 0
    ks = hb + nb * m
    cs = ks + m * m
    kt = cs + m * m
    imb = kt + m
    imw = imb + nb
    iw = imw + m
    vel = iw + m
    dmp = vel + n  # 9 rows per damper: sa, s0, s1, s2, sb, s1a0, za, a0h, vmax
    code = dmp + 9 * m
    von = code + 1
    alpha2 = von + 1
    blend = alpha2 + m
    csky = blend + 1
    cgnd = csky + m
    cb = cgnd + m
    kk = cb + m * nb
    ss = kk + m * 2 * n
    pp = ss + n * m
    cmod = pp + m * nb
    model = cmod + nb
    mvmax = model + _NL
    mza = mvmax + 1
    q = mza + 1
    u = q + n
    z = u + n
    v = z + m
    arg = v + m
    dec = arg + m
    zh = dec + m
    argo = zh + m
    deco = argo + m
    cmd = deco + m
    fc = cmd + m
    xd = fc + m
    ab = xd + m
    st = ab + nb
    e = st + 4
    ch = e + 6
    size = ch + 6
    return Rows(hb, ks, cs, kt, imb, imw, iw, vel, dmp, code, von, alpha2, blend, csky, cgnd, cb,
                kk, ss, pp, cmod, model, mvmax, mza, q, u, z, v, arg, dec, zh, argo, deco, cmd,
                fc, xd, ab, st, e, ch, size)  # fmt: skip


_KW = KERNEL_OPTIONS


@njit(inline="always", **_KW)
def _stroke(dims, w, o, j, k, y):
    """Damper ``k``'s stroke in lane ``j`` for the coordinates ``y`` (or its rate for their
    velocities): ``Hb[:, k] . y_body - y_wheel,k``."""
    nb, m = len(dims.b), len(dims.m)
    s = -y[nb + k]
    for b in range(nb):
        s += w[(o.hb + b * m + k) * LANES + j] * y[b]
    return s


@njit(inline="always", **_KW)
def _stage(dims, w, j, o, yq, yu, d, z, kz, cv, a, f, x, xd, fs):
    """The accelerations ``a = q''`` of (1) in corner form for lane ``j`` at ``(yq, yu)`` with
    the damper states ``z`` frozen and the road ``d``; ``kz = sigma_a + sigma_0 v``, ``cv =
    sigma_2 + sigma_b v`` per damper; ``f``, ``x``, ``xd`` receive the dampers' forces (2), the
    strokes and the rod velocities, ``fs`` the corner forces. ``o`` = :func:`_rows`."""
    nb, m = len(dims.b), len(dims.m)
    L = LANES
    hb, ks, cs, kt, imb, imw, dmp = o.hb, o.ks, o.cs, o.kt, o.imb, o.imw, o.dmp
    for k in range(m):
        x[k] = _stroke(dims, w, o, j, k, yq)
        sv = xd[k] = _stroke(dims, w, o, j, k, yu)
        row = (dmp + 9 * k) * L + j
        s1, s1a0 = w[row + 2 * L], w[row + 5 * L]
        f[k] = kz[k] * z[k] + s1 * sv - s1a0 * abs(sv) * z[k] + cv[k] * sv  # (2), z' from (3)
    for k in range(m):  # F = Ks x + Cs x' + f; the wheel: m_k w_k'' = F_k - k_t (w_k - d_k)
        g = f[k]
        for c in range(m):
            g += w[(ks + k * m + c) * L + j] * x[c] + w[(cs + k * m + c) * L + j] * xd[c]
        fs[k] = g
        a[nb + k] = w[(imw + k) * L + j] * (g - w[(kt + k) * L + j] * (yq[nb + k] - d[k]))
    for b in range(nb):  # the body: M_b q_b'' = -(Hb F)_b
        g = 0.0
        for k in range(m):
            g -= w[(hb + b * m + k) * L + j] * fs[k]
        a[b] = w[(imb + b) * L + j] * g


@njit(inline="always", **_KW)
def _load(dims, p, po, w, o, hh):
    """The block's constants from its :func:`run_layout` rows ``p`` (fewer than LANES rows: the
    rest copy the last), ``po`` the layout's offsets in the order of its fields."""
    nb, m = len(dims.b), len(dims.m)
    n = nb + m
    L = LANES
    P_HB, P_KS, P_CS, P_KT, P_IMB, P_IMW, P_CORNER, P_VEL = po[0], po[1], po[2], po[3], po[4], \
        po[5], po[6], po[7]  # fmt: skip
    P_DMP, P_VMAX, P_CODE, P_VOLT, P_ALPHA, P_BLEND, P_SKY, P_GND = po[8], po[9], po[10], \
        po[11], po[12], po[13], po[14], po[15]  # fmt: skip
    P_CB, P_K, P_S, P_P, P_CMOD, P_MODEL, P_MVMAX = po[16], po[17], po[18], po[19], po[20], \
        po[21], po[22]  # fmt: skip
    for j in range(L):
        r = p[min(j, p.shape[0] - 1)]
        for i in range(nb * m):
            w[(o.hb + i) * L + j] = r[P_HB + i]
        for i in range(m * m):
            w[(o.ks + i) * L + j] = r[P_KS + i]
            w[(o.cs + i) * L + j] = r[P_CS + i]
        for k in range(m):
            w[(o.kt + k) * L + j] = r[P_KT + k]
            w[(o.imw + k) * L + j] = r[P_IMW + k]
            w[(o.iw + k) * L + j] = 1.0 / r[P_CORNER + k]
            d = P_DMP + _NL * k
            a0 = r[d + 5]
            row = (o.dmp + 9 * k) * L + j
            for i in range(5):
                w[row + i * L] = r[d + i]
            w[row + 5 * L], w[row + 6 * L], w[row + 7 * L] = r[d + 2] * a0, 1.0 / a0, a0 * hh
            w[row + 8 * L] = r[P_VMAX + k]
            w[(o.alpha2 + k) * L + j] = r[P_ALPHA + k] * r[P_ALPHA + k]
            w[(o.csky + k) * L + j] = r[P_SKY + k]
            w[(o.cgnd + k) * L + j] = r[P_GND + k]
        for b in range(nb):
            w[(o.imb + b) * L + j] = r[P_IMB + b]
            w[(o.cmod + b) * L + j] = r[P_CMOD + b]
        for i in range(n):
            w[(o.vel + i) * L + j] = r[P_VEL + i]
        w[o.code * L + j], w[o.von * L + j], w[o.blend * L + j] = r[P_CODE], r[P_VOLT], r[P_BLEND]
        for i in range(m * nb):
            w[(o.cb + i) * L + j] = r[P_CB + i]
            w[(o.pp + i) * L + j] = r[P_P + i]
        for i in range(m * 2 * n):
            w[(o.kk + i) * L + j] = r[P_K + i]
        for i in range(n * m):
            w[(o.ss + i) * L + j] = r[P_S + i]
        for i in range(_NL):
            w[(o.model + i) * L + j] = r[P_MODEL + i]
        w[o.mvmax * L + j] = r[P_MVMAX]
        ma0 = r[P_MODEL + 5]
        w[o.mza * L + j] = 1.0 / ma0 if ma0 > 0.0 else 0.0


@njit(inline="always", **_KW)
def _corner_channels(dims, w, o, j, k, ab_ok):
    """Corner ``k``'s ``(v2, a2, v1, x')`` of lane ``j``: the body point's velocity and
    acceleration by the law's geometry ``cb`` (``a2`` 0 unless ``ab_ok``), the wheel's velocity,
    the rod velocity."""
    nb = len(dims.b)
    L = LANES
    v2 = 0.0
    a2 = 0.0
    for b in range(nb):
        c = w[(o.cb + k * nb + b) * L + j]
        v2 += c * w[(o.u + b) * L + j]
        if ab_ok:
            a2 += c * w[(o.ab + b) * L + j]
    return v2, a2, w[(o.u + nb + k) * L + j], w[(o.xd + k) * L + j]


@njit(inline="always", **_KW)
def _decide(dims, w, o, d, hc, accel, hook, lqr, modal):
    """Every lane's commands into ``cmd``: the two-state laws and the constant voltage, then
    the force laws (their wanted force into ``fc``, its voltage by the inverse model (34) at the
    observer's ``z^``, clipped to the model's and the damper's ``v_max``, and the observer (17)
    over the control period ``hc``). ``accel``, ``hook``, ``lqr``, ``modal``: whether some lane
    reads the body accelerations (``ab``, filled by the caller) or runs such a law."""
    nb, m = len(dims.b), len(dims.m)
    n = nb + m
    L = LANES
    for k in range(m):
        for j in range(L):
            code = w[o.code * L + j]
            v2, a2, _, xd = _corner_channels(dims, w, o, j, k, accel)
            if code == SH_ADD:
                use_add = a2 * a2 - w[(o.alpha2 + k) * L + j] * v2 * v2 > 0.0
                on = (a2 * xd > 0.0) if use_add else (v2 * xd > 0.0)
            elif code == ADD:
                on = a2 * xd > 0.0
            else:
                on = (v2 * xd > 0.0) | (code == CONSTANT)
            vmax = w[(o.dmp + 9 * k + 8) * L + j]
            vc = min(max(w[o.von * L + j], 0.0), vmax)
            w[(o.cmd + k) * L + j] = vc if on else 0.0
            w[(o.fc + k) * L + j] = 0.0
    if not (hook or lqr or modal):
        return
    for k in range(m):
        if hook:  # the body force -c_sky v2, the wheel force -c_gnd v1, where dissipative
            for j in range(L):
                v2, _, v1, xd = _corner_channels(dims, w, o, j, k, False)
                sky = w[(o.csky + k) * L + j] * v2 if v2 * xd > 0.0 else 0.0
                gnd = -w[(o.cgnd + k) * L + j] * v1 if -v1 * xd > 0.0 else 0.0
                bl = w[o.blend * L + j]
                fh = bl * sky + (1.0 - bl) * gnd
                w[(o.fc + k) * L + j] = fh if w[o.code * L + j] == HOOK else w[(o.fc + k) * L + j]
        if lqr:  # -K [q - S d, q'], clipped to the dissipative set
            for j in range(L):
                acc = 0.0
                for i in range(n):
                    xi = w[(o.q + i) * L + j]
                    for c in range(m):
                        xi -= w[(o.ss + i * m + c) * L + j] * d[c]
                    acc += w[(o.kk + k * 2 * n + i) * L + j] * xi
                for i in range(n):
                    acc += w[(o.kk + k * 2 * n + n + i) * L + j] * w[(o.u + i) * L + j]
                fl = -acc
                fl = fl if fl * w[(o.xd + k) * L + j] > 0.0 else 0.0
                w[(o.fc + k) * L + j] = fl if w[o.code * L + j] == LQR else w[(o.fc + k) * L + j]
        if modal:  # P (c * q_body'), clipped to the dissipative set
            for j in range(L):
                fm = 0.0
                for b in range(nb):
                    fm += w[(o.pp + k * nb + b) * L + j] * (w[(o.cmod + b) * L + j]
                                                             * w[(o.u + b) * L + j])  # fmt: skip
                fm = fm if fm * w[(o.xd + k) * L + j] > 0.0 else 0.0
                w[(o.fc + k) * L + j] = fm if w[o.code * L + j] == MODAL else w[(o.fc + k) * L + j]
    for k in range(m):
        for j in range(L):
            code, fc, xd = w[o.code * L + j], w[(o.fc + k) * L + j], w[(o.xd + k) * L + j]
            zh, axd = w[(o.zh + k) * L + j], abs(xd)
            mo = o.model * L + j
            s1, a0 = w[mo + 2 * L], w[mo + 5 * L]
            f0 = w[mo] * zh - s1 * a0 * axd * zh + (s1 + w[mo + 3 * L]) * xd  # (34): f0 + den v
            den = w[mo + L] * zh + w[mo + 4 * L] * xd
            mv = w[o.mvmax * L + j]
            if abs(den) > 1e-12:
                vv = (fc - f0) / den
            else:
                vv = mv if (fc - f0) * den > 0.0 else 0.0
            vv = 0.0 if not vv > 0.0 else (mv if vv > mv else vv)
            vmax = w[(o.dmp + 9 * k + 8) * L + j]
            vv = vmax if vv > vmax else vv  # the amplifier
            w[(o.cmd + k) * L + j] = vv if code >= HOOK else w[(o.cmd + k) * L + j]
            w[(o.argo + k) * L + j] = a0 * axd * hc
    decay_rows(w, o.argo * L, o.deco * L, m * L)
    for k in range(m):
        for j in range(L):  # (17) over the period, exactly (z^ kept where x' = 0)
            xd = w[(o.xd + k) * L + j]
            zh, za = w[(o.zh + k) * L + j], w[o.mza * L + j]
            zs = za if xd > 0.0 else -za
            zn = zs + (zh - zs) * w[(o.deco + k) * L + j] if xd != 0.0 else zh
            w[(o.zh + k) * L + j] = zn if w[o.code * L + j] >= HOOK else zh


@njit(inline="always", **_KW)
def _inside(dims, w, o, d, bounds):
    """Whether every lane not yet failed is surely within the engine's bounds: finite, and if
    ``bounds`` the velocities, the strokes and the tyre deflections (the comparisons of
    :func:`~semiactive.sim.failures.classify_state`), in one pass that vectorises."""
    nb, m = len(dims.b), len(dims.m)
    n = nb + m
    L = LANES
    ok = True
    for j in range(L):
        good = w[o.st * L + j] != Outcome.SUCCESS.value
        fine = True
        for i in range(n):
            qi, ui = w[(o.q + i) * L + j], w[(o.u + i) * L + j]
            fine &= (abs(qi) < np.inf) & (abs(ui) < np.inf)
            if bounds:
                fine &= abs(ui) <= w[(o.vel + i) * L + j]
        if bounds:
            for k in range(m):
                qw = w[(o.q + nb + k) * L + j]
                sx = -qw
                for b in range(nb):
                    sx += w[(o.hb + b * m + k) * L + j] * w[(o.q + b) * L + j]
                fine &= (abs(sx) <= STROKE_BOUND) & (abs(qw - d[k]) <= TYRE_DEFLECTION_BOUND)
        ok &= good | fine
    return ok


@njit(inline="always", **_KW)
def _check(dims, w, o, d, k, bounds):
    """The engine's state checks for every lane not yet failed, classified as the engine does
    (:func:`~semiactive.sim.failures.classify_state`): the bounds if ``bounds``, else only a
    non-finite state."""
    nb, m = len(dims.b), len(dims.m)
    n = nb + m
    L = LANES
    q, u, vel = np.empty(n), np.empty(n), np.empty(n)
    stroke, tyre = np.empty(m), np.empty(m)
    for j in range(L):
        if w[o.st * L + j] != Outcome.SUCCESS.value:
            continue
        for i in range(n):
            q[i], u[i], vel[i] = w[(o.q + i) * L + j], w[(o.u + i) * L + j], \
                w[(o.vel + i) * L + j]  # fmt: skip
        if not bounds and np.all(np.isfinite(q)) and np.all(np.isfinite(u)):
            continue
        for c in range(m):
            stroke[c], tyre[c] = _stroke(dims, w, o, j, c, q), q[nb + c] - d[c]
        code, where, value = classify_state(q, u, stroke, tyre, vel)
        if code != Outcome.SUCCESS.value:
            w[o.st * L + j], w[(o.st + 1) * L + j] = code, k
            w[(o.st + 2) * L + j], w[(o.st + 3) * L + j] = where, value


@njit(inline="always", **_KW)
def _z_half(dims, w, o, j, z):
    """(3) over half a step with every ``x'`` (the rows ``xd``) frozen, exactly, with the
    decays ``dec`` (``z`` unchanged where ``x' = 0``)."""
    L = LANES
    for k in range(len(dims.m)):
        xd = w[(o.xd + k) * L + j]
        za = w[(o.dmp + 9 * k + 6) * L + j]
        zs = za if xd > 0.0 else (-za if xd < 0.0 else 0.0)
        dec = w[(o.dec + k) * L + j] if xd != 0.0 else 1.0
        z[k] = zs + (z[k] - zs) * dec


@njit(inline="always", **_KW)
def _voltage_terms(dims, w, o, j, kz, cv):
    """``kz = sigma_a + sigma_0 v`` and ``cv = sigma_2 + sigma_b v`` of every damper of lane
    ``j`` at the voltage it holds."""
    L = LANES
    for k in range(len(dims.m)):
        row = (o.dmp + 9 * k) * L + j
        v = w[(o.v + k) * L + j]
        kz[k] = w[row] + w[row + L] * v
        cv[k] = w[row + 3 * L] + w[row + 4 * L] * v


@njit(inline="always", **_KW)
def _block(dims, p, po, road, dt, n_steps, n_ctrl, n_delay, bnd, wi, out, status):
    """Up to :data:`LANES` runs (rows ``p`` of :func:`run_layout`, offsets ``po``) of
    ``n_steps`` steps on ``road`` (``road[c, i]``: input ``c`` at half step ``i``); the control
    loop, windows (``bnd``, ``wi``), ``out`` and ``status`` as in
    :func:`semiactive.sim.batch.run_batch_kernel`."""
    nb, m = len(dims.b), len(dims.m)
    n = nb + m
    L = LANES
    o = _rows(nb, m)
    nbd = bnd.shape[0]
    seg = np.zeros((nbd, N_CHANNELS, L))
    pt = np.zeros((nbd, N_CHANNELS, L))
    w = np.zeros(o.size * L)
    h, hh = dt, 0.5 * dt
    _load(dims, p, po, w, o, hh)
    accel, hook, lqr, modal = False, False, False, False  # whether a lane runs such a law
    for j in range(L):
        code = w[o.code * L + j]
        accel |= (code == ADD) | (code == SH_ADD)
        hook |= code == HOOK
        lqr |= code == LQR
        modal |= code == MODAL
    hc = n_ctrl * dt
    ring = np.zeros((n_delay // n_ctrl + 1, m * L))  # the commands on their way
    n_ring = ring.shape[0]
    q, u, yq = stack_like(dims.n), stack_like(dims.n), stack_like(dims.n)
    y2, y3, y4 = stack_like(dims.n), stack_like(dims.n), stack_like(dims.n)
    k1, k2, k3 = stack_like(dims.n), stack_like(dims.n), stack_like(dims.n)
    k4, a = stack_like(dims.n), stack_like(dims.n)
    z, kz, cv, f = stack_like(dims.m), stack_like(dims.m), stack_like(dims.m), stack_like(dims.m)
    x, xd, fs = stack_like(dims.m), stack_like(dims.m), stack_like(dims.m)
    d0, dm, de = stack_like(dims.m), stack_like(dims.m), stack_like(dims.m)
    next_dec, next_arr, row_out, row_in = 0, n_delay, 0, 0
    ib, cur = 0, -1
    ed, cnt = 0.0, 0.0  # the road's channels are the same in every lane
    for k in range(n_steps + 1):
        for c in range(m):
            d0[c] = road[c, 2 * k]
        boundary = ib < nbd and k == bnd[ib]
        if boundary:
            if cur >= 0:
                close_segment(seg, cur, ed, cnt, w, o.e * L)
            ed, cnt = 0.0, 0.0
            for i in range(6 * L):
                w[o.e * L + i] = 0.0
        if k == next_dec:  # the controller: at once, or into the ring
            next_dec += n_ctrl
            if accel:  # the body accelerometers, with the voltages now at the dampers
                for j in range(L):
                    for i in range(n):
                        q[i], u[i] = w[(o.q + i) * L + j], w[(o.u + i) * L + j]
                    for c in range(m):
                        z[c] = w[(o.z + c) * L + j]
                    _voltage_terms(dims, w, o, j, kz, cv)
                    _stage(dims, w, j, o, q, u, d0, z, kz, cv, a, f, x, xd, fs)
                    for b in range(nb):
                        w[(o.ab + b) * L + j] = a[b]
            _decide(dims, w, o, d0, hc, accel, hook, lqr, modal)
            for i in range(m * L):
                if n_delay == 0:
                    w[o.v * L + i] = w[o.cmd * L + i]
                else:
                    ring[row_out, i] = w[o.cmd * L + i]
            row_out = 0 if row_out + 1 == n_ring else row_out + 1
        if n_delay > 0 and k == next_arr:  # a command arriving at the dampers
            next_arr += n_ctrl
            for i in range(m * L):
                w[o.v * L + i] = ring[row_in, i]
            row_in = 0 if row_in + 1 == n_ring else row_in + 1
        for j in range(L):  # the outputs of (1)-(2), the index channels
            for i in range(n):
                q[i], u[i] = w[(o.q + i) * L + j], w[(o.u + i) * L + j]
            for c in range(m):
                z[c] = w[(o.z + c) * L + j]
            _voltage_terms(dims, w, o, j, kz, cv)
            _stage(dims, w, j, o, q, u, d0, z, kz, cv, a, f, x, xd, fs)
            s2, w2, v2, fw = 0.0, 0.0, 0.0, 0.0
            for c in range(m):
                vc = w[(o.v + c) * L + j]
                s2 += x[c] * x[c]
                w2 += q[nb + c] * q[nb + c]
                v2 += vc * vc
                fw = max(fw, abs(f[c]) * w[(o.iw + c) * L + j])
            ch = (q[0] * q[0], s2 / m, w2 / m, a[0] * a[0], v2 / m, fw)
            for c in range(5):
                w[(o.e + c) * L + j] += ch[c]
            w[(o.e + 5) * L + j] = max(w[(o.e + 5) * L + j], fw)
            for c in range(6):
                w[(o.ch + c) * L + j] = ch[c]
        d2 = 0.0
        for c in range(m):
            d2 += d0[c] * d0[c]
        ed += d2 / m
        cnt += 1.0
        if boundary:
            keep_boundary(pt, ib, d2 / m, w, o.ch * L)
            cur = ib
            ib += 1
        every = k % CHECK_EVERY == 0  # the bounds as the engine (NaN at every step)
        if not _inside(dims, w, o, d0, every):
            _check(dims, w, o, d0, k, every)
        if k == n_steps:
            if cur >= 0:
                close_segment(seg, cur, ed, cnt, w, o.e * L)
            break
        # 1. half step of z (exact); 2. RK4 of (1) with z frozen; 3. half step of z
        if k == 0:  # later, the last step's second half step left exp(-a0 |x'| dt/2) here
            for c in range(m):
                for j in range(L):
                    w[(o.arg + c) * L + j] = w[(o.dmp + 9 * c + 7) * L + j] * abs(
                        w[(o.xd + c) * L + j]
                    )
            decay_rows(w, o.arg * L, o.dec * L, m * L)
        for c in range(m):
            dm[c], de[c] = road[c, 2 * k + 1], road[c, 2 * k + 2]
        for j in range(L):
            for i in range(n):
                q[i], u[i] = w[(o.q + i) * L + j], w[(o.u + i) * L + j]
            for c in range(m):
                z[c] = w[(o.z + c) * L + j]
            _z_half(dims, w, o, j, z)
            _voltage_terms(dims, w, o, j, kz, cv)
            _stage(dims, w, j, o, q, u, d0, z, kz, cv, k1, f, x, xd, fs)
            for i in range(n):
                yq[i], y2[i] = q[i] + hh * u[i], u[i] + hh * k1[i]
            _stage(dims, w, j, o, yq, y2, dm, z, kz, cv, k2, f, x, xd, fs)
            for i in range(n):
                yq[i], y3[i] = q[i] + hh * y2[i], u[i] + hh * k2[i]
            _stage(dims, w, j, o, yq, y3, dm, z, kz, cv, k3, f, x, xd, fs)
            for i in range(n):
                yq[i], y4[i] = q[i] + h * y3[i], u[i] + h * k3[i]
            _stage(dims, w, j, o, yq, y4, de, z, kz, cv, k4, f, x, xd, fs)
            for i in range(n):
                q[i] += h / 6.0 * (u[i] + 2.0 * y2[i] + 2.0 * y3[i] + y4[i])
                u[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                w[(o.q + i) * L + j], w[(o.u + i) * L + j] = q[i], u[i]
            for c in range(m):  # the new rod velocities, for the second half step
                sv = _stroke(dims, w, o, j, c, u)
                w[(o.xd + c) * L + j] = sv
                w[(o.arg + c) * L + j] = w[(o.dmp + 9 * c + 7) * L + j] * abs(sv)
                w[(o.z + c) * L + j] = z[c]
        decay_rows(w, o.arg * L, o.dec * L, m * L)
        for j in range(L):
            for c in range(m):
                z[c] = w[(o.z + c) * L + j]
            _z_half(dims, w, o, j, z)
            for c in range(m):
                w[(o.z + c) * L + j] = z[c]
    for j in range(p.shape[0]):
        status[j, ST_OUTCOME], status[j, ST_STEP] = w[o.st * L + j], w[(o.st + 1) * L + j]
        status[j, ST_INDEX], status[j, ST_VALUE] = w[(o.st + 2) * L + j], w[(o.st + 3) * L + j]
    lane_indices(seg, pt, wi, p.shape[0], dt, out)


@njit_cached(nogil=True, **_KW)
def vehicle_batch_kernel(dims, params, po, road, dt, n, n_ctrl, n_delay, bnd, wi, out, status):
    """Every run of ``params`` (one :func:`run_layout` row each) on one road, in blocks of
    :data:`LANES`, on one core without the GIL (see :func:`_block`); specialised by numba per
    size of car (``dims``)."""
    for b in range((params.shape[0] + LANES - 1) // LANES):
        lo, hi = b * LANES, min((b + 1) * LANES, params.shape[0])
        _block(dims, params[lo:hi], po, road, dt, n, n_ctrl, n_delay, bnd, wi, out[lo:hi],
               status[lo:hi])  # fmt: skip


# -- the Python side: the car in corner form, one run's row, the driver -------------------------
@dataclass(frozen=True)
class CornerForm:
    """A car's (1) in corner form (:func:`corner_form`): ``hb`` (body coordinates x dampers),
    ``ks``, ``cs`` (dampers x dampers) [N/m, N s/m], ``kt`` per wheel [N/m], the diagonal
    masses ``mb`` (body) and ``mw`` (wheels) [kg, kg m^2]."""

    hb: np.ndarray
    ks: np.ndarray
    cs: np.ndarray
    kt: np.ndarray
    mb: np.ndarray
    mw: np.ndarray


def corner_form(vehicle: Vehicle) -> CornerForm:
    """``vehicle``'s (1) in corner form (module docstring), derived from its matrices.

    Raises
    ------
    InputError
        If the car is not of that form: a mass matrix that is not diagonal, coordinates not
        ordered ``[body, wheels]`` with wheel ``k`` under damper ``k`` and road input ``k``
        under wheel ``k``, or ``K``, ``C`` that are not ``Hb``-springs between the strokes plus
        the tyres (to 1e-12 of their largest entry).
    """
    M, C, K, H, Lr = vehicle.matrices()
    nb, m = len(vehicle.body_coordinates), vehicle.n_dampers
    n = nb + m
    layout_ok = (tuple(vehicle.body_coordinates) == tuple(range(nb))
                 and tuple(vehicle.wheel_coordinates) == tuple(range(nb, n))
                 and tuple(vehicle.wheel_inputs) == tuple(range(m)) and Lr.shape == (n, m)
                 and np.array_equal(H[nb:], -np.eye(m)))  # fmt: skip
    if not layout_ok or not np.array_equal(M, np.diag(np.diag(M))):
        raise InputError(
            f"the vehicle batch engine needs a car with a diagonal mass matrix and "
            f"coordinates [body, wheels], wheel k under damper k on road input k; "
            f"the {vehicle.name} car is not (run it with semiactive.simulate)"
        )
    kt = -np.diag(Lr[nb:])
    T = np.zeros((n, n))
    T[nb:, nb:] = np.diag(kt)
    ks, cs = (K - T)[nb:, nb:], C[nb:, nb:]
    for name, X, Y in (("K", K, H @ ks @ H.T + T), ("C", C, H @ cs @ H.T)):
        if not np.allclose(X, Y, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(X).max()))):
            raise InputError(f"the {vehicle.name} car's {name} is not springs between its "
                             "strokes and tyres (the vehicle batch engine's corner form); run "
                             "it with semiactive.simulate")  # fmt: skip
    if np.any(Lr[nb:] - np.diag(np.diag(Lr[nb:]))) or np.any(Lr[:nb]):
        raise InputError(f"the {vehicle.name} car's road acts other than through its tyres")
    diag = np.diag(M)
    return CornerForm(H[:nb].copy(), ks, cs, kt, diag[:nb].copy(), diag[nb:].copy())


_FORCE_LAWS = (HookController, LQRClipped, ModalSkyhook)


def vehicle_law(controller, vehicle: Vehicle) -> dict[str, object]:
    """The controller fields of :func:`run_layout` for ``controller`` driving ``vehicle``.

    The vehicle batch engine runs these controllers (of exactly these classes, built for this
    kind of car): :class:`~semiactive.control.controllers.Passive`,
    :class:`~semiactive.control.controllers.ConstantVoltage`,
    :class:`~semiactive.control.laws.SkyhookOnOff`, :class:`~semiactive.control.laws.ADD`,
    :class:`~semiactive.control.laws.SHADD`, :class:`~semiactive.control.laws.HookController`
    (``skyhook``, ``groundhook``, ``hybrid``), :class:`~semiactive.control.laws.ModalSkyhook`
    and :class:`~semiactive.control.laws.LQRClipped`.

    Raises
    ------
    InputError
        For any other controller, or one built for another kind of car (the message says
        why).
    """
    nb, m = len(vehicle.body_coordinates), vehicle.n_dampers
    n = nb + m
    zero = {k: 0.0 for k in ("voltage", "blend", "model_v_max")}
    law: dict[str, object] = {**zero, "alpha": np.zeros(m), "c_sky": np.zeros(m),
                              "c_gnd": np.zeros(m), "cb": np.zeros((m, nb)),
                              "K": np.zeros((m, 2 * n)), "S": np.zeros((n, m)),
                              "P": np.zeros((m, nb)), "c_modal": np.zeros(nb),
                              "model": np.zeros(_NL)}  # fmt: skip
    kind, name = type(controller), getattr(controller, "name", "?")
    if kind is Passive:
        return {**law, "controller": CONSTANT}
    if kind is ConstantVoltage:
        return {**law, "controller": CONSTANT, "voltage": controller.voltage}
    two_state = {SkyhookOnOff: SKYHOOK_ONOFF, AddLaw: ADD, SHADD: SH_ADD}
    if kind not in two_state and kind not in _FORCE_LAWS:
        raise InputError(f"the vehicle batch engine does not run {kind.__name__} ({name!r})")
    controller.check_vehicle(vehicle)
    law["cb"] = _body_points(controller.wiring, vehicle)
    if kind in two_state:
        return {
            **law,
            "controller": two_state[kind],
            "voltage": controller.v_on,
            "alpha": np.broadcast_to(getattr(controller, "alpha", 0.0), (m,)).copy(),
        }
    law.update(model=controller.damper.as_array(), model_v_max=controller.damper.v_max)
    if kind is HookController:
        law.update(controller=HOOK, blend=controller.alpha,
                   c_sky=np.broadcast_to(controller.c_sky, (m,)).copy(),
                   c_gnd=np.broadcast_to(controller.c_gnd, (m,)).copy())  # fmt: skip
    elif kind is ModalSkyhook:
        law.update(controller=MODAL, P=controller.distribution, c_modal=np.array(controller.gains))
        q_dot = vehicle.measurement_layout().offset("q_dot")
        if tuple(controller.body) != tuple(q_dot + b for b in range(nb)):
            raise InputError(f"{name!r} reads body velocities other than its car's")
    else:
        params = controller.params()  # the gain and the shift, checked by the law itself
        lay = lqr_layout(m, n, m, controller.wiring.size)
        law.update(controller=LQR, K=params[lay.slice("K")].reshape(m, 2 * n),
                   S=params[lay.slice("S")].reshape(n, m))  # fmt: skip
    return law


def _body_points(wiring, vehicle: Vehicle) -> np.ndarray:
    """``cb`` (dampers x body coordinates) of a law's corner wiring: corner ``k``'s body point
    velocity is ``cb[k] . q_body'`` and its accelerometer ``cb[k] . q_body''``; the wheel and rod
    velocities must be the corner's own (what the vehicle batch engine reads for them)."""
    lay = vehicle.measurement_layout()
    nb, m = len(vehicle.body_coordinates), vehicle.n_dampers
    qd, acc, sd = lay.offset("q_dot"), lay.offset("body_ddot"), lay.offset("stroke_dot")
    cb = np.zeros((m, nb))
    for k in range(m):
        for i, c in zip(wiring.index[k, C_X2D], wiring.coef[k, C_X2D], strict=True):
            if c != 0.0:
                cb[k, int(i) - qd] = c
        a2 = np.zeros(nb)
        for i, c in zip(wiring.index[k, C_A2], wiring.coef[k, C_A2], strict=True):
            if c != 0.0:
                a2[int(i) - acc] = c
        own = (wiring.index[k, C_X1D, 0] == qd + nb + k and wiring.index[k, C_XD, 0] == sd + k
               and wiring.coef[k, C_X1D, 0] == 1.0 and wiring.coef[k, C_XD, 0] == 1.0)  # fmt: skip
        if not own or not np.array_equal(a2, cb[k]):
            raise InputError(
                "the vehicle batch engine reads each corner's own wheel, rod "
                "velocity and body point; this law's wiring reads others"
            )
    return cb


def vehicle_runs_in_batch(controller, vehicle: Vehicle) -> bool:
    """Whether the vehicle batch engine runs ``controller`` on ``vehicle`` (:func:`vehicle_law`
    and :func:`corner_form`)."""
    try:
        corner_form(vehicle)
        vehicle_law(controller, vehicle)
    except InputError:
        return False
    return True


def vehicle_run_row(vehicle: Vehicle, dampers, controller) -> np.ndarray:
    """One :func:`run_layout` row: a car in corner form, one lag-free
    :class:`~semiactive.models.dampers.ModifiedLuGre` for every damper or one per damper, and a
    controller the vehicle batch engine runs (:func:`vehicle_law`; ``InputError`` else)."""
    cf = corner_form(vehicle)
    m = vehicle.n_dampers
    ds = tuple(dampers) if isinstance(dampers, list | tuple) else (dampers,) * m
    if len(ds) != m or any(type(d) is not ModifiedLuGre or d.coil_tau != 0.0 for d in ds):
        raise InputError(f"the vehicle batch engine needs {m} lag-free modified LuGre dampers")
    return run_layout(len(vehicle.body_coordinates), m).pack(
        hb=cf.hb, ks=cf.ks, cs=cf.cs, kt=cf.kt, imb=1.0 / cf.mb, imw=1.0 / cf.mw,
        corner=vehicle.corner_loads(), vel_max=vehicle.velocity_bounds(),
        damper=np.concatenate([d.as_array() for d in ds]), v_max=[d.v_max for d in ds],
        **vehicle_law(controller, vehicle))  # fmt: skip


def dims_of(vehicle: Vehicle) -> Dims:
    """The compile-time sizes of ``vehicle`` (:data:`Dims`)."""
    nb, m = len(vehicle.body_coordinates), vehicle.n_dampers
    z = (0.0,)
    return Dims(z * nb, z * m, z * (nb + m))


def run_vehicle_batch(vehicle: Vehicle, params: np.ndarray, road_samples: np.ndarray,
                      dt: float, windows: dict[str, tuple[int, int]], parallel: bool = True,
                      road_of_run: np.ndarray | None = None, n_ctrl: int = 1,
                      n_delay: int = 0) -> BatchResult:  # fmt: skip
    """Run every row of ``params`` (:func:`vehicle_run_row` of cars of ``vehicle``'s kind) from
    rest on one set of road inputs, or each on one of several.

    Parameters
    ----------
    vehicle : Vehicle
        The kind of car (its sizes; each row holds its own car's parameters).
    params : ndarray, shape (runs, run_layout(nb, m).size)
    road_samples : ndarray, shape (inputs, 2 n + 1) or (sets, inputs, 2 n + 1)
        Every road input [m] (:func:`~semiactive.models.roads.road_inputs_at`) at every half
        step, ``t = i dt / 2``; several sets: one per row of the first axis (a car with another
        wheelbase or speed has other rear inputs).
    dt, windows, parallel, road_of_run, n_ctrl, n_delay
        As :func:`semiactive.sim.batch.run_batch`.

    Returns
    -------
    BatchResult
    """
    dims = dims_of(vehicle)
    lay = run_layout(len(dims.b), len(dims.m))
    params = np.ascontiguousarray(params, dtype=float)
    if params.ndim != 2 or params.shape[1] != lay.size:
        raise ValueError(f"params must have shape (runs, {lay.size}), got {params.shape}")
    roads = np.asarray(road_samples, dtype=float)
    one = roads.ndim == 2
    roads = roads[None] if one else roads
    if roads.ndim != 3 or roads.shape[1] != len(dims.m):
        raise ValueError(f"road_samples must hold the {len(dims.m)} road inputs of the "
                         f"{vehicle.name} car, got shape {np.shape(road_samples)}")  # fmt: skip
    po = np.array([lay.offset(k) for k in lay.sizes], dtype=np.int64)

    def kernel(p, road, n, bnd, wi, o, st):
        vehicle_batch_kernel(dims, p, po, road, dt, n, n_ctrl, n_delay, bnd, wi, o, st)

    return run_lanes(kernel, params, roads, one, road_of_run, dt, windows, parallel, n_ctrl,
                     n_delay, vehicle)  # fmt: skip


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel for the half and the full car."""
    for car in (HalfCar(), FullCar()):
        m = car.n_dampers
        row = vehicle_run_row(car, default_damper(), Passive())
        run_vehicle_batch(car, row[None], np.zeros((m, 5)), 1e-4, {"all": (0, 2)},
                          parallel=False)  # fmt: skip
