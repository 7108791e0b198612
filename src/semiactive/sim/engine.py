"""The one simulation engine: any linear vehicle (1), any damper model, any controller.

Scheme (fixed step ``h``, Strang splitting of the fast damper states)
--------------------------------------------------------------------
A damper's internal state can be fast (LuGre's ``z`` relaxes at ``a0 |x'|``, thousands per
second), far faster than the car's modes. Each step therefore splits the system:

1. every damper's internal state (and its coil's effective voltage) is advanced half a step by
   its own ``update`` with the rod velocity held (for LuGre the *exact* solution of (3), which
   keeps ``|z| <= 1/a0``; for the coil the exact first-order response to the held command);
2. the vehicle's coordinates and velocities are advanced a full step by classical RK4 of
   ``M q'' = -C q' - K q - H f - L d`` (1) from the vehicle's own matrices, with the damper
   states frozen and each damper's force re-evaluated at every stage from the stage's stroke
   and rod velocity (``x = H^T q``, ``x' = H^T q'``); the road is sampled at ``t, t + h/2, t + h``;
3. the damper states are advanced the second half step with the new rod velocities.

Strang splitting of two accurately solved parts is second-order accurate (the tests measure
the observed order). The controller is sampled at every step (its voltages held over the step,
zero-order hold) and sees the measurements of :meth:`Vehicle.measurement_layout`, including the
force a load cell reads at ``t_k`` while the previous voltage still acts. At sample ``k`` the
engine records the state, the road, the body accelerations from (1), the damper states, forces
and voltages, and accumulates the indices J1-J6 of every requested time window from every step
(so they are exact whatever the recording interval).

A run ends with an :class:`Outcome`: ``SUCCESS``, or a failure with its reason and time (a
non-finite state or command, a state beyond the vehicle's documented bounds, or a step beyond
the scheme's stable range, which is checked before the run from the stiffest mode of the
vehicle with every damper at its pre-sliding stiffness). :func:`simulate` raises
:class:`SimulationError` for every failure.

Memory stays bounded: the run is integrated in chunks of :data:`CHUNK_STEPS` steps (the road
is sampled one chunk at a time) and at most ``max_samples`` samples are recorded (by default
every step, thinned with a note when the run is longer).

The compiled loop is specialised by numba once per vehicle size, combination of damper models
and controller kernel, with the damper and controller kernels inlined into it (see
:mod:`semiactive.models.dampers` and :mod:`semiactive.control.controllers`), and cached on disk
across
processes (one cache index per combination).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit, typeof

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.control.controllers import Controller, Passive, controller_step, kernel_token
from semiactive.control.registry import check_controller
from semiactive.core.errors import (
    InputError,
    Outcome,
    SimulationError,
    check_nonnegative,
    check_positive,
    check_seed,
)
from semiactive.core.jit import (
    FASTMATH,
    bound_kernels,
    cacheable,
    compile_cached,
    njit_cached,
    stack_like,
)
from semiactive.io.files import strict_json, write_json_atomic
from semiactive.models.damper_kernels import damper_force, damper_update
from semiactive.models.dampers import MAX_DAMPER_STATE, DamperModel, default_damper
from semiactive.models.vehicles import STROKE_BOUND, TYRE_DEFLECTION_BOUND, QuarterCar, Vehicle
from semiactive.sim.failures import (
    ST_INDEX,
    ST_OUTCOME,
    ST_STEP,
    ST_VALUE,
    STATUS,
    classify_state,
    describe_failure,
)
from semiactive.sim.timegrid import MAX_RECORD_SAMPLES, MAX_STEPS, time_grid

__all__ = [
    "CHUNK_STEPS",
    "MAX_RECORD_SAMPLES",
    "MAX_STEPS",
    "Outcome",
    "SimulationError",
    "SimulationResult",
    "check_step",
    "largest_stable_step",
    "step_is_stable",
    "simulate",
]

CHUNK_STEPS = 65_536
"""Steps integrated per call of the compiled loop (the road is sampled per chunk)."""
CHECK_EVERY = 8
"""The state is checked against the vehicle's bounds every this many steps (a power of two);
NaN and infinity are caught at every step. A diverging run is therefore stopped within 8 steps
of leaving its bounds (0.8 ms at dt = 1e-4 s), and the time reported is the check's."""

_NS = MAX_DAMPER_STATE
_ACC = ("d2", "body2", "stroke2", "wheel2", "acc2", "v2", "count", "force_ratio_max")
"""Per-step index channels the compiled loop sums (the last: takes the maximum) over each
segment between window boundaries (see :func:`_window_indices`)."""


