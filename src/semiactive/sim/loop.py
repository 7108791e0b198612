"""The engine's compiled loop: one chunk of steps of the split scheme (see
:mod:`semiactive.sim.engine` for the scheme), specialised by numba per vehicle size, damper models
and controller kernel (:mod:`semiactive.sim.dispatch` compiles and caches it).

Its arguments are named by :class:`ChunkArgs` (in the order :func:`run_chunk` takes them) and
its compile-time sizes by :class:`Dims`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from semiactive.control.controllers import controller_step
from semiactive.core.errors import Outcome
from semiactive.core.jit import FASTMATH, stack_like
from semiactive.core.layout import Layout
from semiactive.models.damper_formulas import MAX_DAMPER_STATE
from semiactive.models.damper_kernels import damper_force, damper_update
from semiactive.models.vehicles import STROKE_BOUND, TYRE_DEFLECTION_BOUND
from semiactive.sim.failures import ST_INDEX, ST_OUTCOME, ST_STEP, ST_VALUE, classify_state

__all__ = ["ACC", "CHECK_EVERY", "ChunkArgs", "Dims", "TRAPEZOID", "run_chunk"]

CHECK_EVERY = 8
"""The state is checked against the vehicle's bounds every this many steps (a power of two);
NaN and infinity are caught at every step. A diverging run is therefore stopped within 8 steps
of leaving its bounds (0.8 ms at dt = 1e-4 s), and the time reported is the check's."""

_NS = MAX_DAMPER_STATE
ACC = Layout(d2=1, body2=1, stroke2=1, wheel2=1, acc2=1, v2=1, count=1, force_ratio_max=1)
"""Per-step index channels the compiled loop sums (the last: takes the maximum) over each
segment between window boundaries (see :func:`semiactive.sim.results.window_indices`)."""
_D2, _BODY2, _STROKE2, _WHEEL2, _ACC2, _V2, _COUNT, _FMAX = (ACC.offset(n) for n in ACC.sizes)
_N_SUMMED = _FMAX  # the channels before force_ratio_max are sums
_NACC = ACC.size
_ACC_ZEROS = (0.0,) * _NACC
TRAPEZOID = 4
"""The first channels (d2, body2, stroke2, wheel2) are L2 norms by the trapezoidal rule: their
values at the windows' end steps are kept too."""


class Dims(NamedTuple):
    """Tuples of zeros whose lengths are the compile-time sizes of :func:`run_chunk` (so that its
    working arrays live on the stack with a fixed length)."""

    n: tuple  # coordinates
    r: tuple  # road inputs
    m: tuple  # dampers
    slots: tuple  # damper-state slots (MAX_DAMPER_STATE per damper)
    nn: tuple  # n * n (Aq, Au)
    nr: tuple  # n * r (Bd)
    nm: tuple  # n * m (Bf, Ht)
    meas: tuple  # the measurements
    rec: tuple  # the controller's records
    coil: tuple  # one element if any damper has a coil lag, none otherwise
    noise: tuple  # one element if the sensors are noisy, none otherwise


class ChunkArgs(NamedTuple):
    """The arguments of :func:`run_chunk`, by name, in its order (see its docstring)."""

    dims: Dims
    dampers: tuple
    k_start: int
    n_adv: int
    final: bool
    h: float
    Aq: np.ndarray
    Au: np.ndarray
    Bf: np.ndarray
    Bd: np.ndarray
    Ht: np.ndarray
    body: np.ndarray
    wheel: np.ndarray
    wheel_road: np.ndarray
    vel_max: np.ndarray
    vmax: np.ndarray
    coil: np.ndarray
    ctrl: object
    cp: np.ndarray
    cs: np.ndarray
    road: np.ndarray
    q_io: np.ndarray
    u_io: np.ndarray
    s_io: np.ndarray
    veff_io: np.ndarray
    bounds: np.ndarray
    seg: np.ndarray
    specials: np.ndarray
    spec: np.ndarray
    corner: np.ndarray
    cursor: np.ndarray
    stride: int
    row0: int
    rec_mask: np.ndarray
    out: np.ndarray
    crec: np.ndarray
    status: np.ndarray
    noise: np.ndarray
    n_ctrl: int
    n_delay: int
    hold: np.ndarray
    crow_io: np.ndarray


