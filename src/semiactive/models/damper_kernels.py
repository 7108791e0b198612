"""The compiled side of the damper models: the damper-kernel registry, the engine's dispatch
(:func:`damper_force`, :func:`damper_update`) and the kernels of the built-in models.

Kept apart from :mod:`semiactive.models.dampers` (the models, their parameters and NumPy algebra) so
that building or checking a damper imports no numba; a model's ``kernel`` attribute imports
this module on first use. See :mod:`semiactive.models.dampers` for the interface.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.extending import overload

from semiactive.core.jit import bind_kernel, cacheable, kernel_type, njit_cached
from semiactive.core.layout import Layout
from semiactive.models.damper_formulas import (
    LUGRE_FIELDS,
    MAX_DAMPER_STATE,
    lugre_force,
    lugre_inverse_terms,
    z_relax_to,
)

__all__ = [
    "DamperKernel",
    "BOUC_WEN_KERNEL",
    "DAHL_KERNEL",
    "LINEAR_KERNEL",
    "LUGRE_KERNEL",
    "LUGRE_STIFFNESS_KERNEL",
    "TANH_KERNEL",
    "LinearParams",
    "LUGRE_ARRAY",
    "LuGreParams",
    "lugre_params_at",
    "BOUC_WEN_SENSITIVITIES",
    "bouc_wen_response",
    "bouc_wen_sensitivity",
    "damper_force",
    "damper_update",
    "inverse_array",
    "kernel_of",
    "lugre_force_array",
    "lugre_inverse",
    "lugre_response",
    "register_damper_kernel",
    "track_force",
    "z_relax",
]


# -- the kernel registry ------------------------------------------------------------------------
@dataclass(frozen=True)
class DamperKernel:
    """A damper model's compiled kernel (see the module docstring).

    Attributes
    ----------
    name : str
    params : type
        Named tuple type of the parameters (from :func:`semiactive.core.jit.kernel_type`).
    force, update : numba dispatchers
        ``force(p, s, o, x, xd, v) -> f`` and ``update(p, s, o, x, xd, v, h)``.
    state_names, state_units : tuple of str
        The recorded internal states (the first ``len(state_names)`` slots).
    n_state : int
        Slots used, <= :data:`MAX_DAMPER_STATE`.
    """

    name: str
    params: type
    force: Callable
    update: Callable
    state_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    n_state: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.n_state <= MAX_DAMPER_STATE or len(self.state_names) > self.n_state:
            raise ValueError(f"damper kernel {self.name!r}: bad state sizes")

    @property
    def cacheable(self) -> bool:
        """Whether an engine using this kernel can be cached on disk."""
        return cacheable(self.params)


_KERNELS: dict[type, DamperKernel] = {}


def register_damper_kernel(kernel: DamperKernel) -> DamperKernel:
    """Register ``kernel`` so that the engine can dispatch on its parameters type (and the
    compiled-code cache knows the functions an engine on that type inlines)."""
    _KERNELS[kernel.params] = kernel
    bind_kernel(kernel.params, kernel.force, kernel.update)
    return kernel


def kernel_of(params) -> DamperKernel:
    """The registered kernel of a parameters tuple (or of its type)."""
    cls = params if isinstance(params, type) else type(params)
    try:
        return _KERNELS[cls]
    except KeyError:
        raise TypeError(f"{cls.__name__} is not a registered damper-kernel parameters "
                        "type") from None  # fmt: skip


def damper_force(dampers, j, s, o, x, xd, v):
    """Force [N] of damper ``j`` of the tuple of parameters ``dampers`` (compiled code only)."""
    raise NotImplementedError("damper_force is only callable from compiled code")


def damper_update(dampers, j, s, o, x, xd, v, h):
    """Advance the state of damper ``j`` over ``h`` [s] (compiled code only)."""
    raise NotImplementedError("damper_update is only callable from compiled code")


def _homogeneous(dampers) -> bool:
    """One model for every damper (a 1-tuple always is), so the tuple can be indexed by j."""
    return isinstance(dampers, types.UniTuple)


@overload(damper_force, inline="always")
def _damper_force_impl(dampers, j, s, o, x, xd, v):
    first = kernel_of(dampers[0].instance_class).force
    if _homogeneous(dampers):  # one model: index the tuple directly

        def impl(dampers, j, s, o, x, xd, v):
            return first(dampers[j], s, o, x, xd, v)

    else:  # several models: pick damper j's by a chain of tests (folded once j is known)

        def impl(dampers, j, s, o, x, xd, v):
            if j == 0:
                return first(dampers[0], s, o, x, xd, v)
            return damper_force(dampers[1:], j - 1, s, o, x, xd, v)

    return impl


@overload(damper_update, inline="always")
def _damper_update_impl(dampers, j, s, o, x, xd, v, h):
    first = kernel_of(dampers[0].instance_class).update
    if _homogeneous(dampers):

        def impl(dampers, j, s, o, x, xd, v, h):
            first(dampers[j], s, o, x, xd, v, h)

    else:

        def impl(dampers, j, s, o, x, xd, v, h):
            if j == 0:
                first(dampers[0], s, o, x, xd, v, h)
            else:
                damper_update(dampers[1:], j - 1, s, o, x, xd, v, h)

    return impl


# -- modified LuGre (2)-(3) ---------------------------------------------------------------------
LuGreParams = kernel_type("LuGreParams", LUGRE_FIELDS, __name__)

LUGRE_ARRAY = Layout(**{name: 1 for name in LUGRE_FIELDS})
"""The array form ``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]`` of the LuGre parameters
(``ModifiedLuGre.as_array``; the block ``damper`` of the force-tracking laws' parameters)."""
_SA, _S0, _S1, _S2, _SB, _A0 = (LUGRE_ARRAY.offset(n) for n in LUGRE_FIELDS)
_NL = LUGRE_ARRAY.size

_force = njit(inline="always", error_model="numpy")(lugre_force)
_inverse_terms = njit(inline="always", error_model="numpy")(lugre_inverse_terms)
_relax_to = njit(inline="always", error_model="numpy")(z_relax_to)


@njit(inline="always", error_model="numpy")
def lugre_params_at(p, o):
    """The :data:`LuGreParams` of the array form (:data:`LUGRE_ARRAY`) at ``p[o:]``."""
    return LuGreParams(p[o + _SA], p[o + _S0], p[o + _S1], p[o + _S2], p[o + _SB], p[o + _A0])


@njit(error_model="numpy")
def z_relax(z, xd, a0, decay):
    """Exact solution of (3) over a time ``h`` with ``x'`` held, given ``decay = exp(-a0 |x'| h)``
    (:func:`~semiactive.models.damper_formulas.z_relax_to` towards ``sign(x') / a0``; ``z``
    unchanged where ``x' = 0``). Unconditionally stable, exact for any rate ``a0 |x'|``, and it
    keeps ``|z| <= 1/a0``. Not inlined by numba (LLVM inlines it): nested ``inline="always"``
    functions make numba warn."""
    out = z
    if xd != 0.0:
        out = _relax_to(z, math.copysign(1.0 / a0, xd), decay)
    return out


@njit(inline="always", error_model="numpy")
def _lugre_kernel_force(p, s, o, x, xd, v):
    """Equation (2) with z' from (3); state ``s[o] = z``."""
    return _force(p, s[o], xd, abs(xd), v)


@njit(inline="always", error_model="numpy")
def _lugre_kernel_update(p, s, o, x, xd, v, h):
    """Exact step of (3) (:func:`z_relax`). Slots ``s[o+1 : o+4]`` keep the last ``(x', h,
    exp(-a0 |x'| h))``: the engine's second half step and the next step's first half use the
    same ``x'`` and ``h``, so the exponential is computed once per step."""
    if xd != s[o + 1] or h != s[o + 2]:
        s[o + 1] = xd
        s[o + 2] = h
        s[o + 3] = np.exp(-p.a0 * abs(xd) * h)
    # z_relax written out, so that numba inlines it into every engine (z_relax itself is compiled
    # apart: nested inlining makes numba warn); a function that LLVM inlines later gave the
    # engine's last bits depending on whether it was compiled in the same process or loaded
    # from the cache. tests/test_formulas.py holds this copy equal to z_relax_to.
    if xd != 0.0:
        s[o] = math.copysign(1.0 / p.a0, xd) + (s[o] - math.copysign(1.0 / p.a0, xd)) * s[o + 3]


LUGRE_KERNEL = register_damper_kernel(
    DamperKernel("lugre", LuGreParams, _lugre_kernel_force, _lugre_kernel_update,
                 state_names=("z",), state_units=("m",), n_state=4)
)  # fmt: skip


# -- the model zoo: LuGre + accumulator, Dahl (LuGre's exact state update), tanh -----------------
LuGreStiffnessParams = kernel_type(
    "LuGreStiffnessParams",
    ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0", "k_acc"),
    __name__,
)


@njit(inline="always", error_model="numpy")
def _lugre_stiffness_force(p, s, o, x, xd, v):
    """(2) plus the accumulator ``k_acc x``; state ``s[o] = z`` as LuGre's."""
    return _lugre_kernel_force(p, s, o, x, xd, v) + p.k_acc * x


LUGRE_STIFFNESS_KERNEL = register_damper_kernel(
    DamperKernel("lugre-stiffness", LuGreStiffnessParams, _lugre_stiffness_force,
                 _lugre_kernel_update, state_names=("z",), state_units=("m",), n_state=4)
)  # fmt: skip

# Dahl: w = rho z with z the LuGre state at a0 = rho (so the same exact update)
DahlParams = kernel_type("DahlParams", ("k_a", "k_b", "c_a", "c_b", "F_a", "F_b", "a0"),
                         __name__)  # fmt: skip


@njit(inline="always", error_model="numpy")
def _dahl_force(p, s, o, x, xd, v):
    """``(k_a + k_b v) x + (c_a + c_b v) x' + (F_a + F_b v) w`` with ``w = rho z``."""
    return (p.k_a + p.k_b * v) * x + (p.c_a + p.c_b * v) * xd + (p.F_a + p.F_b * v) * p.a0 * s[o]


DAHL_KERNEL = register_damper_kernel(
    DamperKernel("dahl", DahlParams, _dahl_force, _lugre_kernel_update,
                 state_names=("z",), state_units=("m",), n_state=4)
)  # fmt: skip

TanhParams = kernel_type(
    "TanhParams", ("c_a", "c_b", "k_a", "k_b", "alpha_a", "alpha_b", "beta", "delta"), __name__
)


@njit(inline="always", error_model="numpy")
def _tanh_force(p, s, o, x, xd, v):
    """Kwok et al.'s ``(c_a + c_b v) x' + (k_a + k_b v) x + (alpha_a + alpha_b v) tanh(beta x'
    + delta sign(x))``."""
    sx = 0.0
    if x > 0.0:
        sx = 1.0
    elif x < 0.0:
        sx = -1.0
    return ((p.c_a + p.c_b * v) * xd + (p.k_a + p.k_b * v) * x
            + (p.alpha_a + p.alpha_b * v) * math.tanh(p.beta * xd + p.delta * sx))  # fmt: skip


@njit(inline="always", error_model="numpy")
def _no_state_update(p, s, o, x, xd, v, h):
    pass


TANH_KERNEL = register_damper_kernel(DamperKernel("tanh", TanhParams, _tanh_force,
                                                  _no_state_update))  # fmt: skip


# -- Bouc-Wen: Spencer, Dyke, Sain and Carlson (1997) ---------------------------------------------
BoucWenParams = kernel_type(
    "BoucWenParams",
    ("alpha_a", "alpha_b", "c0_a", "c0_b", "c1_a", "c1_b", "k0", "k1", "gamma", "beta", "A",
     "n", "eta"),
    __name__,
)  # fmt: skip
_BW_SUBSTEP = 1.0
"""Largest (fastest rate x substep) of the Bouc-Wen kernel's RK4 substeps."""


@njit(inline="always", error_model="numpy")
def _abs_pow_n1(z, n):
    """``|z|^(n-1)``; the held ``n = 2`` without ``pow`` (the same number: ``pow(a, 1) = a``)."""
    az = abs(z)
    return az if n == 2.0 else az ** (n - 1.0)


@njit(inline="always", error_model="numpy")
def _bw_rates(p, x, xd, u, y, z):
    """``(y', z', u'-free)`` of Spencer's model at the effective voltage ``u``: ``y' = (alpha z
    + c0 x' + k0 (x - y)) / (c0 + c1)``, ``z' = -gamma |x' - y'| z |z|^(n-1) - beta (x' - y')
    |z|^n + A (x' - y')``."""
    alpha = p.alpha_a + p.alpha_b * u
    c0 = p.c0_a + p.c0_b * u
    c1 = p.c1_a + p.c1_b * u
    yd = (alpha * z + c0 * xd + p.k0 * (x - y)) / (c0 + c1)
    w = xd - yd
    az = abs(z)
    zn1 = _abs_pow_n1(z, p.n)
    zd = -p.gamma * abs(w) * z * zn1 - p.beta * w * zn1 * az + p.A * w
    return yd, zd


@njit(inline="always", error_model="numpy")
def _bw_substeps(p, xd, u, z, h):
    """The number of RK4 substeps over ``h``: enough for (fastest rate x substep) <= 1."""
    alpha = p.alpha_a + p.alpha_b * u
    c01 = (p.c0_a + p.c0_b * u) + (p.c1_a + p.c1_b * u)
    zmax = (p.A / (p.gamma + p.beta)) ** (1.0 / p.n) if p.gamma + p.beta > 0.0 else 1.0
    zc = max(abs(z), zmax)
    rate = ((p.gamma + p.beta) * (abs(xd) + abs(alpha * zc) / c01) * p.n * _abs_pow_n1(zc, p.n)
            + (p.A * alpha + p.k0) / c01)  # fmt: skip
    return int(h * rate / _BW_SUBSTEP) + 1


@njit(inline="always", error_model="numpy")
def _bw_force(p, s, o, x, xd, v):
    """``f = c1 y' + k1 x`` (the offset ``-k1 x0`` is a preload, carried at static equilibrium);
    state ``s[o:o+3] = (y, z, u)``, ``u`` the coil filter's voltage."""
    u = s[o + 2]
    yd, _ = _bw_rates(p, x, xd, u, s[o], s[o + 1])
    return (p.c1_a + p.c1_b * u) * yd + p.k1 * x


@njit(error_model="numpy")  # not inlined: its substep loop inlined into the engine's warns
def _bw_update(p, s, o, x, xd, v, h):
    """Advance ``(y, z)`` over ``h`` with ``x'`` held (``x`` moving with it) by classical RK4 in
    substeps short enough for the fastest rate; ``u`` relaxes exactly to ``v`` (``u' = -eta (u
    - v)``)."""
    y, z, u = s[o], s[o + 1], s[o + 2]
    m = _bw_substeps(p, xd, u, z, h)
    dt = h / m
    for i in range(m):
        xi = x + xd * (i * dt)
        k1y, k1z = _bw_rates(p, xi, xd, u, y, z)
        k2y, k2z = _bw_rates(p, xi + 0.5 * dt * xd, xd, u, y + 0.5 * dt * k1y, z + 0.5 * dt * k1z)
        k3y, k3z = _bw_rates(p, xi + 0.5 * dt * xd, xd, u, y + 0.5 * dt * k2y, z + 0.5 * dt * k2z)
        k4y, k4z = _bw_rates(p, xi + dt * xd, xd, u, y + dt * k3y, z + dt * k3z)
        y += dt / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
        z += dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    s[o] = y
    s[o + 1] = z
    s[o + 2] = v + (u - v) * math.exp(-p.eta * h)


BOUC_WEN_KERNEL = register_damper_kernel(
    DamperKernel("bouc-wen", BoucWenParams, _bw_force, _bw_update,
                 state_names=("y", "z_bw", "u"), state_units=("m", "m", "V"), n_state=3)
)  # fmt: skip


@njit_cached(nogil=True)
def bouc_wen_response(x, x_dot, v, dt, p, f_offset):
    """Rig force of Spencer's model for sampled ``x``, ``x'`` and ``v`` from rest at the first
    sample (``y = x[0]``, ``z = 0``, ``u = v[0]``); the velocity of each interval is its mid
    value, as :func:`lugre_response`'s. ``p`` is a :data:`BoucWenParams`."""
    n = x.shape[0]
    f = np.empty(n)
    s = np.zeros(3)
    s[0] = x[0]
    s[2] = v[0]
    for k in range(n):
        f[k] = _bw_force(p, s, 0, x[k], x_dot[k], v[k]) + f_offset
        if k + 1 < n:
            _bw_update(p, s, 0, x[k], 0.5 * (x_dot[k] + x_dot[k + 1]), v[k], dt)
    return f


BOUC_WEN_SENSITIVITIES = ("alpha_a", "alpha_b", "c0_a", "c0_b", "c1_a", "c1_b", "k0", "k1",
                          "gamma", "beta", "f_offset")  # fmt: skip
"""The columns of :func:`bouc_wen_sensitivity`'s Jacobian, in order: the parameters of the
rig force other than ``A``, ``n`` and ``eta``."""
_BW_MOVING = (0, 1, 2, 3, 4, 5, 6, 8, 9)
"""The columns of :data:`BOUC_WEN_SENSITIVITIES` that move ``(y, z)`` (``k1`` and ``f_offset``
enter the force only); tangent ``j`` is column ``_BW_MOVING[j]``."""
_BW_NT = len(_BW_MOVING)


@njit(inline="always", error_model="numpy")
def _bw_tangent(p, x, xd, u, y, z, ty, tz, oy, oz):
    """The tangents of :func:`_bw_rates` at ``(y, z)``: ``oy[j], oz[j]`` = the derivatives of
    ``(y', z')`` along the state's tangents ``(ty[j], tz[j])`` plus their direct derivatives by
    moving parameter ``j`` (:data:`_BW_MOVING`); returns ``y'``."""
    alpha = p.alpha_a + p.alpha_b * u
    c0 = p.c0_a + p.c0_b * u
    c1 = p.c1_a + p.c1_b * u
    S = c0 + c1
    yd = (alpha * z + c0 * xd + p.k0 * (x - y)) / S
    w = xd - yd
    az = abs(z)
    zn1 = _abs_pow_n1(z, p.n)
    sw = 1.0 if w > 0.0 else (-1.0 if w < 0.0 else 0.0)
    sz = 1.0 if z > 0.0 else (-1.0 if z < 0.0 else 0.0)
    # z' = g(w, z): its partial derivatives, and y''s by y and z
    g_w = -p.gamma * sw * z * zn1 - p.beta * zn1 * az + p.A
    g_z = -p.n * zn1 * (p.gamma * abs(w) + p.beta * w * sz)
    yd_y = -p.k0 / S
    yd_z = alpha / S
    for j in range(_BW_NT):
        dyd = yd_y * ty[j] + yd_z * tz[j]
        oy[j] = dyd
        oz[j] = g_z * tz[j] - g_w * dyd
    # y' by alpha_a, alpha_b, c0_a, c0_b, c1_a, c1_b, k0 (w = x' - y', so z' moves with -g_w)
    for j, d in enumerate((z / S, u * z / S, w / S, u * w / S, -yd / S, -u * yd / S,
                           (x - y) / S)):  # fmt: skip
        oy[j] += d
        oz[j] -= g_w * d
    oz[7] -= abs(w) * z * zn1  # gamma
    oz[8] -= w * zn1 * az  # beta
    return yd


@njit(inline="always", error_model="numpy")
def _bw_stage(p, x, xd, u, y, z, c, k, ty, tz, ky, kz, ay, az, oy, oz):
    """A later RK4 stage of :func:`bouc_wen_sensitivity`: the rates at ``(y, z) + c k`` (``k``
    the previous stage's rates), returned, and their tangents in ``oy, oz`` from the state's
    tangents ``(ty, tz) + c (ky, kz)`` (formed in ``ay, az``)."""
    for j in range(_BW_NT):
        ay[j] = ty[j] + c * ky[j]
        az[j] = tz[j] + c * kz[j]
    ys, zs = y + c * k[0], z + c * k[1]
    _bw_tangent(p, x, xd, u, ys, zs, ay, az, oy, oz)
    return _bw_rates(p, x, xd, u, ys, zs)


@njit_cached(error_model="numpy", nogil=True)
def bouc_wen_sensitivity(x, x_dot, v, dt, p, f_offset):
    """:func:`bouc_wen_response`'s force and its exact derivatives by the parameters of
    :data:`BOUC_WEN_SENSITIVITIES` (forward sensitivities of the same RK4 substeps, whose
    number is held: a step changes it only where ``p`` crosses a threshold of
    :func:`_bw_substeps`). Returns ``(f, J)``, ``f`` bit for bit :func:`bouc_wen_response`'s and
    ``J[k, i] = d f[k] / d p_i``."""
    n = x.shape[0]
    f = np.empty(n)
    J = np.zeros((n, len(BOUC_WEN_SENSITIVITIES)))
    # the state's tangents, the four stages' tangents and a stage's start
    t = np.zeros((12, _BW_NT))
    ty, tz, ay, az_, k1y, k1z, k2y, k2z, k3y, k3z, k4y, k4z = (t[0], t[1], t[2], t[3], t[4],
                                                               t[5], t[6], t[7], t[8], t[9],
                                                               t[10], t[11])  # fmt: skip
    s = np.zeros(3)
    s[0] = x[0]
    s[2] = v[0]
    for k in range(n):
        y, z, u = s[0], s[1], s[2]
        f[k] = _bw_force(p, s, 0, x[k], x_dot[k], v[k]) + f_offset
        yd = _bw_tangent(p, x[k], x_dot[k], u, y, z, ty, tz, k1y, k1z)
        c1 = p.c1_a + p.c1_b * u
        for j in range(_BW_NT):
            J[k, _BW_MOVING[j]] = c1 * k1y[j]
        J[k, 4] += yd  # f = c1 y' + k1 x + f_offset
        J[k, 5] += u * yd
        J[k, 7] = x[k]
        J[k, 10] = 1.0
        if k + 1 == n:
            break
        xd = 0.5 * (x_dot[k] + x_dot[k + 1])
        m = _bw_substeps(p, xd, u, z, dt)
        h = dt / m
        for i in range(m):
            xi = x[k] + xd * (i * h)
            k1 = _bw_rates(p, xi, xd, u, y, z)
            _bw_tangent(p, xi, xd, u, y, z, ty, tz, k1y, k1z)
            k2 = _bw_stage(p, xi + 0.5 * h * xd, xd, u, y, z, 0.5 * h, k1, ty, tz, k1y, k1z, ay,
                           az_, k2y, k2z)  # fmt: skip
            k3 = _bw_stage(p, xi + 0.5 * h * xd, xd, u, y, z, 0.5 * h, k2, ty, tz, k2y, k2z, ay,
                           az_, k3y, k3z)  # fmt: skip
            k4 = _bw_stage(p, xi + h * xd, xd, u, y, z, h, k3, ty, tz, k3y, k3z, ay, az_, k4y,
                           k4z)  # fmt: skip
            y += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            z += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            for j in range(_BW_NT):
                ty[j] += h / 6.0 * (k1y[j] + 2.0 * k2y[j] + 2.0 * k3y[j] + k4y[j])
                tz[j] += h / 6.0 * (k1z[j] + 2.0 * k2z[j] + 2.0 * k3z[j] + k4z[j])
        s[0] = y
        s[1] = z
        s[2] = v[k] + (u - v[k]) * math.exp(-p.eta * dt)
    return f, J


# -- linear viscous damper ----------------------------------------------------------------------
LinearParams = kernel_type("LinearParams", ("c_damper",), __name__)


@njit(inline="always", error_model="numpy")
def _linear_kernel_force(p, s, o, x, xd, v):
    return p.c_damper * xd


@njit(inline="always", error_model="numpy")
def _linear_kernel_update(p, s, o, x, xd, v, h):
    pass


LINEAR_KERNEL = register_damper_kernel(
    DamperKernel("linear", LinearParams, _linear_kernel_force, _linear_kernel_update)
)


# -- compiled kernels of the rig simulation and the inverse model ------------------------------
@njit_cached(inline="always", error_model="numpy")
def lugre_force_array(z, xd, v, p):
    """Equation (2) with z' from (3); ``p`` in the array form :data:`LUGRE_ARRAY`."""
    return _force(lugre_params_at(p, 0), z, xd, abs(xd), v)


@njit_cached(inline="always", error_model="numpy")
def lugre_inverse(fc, z, xd, p, vmax, eps):
    """Inverse model (34), clipped to ``[0, vmax]``; ``p`` in the array form :data:`LUGRE_ARRAY`.

    Where ``|s0 z + sb x'| <= eps`` the voltage has no effect: ``vmax`` if more force is wanted
    in the direction the voltage acts, else 0. Shared by :meth:`ModifiedLuGre.inverse` and the
    force-tracking laws (:func:`track_force`).
    """
    f0, den = _inverse_terms(lugre_params_at(p, 0), z, xd, abs(xd))
    if abs(den) > eps:
        v = (fc - f0) / den
    else:
        v = vmax if (fc - f0) * den > 0.0 else 0.0
    if not v > 0.0:  # also NaN
        return 0.0
    return vmax if v > vmax else v


@njit_cached(inline="always", error_model="numpy")
def track_force(fc, zh, xd, p, o, vmax, dt):
    """The tail of the force-tracking laws: the voltage of the inverse model (34) for the wanted
    force ``fc`` [N] at the observer's ``zh`` (clipped to ``[0, vmax]``), and the observer (17)
    advanced over ``dt`` [s] (:func:`z_relax`), for the LuGre parameters at ``p[o:]``
    (:data:`LUGRE_ARRAY`). Returns ``(v, zh_next)``."""
    lp = p[o : o + _NL]
    a0 = p[o + _A0]
    v = lugre_inverse(fc, zh, xd, lp, vmax, 1e-12)
    return v, z_relax(zh, xd, a0, np.exp(-a0 * abs(xd) * dt))


@njit_cached()
def inverse_array(fc, z, xd, p, vmax, eps):
    out = np.empty(fc.shape[0])
    for i in range(fc.shape[0]):
        out[i] = lugre_inverse(fc[i], z[i], xd[i], p, vmax, eps)
    return out


@njit_cached()
def lugre_response(x_dot, v, dt, z0, p):
    """Compiled kernel of :meth:`ModifiedLuGre.response` (arrays and scalars only)."""
    n = x_dot.shape[0]
    f = np.empty(n)
    z = np.empty(n)
    zk = z0
    a0 = p[_A0]
    for k in range(n):
        z[k] = zk
        f[k] = lugre_force_array(zk, x_dot[k], v[k], p)
        if k + 1 < n:
            xm = 0.5 * (x_dot[k] + x_dot[k + 1])
            zk = z_relax(zk, xm, a0, np.exp(-a0 * abs(xm) * dt))
    return f, z