# -- the compiled loop --------------------------------------------------------------------------
@njit(error_model="numpy", fastmath=FASTMATH)
def _accelerations(dims, dampers, yq, yu, road, col, AQ, AU, BF, BD, HT, S, veff, f, out):
    """``out = q''`` of (1) at ``(yq, yu)`` with the damper states ``S`` frozen, the road
    column ``col`` and the effective voltages ``veff``; ``f`` receives the damper forces.
    ``AQ, AU, BF, BD, HT`` are the (flattened, row-major) matrices of :func:`_run_chunk`."""
    n, r, m = len(dims[0]), len(dims[1]), len(dampers)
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


def _run_chunk(dims, dampers, k_start, n_adv, final, h,
               Aq, Au, Bf, Bd, Ht, body, wheel, wheel_road, vel_max, vmax, coil,
               ctrl, cp, cs, road, q_io, u_io, s_io, veff_io,
               bounds, seg, specials, spec, corner, cursor,
               stride, row0, rec_mask, out, crec, status, noise):  # fmt: skip
    """Integrate steps ``k_start .. k_start + n_adv`` (compiled per signature by
    :func:`_compiled`; arrays and scalars only).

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
    per-step channels (:data:`_ACC`); at the window ends ``specials`` the trapezoid channels
    are kept in ``spec``; ``cursor`` = [current segment + 1, next special] across chunks.

    A sample is recorded (into ``out`` and ``crec`` from row ``row0``; damper-state slots where
    ``rec_mask`` is 1) at every ``k`` divisible by ``stride``. Returns the number of rows
    recorded; ``status = [outcome, k, index, value]`` of the first failure.
    """
    n, r, m = len(dims[0]), len(dims[1]), len(dampers)
    nb, nwh = body.shape[0], wheel.shape[0]
    nrec = len(dims[8])
    AQ, AU = stack_like(dims[4]), stack_like(dims[4])
    BD, BF, HT = stack_like(dims[5]), stack_like(dims[6]), stack_like(dims[6])
    q, u = stack_like(dims[0]), stack_like(dims[0])
    for i in range(len(dims[4])):
        AQ[i], AU[i] = Aq[i], Au[i]
    for i in range(len(dims[5])):
        BD[i] = Bd[i]
    for i in range(len(dims[6])):
        BF[i], HT[i] = Bf[i], Ht[i]
    for i in range(n):
        q[i], u[i] = q_io[i], u_io[i]
    yq = stack_like(dims[0])
    y2 = stack_like(dims[0])
    y3 = stack_like(dims[0])
    y4 = stack_like(dims[0])
    k1 = stack_like(dims[0])
    k2 = stack_like(dims[0])
    k3 = stack_like(dims[0])
    k4 = stack_like(dims[0])
    a = stack_like(dims[0])
    f = stack_like(dims[2])
    x = stack_like(dims[2])
    xd = stack_like(dims[2])
    vc = stack_like(dims[2])
    veff = stack_like(dims[2])
    for i in range(len(dims[2])):
        veff[i] = veff_io[i]
    S = stack_like(dims[3])
    for i in range(len(dims[3])):
        S[i] = s_io[i]
    acc = stack_like((0.0,) * 8)
    lagged = len(dims[9]) > 0
    noisy = len(dims[10]) > 0
    nmeas = len(dims[7])
    for j in range(m):
        vc[j] = 0.0
    meas = stack_like(dims[7])
    vcmd = stack_like(dims[2])
    crow = stack_like(dims[8])
    for i in range(nrec):
        crow[i] = 0.0
    hh = 0.5 * h
    nrow = 0
    next_rec = ((k_start + stride - 1) // stride) * stride
    n_loop = n_adv + 1 if final else n_adv
    ib, isp = cursor[0], cursor[1]
    nbd, nsp = bounds.shape[0], specials.shape[0]
    next_b = bounds[ib] if ib < nbd else -1
    next_s = specials[isp] if isp < nsp else -1
    for i in range(8):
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
        # -- measurements (what the sensors read at t_k: the force and the accelerations with
        #    the previous voltages) and the controller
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
        if noisy:  # what noisy sensors read: white Gaussian, standard deviation noise[i]
            for i in range(nmeas):
                meas[i] += noise[i] * np.random.standard_normal()  # noqa: NPY002 (numba's)
        controller_step(ctrl, k, t, h, meas, cp, cs, vcmd, crow)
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
            vc[j] = vj
            if not lagged:
                veff[j] = vj
            elif coil[j] == 0.0:
                veff[j] = vj
        # -- forces, accelerations, index channels and the record at t_k
        _accelerations(dims, dampers, q, u, road, c0, AQ, AU, BF, BD, HT, S, veff, f, a)
        if k == next_b:  # a window opens or closes: close the current segment
            if ib > 0:
                for i in range(7):
                    seg[ib - 1, i] += acc[i]
                if acc[7] > seg[ib - 1, 7]:
                    seg[ib - 1, 7] = acc[7]
            for i in range(8):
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
        acc[0] += d2
        acc[1] += qb * qb
        acc[2] += s2
        acc[3] += w2
        acc[4] += ab * ab
        acc[5] += v2
        acc[6] += 1.0
        if fw > acc[7]:
            acc[7] = fw
        while k == next_s:  # a window's first or last step: keep its trapezoid channels
            spec[isp, 0] = d2
            spec[isp, 1] = qb * qb
            spec[isp, 2] = s2
            spec[isp, 3] = w2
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
        for i in range(7):
            seg[ib - 1, i] += acc[i]
        if acc[7] > seg[ib - 1, 7]:
            seg[ib - 1, 7] = acc[7]
    cursor[0], cursor[1] = ib, isp
    for i in range(n):
        q_io[i] = q[i]
        u_io[i] = u[i]
    for j in range(m):
        veff_io[j] = veff[j]
    for i in range(_NS * m):
        s_io[i] = S[i]
    return nrow


_COMPILED: dict = {}


@njit_cached()
def _seed_noise(seed):
    """Seed the compiled code's random generator (the sensor noise of the next run)."""
    np.random.seed(seed)  # noqa: NPY002 (numba's generator, the one compiled code draws from)


def _noise_vector(vehicle, sensor_noise) -> np.ndarray:
    """The standard deviation per measurement slot of :meth:`Vehicle.measurement_names`."""
    names = list(vehicle.measurement_names())
    out = np.zeros(len(names))
    for name, std in (sensor_noise or {}).items():
        if name not in names:
            raise InputError(f"sensor_noise: {name!r} is not a measurement of this vehicle "
                             f"({', '.join(names)})")  # fmt: skip
        out[names.index(name)] = check_nonnegative(f"sensor_noise[{name!r}]", std)
    return out


def _compiled(args: list, cache: bool):
    """:func:`_run_chunk` compiled for the types of ``args`` (the sizes, damper models and
    controller kernel are in them), or loaded from the on-disk cache, once per process.

    Every other argument has a fixed type, so the sizes (``args[0]``), the damper parameters'
    types (``args[1]``) and the controller's token type (``args[17]``) are the key; the cache
    is keyed on the content of the loop and of the kernels bound to those types
    (:func:`semiactive.core.jit.fingerprint`)."""
    sizes = tuple(len(d) for d in args[0])
    kinds = (*(type(p) for p in args[1]), type(args[17]))
    key = (sizes, kinds, tuple(bound_kernels(t) for t in kinds), cache)
    if key not in _COMPILED:
        # each combination gets its own copy of the function, hence its own cache index: an
        # index naming a kernel type that another process cannot import never gets in the way
        names = repr((sizes, tuple(f"{t.__module__}.{t.__qualname__}" for t in kinds)))
        name = "_run_chunk_" + hashlib.sha1(names.encode()).hexdigest()[:16]
        fn = types.FunctionType(_run_chunk.__code__, _run_chunk.__globals__, name)
        fn.__qualname__ = name
        sig = typeof(0)(*(typeof(a) for a in args))  # returns int64 (rows recorded)
        _COMPILED[key] = compile_cached(fn, sig, deps=kinds, cache=cache, error_model="numpy",
                                        fastmath=FASTMATH)  # fmt: skip
    return _COMPILED[key]


# -- the step check -----------------------------------------------------------------------------
def _split_step_matrix(Minv, C, K, H, lin, h: float) -> np.ndarray:
    """The engine's step (half damper step, RK4 with the damper state frozen, half step) for
    the *linearised* vehicle ``M^-1, C, K, H`` and dampers ``lin = (k_state, k_stroke, c)`` (one
    array each, :meth:`~semiactive.models.dampers.DamperModel.linearization`), as a matrix on
    ``[q, q', w]`` (``w``: one internal state per damper, ``w' = x'``): the step applied to the
    columns of the identity."""
    n, m = Minv.shape[0], H.shape[1]
    kw, kx, cd = (c[:, None] for c in lin)

    def acc(q, u, w):
        f = kw * w + kx * (H.T @ q) + cd * (H.T @ u)
        return Minv @ (-C @ u - K @ q - H @ f)

    y = np.eye(2 * n + m)
    q, u, w = y[:n], y[n : 2 * n], y[2 * n :]
    w = w + 0.5 * h * (H.T @ u)
    k1q, k1u = u, acc(q, u, w)
    k2q, k2u = u + 0.5 * h * k1u, acc(q + 0.5 * h * k1q, u + 0.5 * h * k1u, w)
    k3q, k3u = u + 0.5 * h * k2u, acc(q + 0.5 * h * k2q, u + 0.5 * h * k2u, w)
    k4q, k4u = u + h * k3u, acc(q + h * k3q, u + h * k3u, w)
    q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
    u = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
    w = w + 0.5 * h * (H.T @ u)
    return np.vstack([q, u, w])


@functools.lru_cache(maxsize=1024)
def largest_stable_step(vehicle: Vehicle, dampers: tuple) -> tuple[float, float]:
    """Largest step [s] for which the engine's scheme is stable on ``vehicle`` with ``dampers``,
    and the rate [rad/s] of the stiffest mode.

    Each damper enters by its small-amplitude :meth:`~semiactive.models.dampers.DamperModel
    .linearization` at full voltage (for LuGre the pre-sliding spring ``sigma_a + sigma_0
    v_max`` acting through ``z`` and the dashpot ``sigma_1 + sigma_2 + sigma_b v_max``: the
    stiffest it gets). The step is stable while the spectral radius of the linearised step
    (:func:`_split_step_matrix`: the splitting itself, not RK4 alone, whose region is larger)
    is at most 1; the largest such step is found by a geometric scan and bisection. Beyond it
    a LuGre damper's saturation keeps the run bounded but wrong (J1 four times too large), so
    the step is refused rather than left to the divergence checks.
    """
    Minv, C, K, H, lin = _linearised(vehicle, dampers)
    kw, kx, cd = lin
    keff = K + H @ np.diag(kw + kx) @ H.T
    ceff = C + H @ np.diag(cd) @ H.T
    n = Minv.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ keff, -Minv @ ceff]])
    rate = float(np.max(np.abs(np.linalg.eigvals(A))))

    def stable(h):
        return _stable(Minv, C, K, H, lin, h)

    grid = np.geomspace(0.02, 4.0, 60) / rate
    lo = 0.0
    for h in grid:
        if not stable(h):
            hi = h
            break
        lo = h
    else:
        return float(grid[-1]), rate
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo), rate


