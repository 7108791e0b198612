"""The modified LuGre formulas (2), (3) and (34), each written once, and the damper kernels' state
size: plain Python, no numba.

The formulas use only ``+ - * /`` on their inputs, so one source serves every caller: NumPy
arrays and floats (:class:`semiactive.models.dampers.ModifiedLuGre`, the identification), numba
(the compiled kernels of :mod:`semiactive.models.damper_kernels` wrap them with ``njit``; numba
inlines them) and CasADi symbols (:mod:`semiactive.control.optimal`). What needs a sign or an
absolute value takes it as an input (``axd = |x'|``, ``zs = sign(x') / a0``), so that the
optimal-control problem can pass its smoothed ones.

``p`` is anything with the attributes ``sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0`` (SI
units, "per volt" for the voltage terms): a :class:`~semiactive.models.dampers.ModifiedLuGre`,
the kernels' ``LuGreParams`` or :class:`LuGreCoefficients`.

Both :mod:`semiactive.models.dampers` and :mod:`semiactive.models.damper_kernels` import this
module; the kernels do not import the models (the models import the kernels, on first use, for
their compiled responses).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "LUGRE_FIELDS",
    "MAX_DAMPER_STATE",
    "LuGreCoefficients",
    "lugre_force",
    "lugre_inverse_terms",
    "z_relax_to",
]

MAX_DAMPER_STATE = 4
"""Internal-state slots a damper kernel may use (the engine keeps them on its stack)."""

LUGRE_FIELDS = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")
"""The parameters of (2)-(3), in the order of every packed form (``ModifiedLuGre.as_array``)."""


class LuGreCoefficients(NamedTuple):
    """The parameters of (2)-(3) as a plain tuple (units as :class:`ModifiedLuGre`'s)."""

    sigma_a: float
    sigma_0: float
    sigma_1: float
    sigma_2: float
    sigma_b: float
    a0: float


def lugre_force(p, z, xd, axd, v):
    """Damper force [N] of equation (2) with ``z'`` substituted from (3).

    Parameters
    ----------
    p : parameters (see the module docstring)
    z : internal state [m]
    xd, axd : rod velocity ``x'`` [m/s] and its absolute value ``|x'|``
    v : effective voltage [V]
    """
    return (
        (p.sigma_a + p.sigma_0 * v) * z
        + p.sigma_1 * (xd - p.a0 * axd * z)
        + (p.sigma_2 + p.sigma_b * v) * xd
    )


def lugre_inverse_terms(p, z, xd, axd):
    """``(f0, den)`` of the inverse model (34): the force (2) is ``f0 + den v``, so the voltage
    for a wanted force ``f_c`` is ``(f_c - f0) / den`` (before the clip to ``[0, v_max]``)."""
    f0 = p.sigma_a * z - p.sigma_1 * p.a0 * axd * z + (p.sigma_1 + p.sigma_2) * xd
    den = p.sigma_0 * z + p.sigma_b * xd
    return f0, den


def z_relax_to(z, zs, decay):
    """Exact solution of (3) over a time ``h`` with ``x'`` held: ``zs + (z - zs) decay`` with the
    limit ``zs = sign(x') / a0`` and ``decay = exp(-a0 |x'| h)``; a convex combination of ``z``
    and ``zs``, so ``|z| <= 1/a0`` is kept."""
    return zs + (z - zs) * decay