@njit(error_model="numpy", fastmath=FASTMATH)
def _accelerations(dims, dampers, yq, yu, road, col, AQ, AU, BF, BD, HT, S, veff, f, out):
    """``out = q''`` of (1) at ``(yq, yu)`` with the damper states ``S`` frozen, the road
    column ``col`` and the effective voltages ``veff``; ``f`` receives the damper forces.
    ``AQ, AU, BF, BD, HT`` are the (flattened, row-major) matrices of :func:`_run_chunk`."""
    n, r, m = len(dims.n), len(dims.r), len(dampers)
    for i in range(n):
        g = 0.0
        for c in range(n):
            g += AQ[i * n + c] * yq[c] + AU[i * n + c] * yu[c]
        for c in range(r):
            g += BD[i * r + c] * road[c, col]
        out[i] = g
    for j in range(m):
        sx = 0.0
        sv = 0.0
        for i in range(n):
            sx += HT[j * n + i] * yq[i]
            sv += HT[j * n + i] * yu[i]
        fj = damper_force(dampers, j, S, _NS * j, sx, sv, veff[j])
        f[j] = fj
        for i in range(n):
            out[i] += BF[i * m + j] * fj


@njit(error_model="numpy")
def _classify(q, u, x, road, c0, wheel, wheel_road, vel_max, k, status):
    """``status`` (:data:`~semiactive.sim.failures.STATUS`) of the state at step ``k`` that failed
    the loop's checks, by :func:`~semiactive.sim.failures.classify_state` (strokes ``x``, the tyre
    deflections from the wheel rows of ``q`` and the road column ``c0``)."""
    tyre = np.empty(wheel.shape[0])
    for w in range(wheel.shape[0]):
        dw = 0.0
        for i in range(q.shape[0]):
            dw += wheel[w, i] * q[i]
        for i in range(road.shape[0]):
            dw -= wheel_road[w, i] * road[i, c0]
        tyre[w] = dw
    code, where, value = classify_state(q, u, x, tyre, vel_max)
    if code == Outcome.SUCCESS.value:  # the loop's checks and classify_state test the same
        code, where, value = Outcome.NONFINITE_STATE.value, 0, np.nan  # values: never reached;
        # a stopped run must not pass for a success
    status[ST_OUTCOME], status[ST_STEP], status[ST_INDEX], status[ST_VALUE] = code, k, where, value