def step_is_stable(vehicle: Vehicle, dampers: tuple, dt: float) -> bool:
    """Whether the engine's scheme is stable at step ``dt`` [s] on ``vehicle`` with
    ``dampers`` (one eigenvalue check of the linearised step, :func:`largest_stable_step`'s
    criterion; about 100 times cheaper than finding the largest stable step)."""
    return _stable(*_linearised(vehicle, dampers), dt)


def _linearised(vehicle: Vehicle, dampers: tuple) -> tuple:
    """``(M^-1, C, K, H, lin)`` of the vehicle with its dampers linearised (see
    :func:`_split_step_matrix`)."""
    M, C, K, H, _ = vehicle.matrices()
    lin = tuple(np.array(c) for c in zip(*(d.linearization() for d in dampers), strict=True))
    return np.linalg.inv(M), C, K, H, lin


def _stable(Minv, C, K, H, lin, h: float) -> bool:
    """The stability criterion: the linearised step's spectral radius is at most 1."""
    step = _split_step_matrix(Minv, C, K, H, lin, h)
    return bool(np.max(np.abs(np.linalg.eigvals(step))) <= 1.0 + 1e-9)


def check_step(vehicle: Vehicle, dampers: tuple, dt: float) -> None:
    """Raise :class:`SimulationError` (``STEP_TOO_LARGE``, naming the largest safe step) if
    ``dt`` is beyond the scheme's stable range (:func:`largest_stable_step`)."""
    dt_max, rate = largest_stable_step(vehicle, tuple(dampers))
    if dt > dt_max:
        raise SimulationError(
            Outcome.STEP_TOO_LARGE,
            f"dt = {dt:g} s is beyond the stable range of the engine's scheme for this vehicle "
            f"and damper: its stiffest mode ({rate / (2 * math.pi):.0f} Hz, the dampers' "
            f"pre-sliding stiffness at v_max included) needs dt <= {dt_max:.3g} s; use a "
            "smaller dt (1e-4 s is the validated default)",
        )


