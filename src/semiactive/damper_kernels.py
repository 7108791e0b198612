"""The compiled side of the damper models: the damper-kernel registry, the engine's dispatch
(:func:`damper_force`, :func:`damper_update`) and the kernels of the built-in models.

Kept apart from :mod:`semiactive.dampers` (the models, their parameters and NumPy algebra) so
that building or checking a damper imports no numba; a model's ``kernel`` attribute imports
this module on first use. See :mod:`semiactive.dampers` for the interface.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.extending import overload

from .dampers import MAX_DAMPER_STATE
from .jit import cacheable, kernel_type

__all__ = [
    "DamperKernel",
    "LINEAR_KERNEL",
    "LUGRE_KERNEL",
    "LinearParams",
    "LuGreParams",
    "damper_force",
    "damper_update",
    "inverse_array",
    "kernel_of",
    "lugre_force_array",
    "lugre_inverse",
    "lugre_response",
    "register_damper_kernel",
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
        Named tuple type of the parameters (from :func:`semiactive.jit.kernel_type`).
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
    """Register ``kernel`` so that the engine can dispatch on its parameters type."""
    _KERNELS[kernel.params] = kernel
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
LuGreParams = kernel_type(
    "LuGreParams", ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0"), __name__
)


@njit(inline="always", error_model="numpy")
def z_relax(z, xd, a0, decay):
    """Exact solution of (3) over a time ``h`` with ``x'`` held, given ``decay = exp(-a0 |x'| h)``:
    ``z(h) = s/a0 + (z - s/a0) decay`` with ``s = sign(x')``. Unconditionally stable, exact for
    any rate ``a0 |x'|``, and it keeps ``|z| <= 1/a0`` (a convex combination of ``z`` and
    ``+-1/a0``)."""
    out = z
    if xd != 0.0:
        zs = 1.0 / a0
        if xd < 0.0:
            zs = -zs
        out = zs + (z - zs) * decay
    return out


@njit(inline="always", error_model="numpy")
def _lugre_kernel_force(p, s, o, x, xd, v):
    """Equation (2) with z' from (3); state ``s[o] = z``."""
    z = s[o]
    return (
        (p.sigma_a + p.sigma_0 * v) * z
        + p.sigma_1 * (xd - p.a0 * abs(xd) * z)
        + (p.sigma_2 + p.sigma_b * v) * xd
    )


@njit(inline="always", error_model="numpy")
def _lugre_kernel_update(p, s, o, x, xd, v, h):
    """Exact step of (3) (:func:`z_relax`). Slots ``s[o+1 : o+4]`` keep the last ``(x', h,
    exp(-a0 |x'| h))``: the engine's second half step and the next step's first half use the
    same ``x'`` and ``h``, so the exponential is computed once per step."""
    if xd != s[o + 1] or h != s[o + 2]:
        s[o + 1] = xd
        s[o + 2] = h
        s[o + 3] = np.exp(-p.a0 * abs(xd) * h)
    if xd != 0.0:  # z_relax, written out (numba's nested inlining would warn)
        s[o] = math.copysign(1.0 / p.a0, xd) + (s[o] - math.copysign(1.0 / p.a0, xd)) * s[o + 3]


LUGRE_KERNEL = register_damper_kernel(
    DamperKernel("lugre", LuGreParams, _lugre_kernel_force, _lugre_kernel_update,
                 state_names=("z",), state_units=("m",), n_state=4)
)  # fmt: skip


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
@njit(cache=True, inline="always", error_model="numpy")
def lugre_force_array(z, xd, v, p):
    """Equation (2) with z' from (3); ``p = [sa, s0, s1, s2, sb, a0]`` (array form)."""
    return (p[0] + p[1] * v) * z + p[2] * (xd - p[5] * abs(xd) * z) + (p[3] + p[4] * v) * xd


@njit(cache=True, inline="always", error_model="numpy")
def lugre_inverse(fc, z, xd, p, vmax, eps):
    """Inverse model (34), clipped to ``[0, vmax]``; ``p = [sa, s0, s1, s2, sb, a0]``.

    Where ``|s0 z + sb x'| <= eps`` the voltage has no effect: ``vmax`` if more force is wanted
    in the direction the voltage acts, else 0. Shared by :meth:`ModifiedLuGre.inverse` and the
    clipped H-infinity kernel.
    """
    den = p[1] * z + p[4] * xd
    f0 = p[0] * z - p[2] * p[5] * abs(xd) * z + (p[2] + p[3]) * xd
    if abs(den) > eps:
        v = (fc - f0) / den
    else:
        v = vmax if (fc - f0) * den > 0.0 else 0.0
    if not v > 0.0:  # also NaN
        return 0.0
    return vmax if v > vmax else v


@njit(cache=True)
def inverse_array(fc, z, xd, p, vmax, eps):
    out = np.empty(fc.shape[0])
    for i in range(fc.shape[0]):
        out[i] = lugre_inverse(fc[i], z[i], xd[i], p, vmax, eps)
    return out


@njit(cache=True)
def lugre_response(x_dot, v, dt, z0, p):
    """Compiled kernel of :meth:`ModifiedLuGre.response` (arrays and scalars only)."""
    n = x_dot.shape[0]
    f = np.empty(n)
    z = np.empty(n)
    zk = z0
    for k in range(n):
        z[k] = zk
        f[k] = lugre_force_array(zk, x_dot[k], v[k], p)
        if k + 1 < n:
            xm = 0.5 * (x_dot[k] + x_dot[k + 1])
            zk = z_relax(zk, xm, p[5], np.exp(-p[5] * abs(xm) * dt))
    return f, z