def run_chunk(dims, dampers, k_start, n_adv, final, h,
               Aq, Au, Bf, Bd, Ht, body, wheel, wheel_road, vel_max, vmax, coil,
               ctrl, cp, cs, road, q_io, u_io, s_io, veff_io,
               bounds, seg, specials, spec, corner, cursor,
               stride, row0, rec_mask, out, crec, status, noise,
               n_ctrl, n_delay, hold, crow_io):  # fmt: skip
    """Integrate steps ``k_start .. k_start + n_adv`` (compiled per signature by
    :func:`semiactive.sim.dispatch.compiled_chunk`; arrays and scalars only).

    ``dims`` = tuples of zeros whose lengths are the sizes (coordinates ``n``, road inputs
    ``r``, dampers ``m``, damper-state slots, ``n*n, n*r, n*m`` for the matrices, the
    measurements and the controller's records; then one element if any damper has a coil lag,
    none otherwise; then one element if the sensors are noisy), so that every working array
    lives on the stack with a compile-time length and, indexed only by constants, in
    registers, and the coil and noise code is compiled only where it is used.
    ``dampers`` = the dampers' kernel parameters; ``ctrl`` = the controller's kernel token,
    ``cp`` and ``cs`` its parameters and state; ``Aq = -M^-1 K``,
    ``Au = -M^-1 C``, ``Bf = -M^-1 H``, ``Bd = -M^-1 L``, ``Ht = H^T`` (flattened row-major,
    copied onto the stack by plain loops: an inlined helper costs a second of compilation per
    combination); ``body`` (rows: body
    coordinates), ``wheel`` (rows: wheels) and ``wheel_road`` (the road input under each wheel)
    are 0/1 selection matrices; ``road[i, j]`` = road input ``i`` at ``(2 k_start + j) h / 2``;
    ``*_io`` = the state, read at the start and written back at the end.

    Indices: ``bounds`` are the steps where the set of open windows changes; segment ``s``
    (steps ``bounds[s] <= k < bounds[s+1]``) accumulates into ``seg[s]`` the sums of the
    per-step channels (:data:`ACC`); at the window ends ``specials`` the trapezoid channels
    are kept in ``spec``; ``cursor`` = [current segment + 1, next special] across chunks.

    A sample is recorded (into ``out`` and ``crec`` from row ``row0``; damper-state slots where
    ``rec_mask`` is 1) at every ``k`` divisible by ``stride``. Returns the number of rows
    recorded; ``status = [outcome, k, index, value]`` of the first failure.

    The control loop: the controller decides at the steps ``k`` divisible by ``n_ctrl`` (its
    period ``n_ctrl h``; it is called with the decision's index ``k // n_ctrl`` and that
    period), and its clipped command reaches the damper ``n_delay`` steps later, held until
    the next one arrives (zero-order hold). ``hold`` = the commands on their way (rows
    ``0 .. L-1``, decision ``i`` in row ``i % L``, ``L = n_delay // n_ctrl + 1``) and, last
    row, the command the damper holds; ``crow_io`` = the controller's record row, held
    between decisions. Both carry over between chunks.
    """
    n, r, m = len(dims.n), len(dims.r), len(dampers)
    nb, nwh = body.shape[0], wheel.shape[0]
    nrec = len(dims.rec)
    AQ, AU = stack_like(dims.nn), stack_like(dims.nn)
    BD, BF, HT = stack_like(dims.nr), stack_like(dims.nm), stack_like(dims.nm)
    q, u = stack_like(dims.n), stack_like(dims.n)
    for i in range(len(dims.nn)):
        AQ[i], AU[i] = Aq[i], Au[i]
    for i in range(len(dims.nr)):
        BD[i] = Bd[i]
    for i in range(len(dims.nm)):
        BF[i], HT[i] = Bf[i], Ht[i]
    for i in range(n):
        q[i], u[i] = q_io[i], u_io[i]
    yq = stack_like(dims.n)
    y2 = stack_like(dims.n)
    y3 = stack_like(dims.n)
    y4 = stack_like(dims.n)
    k1 = stack_like(dims.n)
    k2 = stack_like(dims.n)
    k3 = stack_like(dims.n)
    k4 = stack_like(dims.n)
    a = stack_like(dims.n)
    f = stack_like(dims.m)
    x = stack_like(dims.m)
    xd = stack_like(dims.m)
    vc = stack_like(dims.m)
    veff = stack_like(dims.m)
    for i in range(len(dims.m)):
        veff[i] = veff_io[i]
    S = stack_like(dims.slots)
    for i in range(len(dims.slots)):
        S[i] = s_io[i]
    acc = stack_like(_ACC_ZEROS)
    lagged = len(dims.coil) > 0
    noisy = len(dims.noise) > 0
    nmeas = len(dims.meas)
    n_ring = hold.shape[0] - 1
    hc = n_ctrl * h
    # the next decision and the next arrival at the damper, and their rows of the ring
    next_dec = (k_start + n_ctrl - 1) // n_ctrl * n_ctrl
    row_out = (next_dec // n_ctrl) % n_ring
    next_arr = n_delay
    if k_start > n_delay:
        next_arr += (k_start - n_delay + n_ctrl - 1) // n_ctrl * n_ctrl
    row_in = ((next_arr - n_delay) // n_ctrl) % n_ring
    for j in range(m):
        vc[j] = hold[n_ring, j]
    meas = stack_like(dims.meas)
    vcmd = stack_like(dims.m)
    crow = stack_like(dims.rec)
    for i in range(nrec):
        crow[i] = crow_io[i]
    hh = 0.5 * h
    nrow = 0
    next_rec = ((k_start + stride - 1) // stride) * stride
    n_loop = n_adv + 1 if final else n_adv
    ib, isp = cursor[0], cursor[1]
    nbd, nsp = bounds.shape[0], specials.shape[0]
    next_b = bounds[ib] if ib < nbd else -1
    next_s = specials[isp] if isp < nsp else -1
    for i in range(_NACC):
        acc[i] = 0.0
    for kk in range(n_loop):
        k = k_start + kk
        t = k * h
        c0 = 2 * kk
        # -- strokes, and the divergence checks of the state at t_k: NaN and infinity at every
        #    step, the bounds every CHECK_EVERY steps (branch-free; _classify names the failure)
        ok = True  # one comparison an element: fast-math may reassociate a sum, not these
        for i in range(n):
            ok &= (abs(q[i]) < np.inf) & (abs(u[i]) < np.inf)
        bounds_now = (k & (CHECK_EVERY - 1)) == 0
        for j in range(m):
            sx = 0.0
            sv = 0.0
            for i in range(n):
                sx += HT[j * n + i] * q[i]
                sv += HT[j * n + i] * u[i]
            x[j] = sx
            xd[j] = sv
        if bounds_now:
            for i in range(n):
                ok &= abs(u[i]) <= vel_max[i]
            for j in range(m):
                ok &= abs(x[j]) <= STROKE_BOUND
            for w in range(nwh):
                dw = 0.0
                for i in range(n):
                    dw += wheel[w, i] * q[i]
                for i in range(r):
                    dw -= wheel_road[w, i] * road[i, c0]
                ok &= abs(dw) <= TYRE_DEFLECTION_BOUND
        if not ok:
            if status[ST_OUTCOME] == Outcome.SUCCESS.value:
                # heap copies: a stack array passed to a call could not stay in registers
                qh, uh, xh = np.empty(n), np.empty(n), np.empty(m)
                for i in range(n):
                    qh[i], uh[i] = q[i], u[i]
                for j in range(m):
                    xh[j] = x[j]
                _classify(qh, uh, xh, road, c0, wheel, wheel_road, vel_max, k, status)
            break
        # -- at a decision: the measurements (what the sensors read at t_k: the force and the
        #    accelerations with the voltages acting) and the controller's command, on its way
        if k == next_dec:
            next_dec += n_ctrl
            _accelerations(dims, dampers, q, u, road, c0, AQ, AU, BF, BD, HT, S, veff, f, a)
            for i in range(n):
                meas[i] = q[i]
                meas[n + i] = u[i]
            for i in range(r):
                meas[2 * n + i] = road[i, c0]
            for j in range(m):
                meas[2 * n + r + j] = x[j]
                meas[2 * n + r + m + j] = xd[j]
                meas[2 * n + r + 2 * m + j] = f[j]
            for b in range(nb):
                ab = 0.0
                for i in range(n):
                    ab += body[b, i] * a[i]
                meas[2 * n + r + 3 * m + b] = ab
            for w in range(nwh):  # the wheel accelerometers
                aw = 0.0
                for i in range(n):
                    aw += wheel[w, i] * a[i]
                meas[2 * n + r + 3 * m + nb + w] = aw
            if noisy:  # what noisy sensors read: white Gaussian, standard deviation noise[i]
                for i in range(nmeas):  # (one draw per noisy sensor, in the layout's order)
                    if noise[i] > 0.0:
                        meas[i] += noise[i] * np.random.standard_normal()  # noqa: NPY002
            controller_step(ctrl, k // n_ctrl, t, hc, meas, cp, cs, vcmd, crow)
            for j in range(m):
                vj = vcmd[j]
                if not abs(vj) < np.inf:  # the first failure is kept; NaN then stops the run
                    if status[ST_OUTCOME] == Outcome.SUCCESS.value:
                        status[ST_OUTCOME], status[ST_STEP] = Outcome.NONFINITE_COMMAND.value, k
                        status[ST_INDEX], status[ST_VALUE] = j, vj
                    vj = np.nan
                elif not vj > 0.0:
                    vj = 0.0
                elif vj > vmax[j]:
                    vj = vmax[j]
                if n_delay == 0:  # at once
                    vc[j] = vj
                    if not lagged:
                        veff[j] = vj
                    elif coil[j] == 0.0:
                        veff[j] = vj
                else:
                    hold[row_out, j] = vj
            row_out = 0 if row_out + 1 == n_ring else row_out + 1
        # -- a command arriving at the damper, n_delay > 0 steps after its decision
        if n_delay > 0 and k == next_arr:
            next_arr += n_ctrl
            for j in range(m):
                vj = hold[row_in, j]
                vc[j] = vj
                if not lagged:
                    veff[j] = vj
                elif coil[j] == 0.0:
                    veff[j] = vj
            row_in = 0 if row_in + 1 == n_ring else row_in + 1
        # -- forces, accelerations, index channels and the record at t_k
        _accelerations(dims, dampers, q, u, road, c0, AQ, AU, BF, BD, HT, S, veff, f, a)
        if k == next_b:  # a window opens or closes: close the current segment
            if ib > 0:
                for i in range(_N_SUMMED):
                    seg[ib - 1, i] += acc[i]
                if acc[_FMAX] > seg[ib - 1, _FMAX]:
                    seg[ib - 1, _FMAX] = acc[_FMAX]
            for i in range(_NACC):
                acc[i] = 0.0
            ib += 1
            next_b = bounds[ib] if ib < nbd else -1
        d2 = 0.0
        for i in range(r):
            d2 += road[i, c0] * road[i, c0]
        s2 = 0.0
        v2 = 0.0
        fw = 0.0
        for j in range(m):
            s2 += x[j] * x[j]
            v2 += vc[j] * vc[j]
            fr = abs(f[j]) / corner[j]
            if fr > fw:
                fw = fr
        w2 = 0.0
        for w in range(nwh):
            qw = 0.0
            for i in range(n):
                qw += wheel[w, i] * q[i]
            w2 += qw * qw
        qb = 0.0
        ab = 0.0
        for i in range(n):
            qb += body[0, i] * q[i]
            ab += body[0, i] * a[i]
        d2 /= r
        s2 /= m
        v2 /= m
        w2 /= nwh
        acc[_D2] += d2
        acc[_BODY2] += qb * qb
        acc[_STROKE2] += s2
        acc[_WHEEL2] += w2
        acc[_ACC2] += ab * ab
        acc[_V2] += v2
        acc[_COUNT] += 1.0
        if fw > acc[_FMAX]:
            acc[_FMAX] = fw
        while k == next_s:  # a window's first or last step: keep its trapezoid channels
            spec[isp, _D2] = d2
            spec[isp, _BODY2] = qb * qb
            spec[isp, _STROKE2] = s2
            spec[isp, _WHEEL2] = w2
            isp += 1
            next_s = specials[isp] if isp < nsp else -1
        if k == next_rec:
            row = row0 + nrow
            out[row, 0] = t
            for i in range(r):
                out[row, 1 + i] = road[i, c0]
            base = 1 + r
            for i in range(n):
                out[row, base + i] = q[i]
                out[row, base + n + i] = u[i]
            base += 2 * n
            for b in range(nb):
                ab = 0.0
                for i in range(n):
                    ab += body[b, i] * a[i]
                out[row, base + b] = ab
            base += nb
            for i in range(_NS * m):
                if rec_mask[i] != 0.0:
                    out[row, base] = S[i]
                    base += 1
            for j in range(m):
                out[row, base + j] = f[j]
                out[row, base + m + j] = vc[j]
                if lagged:
                    out[row, base + 2 * m + j] = veff[j]
            for i in range(nrec):
                crec[row, i] = crow[i]
            nrow += 1
            next_rec += stride
        if kk == n_adv:
            break
        # -- 1. half step of the damper states and coils
        for j in range(m):
            damper_update(dampers, j, S, _NS * j, x[j], xd[j], veff[j], hh)
            if lagged:
                veff[j] = vc[j] + (veff[j] - vc[j]) * coil[j]
        # -- 2. RK4 of (1) with the damper states frozen
        _accelerations(dims, dampers, q, u, road, c0, AQ, AU, BF, BD, HT, S, veff, f, k1)
        for i in range(n):
            yq[i] = q[i] + hh * u[i]
            y2[i] = u[i] + hh * k1[i]
        _accelerations(dims, dampers, yq, y2, road, c0 + 1, AQ, AU, BF, BD, HT, S, veff, f, k2)
        for i in range(n):
            yq[i] = q[i] + hh * y2[i]
            y3[i] = u[i] + hh * k2[i]
        _accelerations(dims, dampers, yq, y3, road, c0 + 1, AQ, AU, BF, BD, HT, S, veff, f, k3)
        for i in range(n):
            yq[i] = q[i] + h * y3[i]
            y4[i] = u[i] + h * k3[i]
        _accelerations(dims, dampers, yq, y4, road, c0 + 2, AQ, AU, BF, BD, HT, S, veff, f, k4)
        for i in range(n):
            q[i] += h / 6.0 * (u[i] + 2.0 * y2[i] + 2.0 * y3[i] + y4[i])
            u[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        # -- 3. second half step of the damper states and coils
        for j in range(m):
            sx = 0.0
            sv = 0.0
            for i in range(n):
                sx += HT[j * n + i] * q[i]
                sv += HT[j * n + i] * u[i]
            damper_update(dampers, j, S, _NS * j, sx, sv, veff[j], hh)
            if lagged:
                veff[j] = vc[j] + (veff[j] - vc[j]) * coil[j]
    if ib > 0:  # the open segment goes on in the next chunk
        for i in range(_N_SUMMED):
            seg[ib - 1, i] += acc[i]
        if acc[_FMAX] > seg[ib - 1, _FMAX]:
            seg[ib - 1, _FMAX] = acc[_FMAX]
    cursor[0], cursor[1] = ib, isp
    for i in range(n):
        q_io[i] = q[i]
        u_io[i] = u[i]
    for j in range(m):
        veff_io[j] = veff[j]
        hold[n_ring, j] = vc[j]
    for i in range(nrec):
        crow_io[i] = crow[i]
    for i in range(_NS * m):
        s_io[i] = S[i]
    return nrow


_COMPILED: dict = {}