# -- results ----------------------------------------------------------------------------------
@dataclass
class SimulationResult:
    """What one simulation recorded (SI units; :attr:`units` gives each signal's unit).

    Signals are attributes too: ``res.x2`` is ``res.signals["x2"]``.

    Attributes
    ----------
    t : ndarray
        Recorded times [s] (every ``record_dt``).
    signals : dict[str, ndarray]
        Recorded signals by name: the road inputs, coordinates, their velocities
        (``_dot``), body accelerations (``_ddot``), damper states, forces ``f`` [N], commanded
        voltages ``v`` [V] (and the coils' effective voltages ``v_eff`` when a coil lag is on).
    units : dict[str, str]
    indices : dict[str, dict[str, float]]
        J1-J6 of every window (accumulated from every step), by window name.
    windows : dict[str, tuple[float, float]]
    record : dict[str, ndarray]
        The controller's recorded internal signals, by name.
    vehicle, dampers, controller, roads
        The parts of the run.
    dt, record_dt : float
        Engine step and recording interval [s].
    notes : list of str
        One-line remarks on the run (e.g. that the record was thinned).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    indices: dict[str, dict[str, float]]
    windows: dict[str, tuple[float, float]]
    record: dict[str, np.ndarray] = field(default_factory=dict)
    vehicle: Vehicle | None = None
    dampers: tuple = ()
    controller: Controller | None = None
    roads: tuple = ()
    dt: float = 0.0
    record_dt: float = 0.0
    notes: list[str] = field(default_factory=list)

    def __getattr__(self, name: str):
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"{type(self).__name__} has no signal or attribute {name!r}")

    @property
    def damper(self) -> DamperModel:
        """The damper of a single-damper vehicle."""
        if len(self.dampers) != 1:
            raise AttributeError("this vehicle has several dampers: use .dampers")
        return self.dampers[0]

    @property
    def road(self):
        """The road (of the first track)."""
        return self.roads[0]

    def all_signals(self) -> dict[str, np.ndarray]:
        """``t``, the recorded signals and the controller's records, by name."""
        return {"t": self.t, **self.signals, **self.record}

    def metrics(self, t0: float = -np.inf, t1: float = np.inf) -> dict[str, float]:
        """J1-J6 (30)-(33) over ``t0 <= t <= t1``.

        The window of the whole run and those passed to :func:`simulate` were accumulated
        from every step; any other window is computed from the recorded series, which must
        then hold every step (:func:`semiactive.analysis.metrics.indices`).
        """
        for name, (a, b) in self.windows.items():
            if (a, b) == (t0, t1) or (name == "all" and (t0, t1) == (-np.inf, np.inf)):
                return dict(self.indices[name])
        if not math.isclose(self.record_dt, self.dt):
            raise InputError(
                f"window [{t0}, {t1}] s was not accumulated and the record is thinned to "
                f"{self.record_dt:g} s: pass it to simulate(windows=...)"
            )
        from semiactive.analysis.metrics import indices

        return indices(self, t0, t1)

    def column_units(self) -> dict[str, str]:
        """The unit of every column of the time series (``t``, the signals, the controller's
        records; ``""`` for a dimensionless one)."""
        return {n: self.units.get(n, "") for n in self.all_signals()} | {"t": "s"}

    def to_npz(self, path: str | Path) -> None:
        """Save all series (plus controller records) to a compressed ``.npz`` file; the entry
        ``units`` holds a JSON object of every series' unit."""
        units = json.dumps(self.column_units())
        with open(path, "wb") as fh:  # a file object: NumPy adds no ".npz" to the name
            np.savez_compressed(fh, **self.all_signals(), units=np.array(units))

    def to_parquet(self, path: str | Path) -> None:
        """Save all series to Parquet (needs pyarrow: ``pip install 'semiactive[parquet]'``):
        one float64 column per series, its unit in the column's metadata (``unit``) and the
        run's :meth:`config` as JSON in the file's metadata (``semiactive.config``)."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise InputError(
                "Parquet output needs pyarrow: pip install 'semiactive[parquet]'"
            ) from None
        units = self.column_units()
        cols = self.all_signals()
        schema = pa.schema(
            [pa.field(n, pa.float64(), metadata={"unit": units[n]}) for n in cols],
            metadata={"semiactive.config": strict_json(self.config())},
        )
        table = pa.Table.from_arrays([pa.array(np.asarray(v)) for v in cols.values()],
                                     schema=schema)  # fmt: skip
        pq.write_table(table, path, compression="zstd")

    def csv_header(self) -> str:
        """``name[unit]`` of every column of :meth:`to_csv` (``name`` alone if
        dimensionless)."""
        units = self.column_units()
        return ",".join(f"{n}[{units[n]}]" if units[n] else n for n in self.all_signals())

    def to_csv(self, path: str | Path, rows_per_block: int = 20_000) -> None:
        """Save all series to CSV (header: each column's name with its unit, e.g. ``x2[m]``;
        values with 10 significant digits), written a block of rows at a time so a long
        record needs little extra memory."""
        sig = list(self.all_signals().values())
        row = ",".join(["%.10g"] * len(sig)) + "\n"
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(self.csv_header() + "\n")
            for i in range(0, self.t.size, rows_per_block):
                block = np.column_stack([s[i : i + rows_per_block] for s in sig])
                fh.write((row * block.shape[0]) % tuple(block.ravel().tolist()))

    def config(self) -> dict:
        """Everything needed to repeat the run (vehicle, dampers, controller, roads, dt)."""
        from semiactive.core.version import __version__

        pairs = zip(self.vehicle.damper_names, self.dampers, strict=True)
        dampers = [{"at": at, "model": d.kernel.name, **d.to_dict(), "v_max": d.v_max}
                   for at, d in pairs]  # fmt: skip
        return {
            "vehicle": {"vehicle": self.vehicle.name, **self.vehicle.to_dict()},
            "dampers": dampers,
            "controller": self.controller.to_config() if self.controller else None,
            "road": [r.to_config() if hasattr(r, "to_config") else None for r in self.roads],
            "dt": self.dt,
            "record_dt": self.record_dt,
            "duration": float(self.windows["all"][1]),
            "version": __version__,
        }

    def to_json_config(self, path: str | Path) -> None:
        """Write :meth:`config` as strict JSON, atomically."""
        write_json_atomic(path, self.config())


def _segments(win: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment boundaries (steps where the set of open windows changes) and the windows' end
    steps, for the compiled loop's index accumulation."""
    bounds = np.unique(np.concatenate([win[:, 0], win[:, 1] + 1]))
    specials = np.unique(win.ravel())
    return bounds.astype(np.int64), specials.astype(np.int64)


def _window_indices(win, bounds, seg, specials, spec, h: float) -> list[dict[str, float]]:
    """J1-J6 of every window from the loop's segment sums: L2 norms by the trapezoidal rule
    (``h`` times the sum minus half of the two end values), RMS values over the samples, J5
    the largest ``|f_j| / w_j``."""
    out = []
    for k0, k1 in win:
        inside = (bounds >= k0) & (bounds <= k1)
        sums = seg[inside, :7].sum(axis=0)
        ends = spec[np.searchsorted(specials, k0)] + spec[np.searchsorted(specials, k1)]
        d2, b2, s2, w2 = (h * (sums[:4] - 0.5 * ends)).tolist()
        a2, v2, count = sums[4:7].tolist()
        nd = math.sqrt(d2)

        def ratio(y2, nd=nd):
            return math.sqrt(y2) / nd if nd > 0 else math.nan

        values = (ratio(b2), ratio(s2), ratio(w2), math.sqrt(a2 / count),
                  float(seg[inside, 7].max()), math.sqrt(v2 / count))  # fmt: skip
        out.append(dict(zip(INDEX_NAMES, values, strict=True)))
    return out


# -- the driver ---------------------------------------------------------------------------------
def _as_dampers(damper, vehicle: Vehicle) -> tuple:
    m = vehicle.n_dampers
    if damper is None:
        return (default_damper(),) * m
    if isinstance(damper, DamperModel):
        return (damper,) * m
    dampers = tuple(damper)
    if len(dampers) != m or not all(isinstance(d, DamperModel) for d in dampers):
        raise InputError(f"the {vehicle.name} car needs {m} damper model(s), got {damper!r}"[:200])
    return dampers


def _track_roads(road, vehicle: Vehicle, tracks: str) -> tuple:
    if isinstance(road, list | tuple):
        roads = tuple(road)
        if len(roads) != vehicle.n_tracks:
            raise InputError(f"the {vehicle.name} car runs on {vehicle.n_tracks} track(s), "
                             f"got {len(roads)} roads")  # fmt: skip
        return roads
    if tracks not in ("independent", "identical"):
        raise InputError(f"tracks must be 'independent' or 'identical', got {tracks!r}")
    if tracks == "identical" or vehicle.n_tracks == 1:
        return (road,) * vehicle.n_tracks
    from semiactive.models.roads import track_realization

    return tuple(track_realization(road, i) for i in range(vehicle.n_tracks))


def _window_steps(windows: dict, n: int, h: float) -> np.ndarray:
    """Inclusive step ranges ``[k0, k1]`` of the windows (``t0 <= k h <= t1``)."""
    out = np.zeros((len(windows), 2), dtype=np.int64)
    for w, (name, (t0, t1)) in enumerate(windows.items()):
        k0 = max(0, math.ceil(t0 / h) - 1)
        while k0 * h < t0:
            k0 += 1
        k1 = min(n, math.floor(t1 / h) + 1)
        while k1 * h > t1:
            k1 -= 1
        if k1 - k0 < 1:
            raise InputError(f"window {name!r} [{t0}, {t1}] s holds fewer than 2 samples")
        out[w] = (k0, k1)
    return out


def simulate(
    road,
    controller: Controller | None = None,
    *,
    duration: float,
    dt: float = 1e-4,
    vehicle: Vehicle | None = None,
    damper=None,
    x0=None,
    windows: dict[str, tuple[float, float]] | None = None,
    record_dt: float | None = None,
    max_samples: int = MAX_RECORD_SAMPLES,
    tracks: str = "independent",
    progress=None,
    sensor_noise: dict[str, float] | None = None,
    noise_seed: int = 0,
) -> SimulationResult:
    """Simulate a vehicle with MR dampers and a controller on a road.

    Parameters
    ----------
    road : Road or sequence of Road
        Any object with ``profile(t) -> d`` [m] (see :mod:`semiactive.models.roads`); a sequence
        gives
        one road per track of the vehicle.
    controller : Controller, optional
        Default :class:`~semiactive.control.controllers.Passive` (``v = 0``).
    duration : float
        Simulated time [s], > 0 (keyword-only, no default: it always matters).
    dt : float
        Fixed step [s], > 0. The default 1e-4 s is what the convergence tests validate.
    vehicle : Vehicle, optional
        Default :class:`~semiactive.models.vehicles.QuarterCar` ().
    damper : DamperModel or sequence of DamperModel, optional
        One model for every damper, or one per damper of the vehicle; default
        :func:`~semiactive.models.dampers.default_damper`.
    x0 : array_like, shape (2 n,), optional
        Initial ``[q, q']``; default rest at equilibrium.
    windows : dict, optional
        Extra time windows ``{name: (t0, t1)}`` [s] whose J1-J6 are accumulated from every
        step; the whole run (``"all"``) and the road's stages always are.
    record_dt : float, optional
        Recording interval [s], a whole multiple of ``dt``; default every step, thinned (with
        a note) to at most ``max_samples`` samples.
    max_samples : int
        Largest number of recorded samples.
    tracks : {"independent", "identical"}
        For a vehicle on two tracks given one road: independent realizations of a random road
        (:func:`~semiactive.models.roads.track_realization`) or the same road on both.
    progress : callable, optional
        ``progress(steps_done, steps_total)`` after every chunk of steps.
    sensor_noise : dict, optional
        Standard deviation of white Gaussian noise on each measurement the controller reads,
        by name of :meth:`~semiactive.models.vehicles.Vehicle.measurement_names` (e.g. ``{"x2_ddot":
        0.05, "f_meas": 10.0}``, SI units; a name left out is exact). The recorded signals
        and the indices stay the true ones.
    noise_seed : int
        Seed of that noise (the same seed, the same noise).

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        Bad input (values, a vehicle the controller cannot drive, a road with non-finite
        values, too many steps or samples).
    SimulationError
        The run failed (``dt`` beyond the stable range, divergence, a NaN command): what,
        when and what to try.

    Examples
    --------
    >>> from semiactive import simulate, roads
    >>> res = simulate(roads.BumpRoad(), duration=2.0, dt=1e-4)
    >>> res.t.shape, res.units["x2_ddot"]
    ((20001,), 'm/s^2')
    """
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    vehicle = QuarterCar() if vehicle is None else vehicle
    if not isinstance(vehicle, Vehicle):
        raise InputError(f"vehicle must be a Vehicle, got {type(vehicle).__name__}")
    dampers = _as_dampers(damper, vehicle)
    controller = Passive() if controller is None else controller
    check_controller(controller)
    controller.check_vehicle(vehicle)
    token = kernel_token(controller.kernel)
    n, stride, notes = time_grid(duration, dt, record_dt, max_samples)
    noise = _noise_vector(vehicle, sensor_noise)
    noise_seed = check_seed("noise_seed", noise_seed)
    roads = _track_roads(road, vehicle, tracks)
    check_step(vehicle, dampers, dt)
    # windows: the whole run, the road's stages inside it, the user's
    t_end = n * dt
    all_windows = {"all": (0.0, t_end)}
    stages = roads[0].stages() if hasattr(roads[0], "stages") else {}
    all_windows.update({k: w for k, w in stages.items() if w[1] <= t_end + 1e-9})
    for name, (t0, t1) in (windows or {}).items():
        all_windows[str(name)] = (float(t0), float(t1))
    win = _window_steps(all_windows, n, dt)
    n_rec = n // stride + 1
    # the vehicle's matrices
    M, C, K, H, L = vehicle.matrices()
    Minv = np.linalg.inv(M)
    Aq, Au, Bf, Bd = (np.ascontiguousarray(-Minv @ X) for X in (K, C, H, L))
    Ht = np.ascontiguousarray(H.T)
    nq, nr, m = vehicle.n_dof, Bd.shape[1], len(dampers)
    inputs = vehicle.road_inputs()
    q_io = np.zeros(nq)
    u_io = np.zeros(nq)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (2 * nq,) or not np.all(np.isfinite(x0)):
            raise InputError(f"x0 must be {2 * nq} finite numbers [q, q']")
        q_io[:], u_io[:] = x0[:nq], x0[nq:]
    s_io = np.concatenate([d.initial_state() for d in dampers]).astype(float)
    veff_io = np.zeros(m)
    # what is recorded
    body = vehicle.body_coordinates
    rec_mask = np.zeros(_NS * m)
    state_names, state_units = [], []
    for j, d in enumerate(dampers):
        for i, (sn, su) in enumerate(zip(d.kernel.state_names, d.kernel.state_units,
                                         strict=True)):  # fmt: skip
            rec_mask[_NS * j + i] = 1.0
            state_names.append(vehicle.damper_signal(sn, j))
            state_units.append(su)
    names = [ri.name for ri in inputs] + list(vehicle.coordinates)
    names += [f"{c}_dot" for c in vehicle.coordinates]
    names += [f"{vehicle.coordinates[b]}_ddot" for b in body] + state_names
    has_coil = any(d.coil_tau > 0 for d in dampers)
    for base in ("f", "v", "v_eff") if has_coil else ("f", "v"):
        names += [vehicle.damper_signal(base, j) for j in range(m)]
    cu = vehicle.coordinate_units
    units = ["m"] * nr + list(cu) + [f"{u}/s" for u in cu] + [f"{cu[b]}/s^2" for b in body]
    units += state_units + ["N"] * m + ["V"] * m + ["V"] * (m if has_coil else 0)
    out = np.empty((n_rec, 1 + len(names)))
    rec_names = tuple(controller.record_names)
    rec_units = tuple(getattr(controller, "record_units", ("",) * len(rec_names)))
    clash = sorted(set(rec_names) & {"t", *names})
    if clash:
        raise InputError(f"controller {controller.name!r}: record_names {clash} are names of "
                         "the run's own signals; name them differently")  # fmt: skip
    crec = np.zeros((n_rec, len(rec_names)))
    cs = np.array(controller.initial_state(), dtype=float)
    cp = np.ascontiguousarray(controller.params(), dtype=float)
    bounds, specials = _segments(win)
    seg = np.zeros((bounds.size, len(_ACC)))
    spec = np.zeros((specials.size, 4))
    cursor = np.zeros(2, dtype=np.int64)
    status = np.zeros(STATUS.size)
    coil = np.array([math.exp(-0.5 * dt / d.coil_tau) if d.coil_tau > 0 else 0.0
                     for d in dampers])  # fmt: skip
    vmax = np.array([float(d.v_max) for d in dampers])
    dims = ((0.0,) * nq, (0.0,) * nr, (0.0,) * m, (0.0,) * (_NS * m), (0.0,) * (nq * nq),
            (0.0,) * (nq * nr), (0.0,) * (nq * m), (0.0,) * (2 * nq + nr + 3 * m + len(body)),
            (0.0,) * len(rec_names), (0.0,) * int(has_coil),
            (0.0,) * int(bool(np.any(noise > 0))))  # fmt: skip
    dps = tuple(d.kernel_params() for d in dampers)
    cache = cacheable(type(token)) and all(d.kernel.cacheable for d in dampers)
    eye_q, eye_r = np.eye(nq), np.eye(nr)
    corner = vehicle.corner_loads()
    fixed = dict(  # the matrices flattened (row-major)
        Aq=Aq.ravel(), Au=Au.ravel(), Bf=np.ascontiguousarray(Bf).ravel(), Bd=Bd.ravel(),
        Ht=Ht.ravel(),
        body=np.ascontiguousarray(eye_q[list(body)]),
        wheel=np.ascontiguousarray(eye_q[list(vehicle.wheel_coordinates)]),
        wheel_road=np.ascontiguousarray(eye_r[list(vehicle.wheel_inputs)]),
        vel_max=vehicle.velocity_bounds(), vmax=vmax, coil=coil,
    )  # fmt: skip
    rows = 0
    run = None
    for k_start in range(0, n, CHUNK_STEPS):
        n_adv = min(CHUNK_STEPS, n - k_start)
        final = k_start + n_adv == n
        j = np.arange(2 * k_start, 2 * (k_start + n_adv) + 1, dtype=float) * (0.5 * dt)
        road_chunk = np.empty((nr, j.size))
        for i, ri in enumerate(inputs):
            d_i = roads[ri.track].profile(j - ri.delay if ri.delay else j)
            d_i = np.asarray(d_i, dtype=float)
            if d_i.shape != j.shape or not np.all(np.isfinite(d_i)):
                name = getattr(roads[ri.track], "name", roads[ri.track])
                raise InputError(f"road {name!r} returned non-finite values")
            road_chunk[i] = d_i
        args = [dims, dps, k_start, n_adv, final, dt, *fixed.values(), token, cp, cs,
                road_chunk, q_io, u_io, s_io, veff_io, bounds, seg, specials, spec, corner,
                cursor, stride, rows, rec_mask, out, crec, status, noise]  # fmt: skip
        if run is None:
            run = _compiled(args, cache)
            if np.any(noise > 0):
                _seed_noise(noise_seed)
        rows += run(*args)
        if progress is not None:
            progress(k_start + n_adv, n)
        if status[ST_OUTCOME] != Outcome.SUCCESS.value:
            break
    result = SimulationResult(
        t=out[:rows, 0],
        signals={name: out[:rows, 1 + i] for i, name in enumerate(names)},
        units=dict(zip(names, units, strict=True)) | dict(zip(rec_names, rec_units, strict=True)),
        indices={},
        windows=all_windows,
        record={nm: crec[:rows, i] for i, nm in enumerate(rec_names)},
        vehicle=vehicle, dampers=dampers, controller=controller, roads=roads,
        dt=dt, record_dt=stride * dt, notes=notes,
    )  # fmt: skip
    if status[ST_OUTCOME] != Outcome.SUCCESS:
        outcome, t_fail, message = describe_failure(vehicle, status, dt)
        raise SimulationError(outcome, message, t=t_fail, result=result)
    result.indices = dict(zip(all_windows, _window_indices(win, bounds, seg, specials, spec, dt),
                              strict=True))  # fmt: skip
    return result
