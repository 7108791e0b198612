"""Performance indices J1-J6, equations (30)-(33), and the improvement table.

Over a window ``t0 <= t <= t1`` (each test stage separately):

.. math::

    J_1 = \\frac{\\|x_2\\|}{\\|d\\|}, \\quad J_2 = \\frac{\\|x_2 - x_1\\|}{\\|d\\|}, \\quad
    J_3 = \\frac{\\|x_1\\|}{\\|d\\|} \\quad (L_2 \\text{ norms, trapezoidal rule}),

    J_4 = \\mathrm{rms}(\\ddot x_2), \\quad J_5 = \\frac{\\max |f|}{w_{qcar}}, \\quad
    J_6 = \\mathrm{rms}(v).

J1-J3 are dimensionless, J4 is in m/s^2, J5 dimensionless, J6 in V. A window in which the road
is identically zero has ``||d|| = 0``: J1-J3 are then ``nan`` (undefined), never a division
warning.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

__all__ = ["indices", "improvement", "improvement_table", "INDEX_NAMES"]

INDEX_NAMES = ("J1", "J2", "J3", "J4", "J5", "J6")


def _l2(t: np.ndarray, y: np.ndarray) -> float:
    return math.sqrt(float(np.trapezoid(y * y, t))) if t.size > 1 else 0.0


def indices(result, t0: float = -np.inf, t1: float = np.inf, *, weight: float | None = None):
    """J1-J6 of a simulation over the window ``t0 <= t <= t1``.

    Parameters
    ----------
    result : SimulationResult or mapping
        Needs ``t, d, x1, x2, x2_ddot, f, v`` (attributes or keys).
    t0, t1 : float
        Window [s] (inclusive).
    weight : float, optional
        ``w_qcar`` [N] for J5 (32); default ``result.car.weight``.

    Returns
    -------
    dict
        ``{"J1": ..., ..., "J6": ...}`` as floats.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 1001)
    >>> sig = dict(t=t, d=np.ones_like(t), x1=0 * t, x2=0.5 * np.ones_like(t),
    ...            x2_ddot=2 * np.ones_like(t), f=-3 * t, v=np.ones_like(t))
    >>> j = indices(sig, weight=10.0)
    >>> round(j["J1"], 12), round(j["J5"], 12)
    (0.5, 0.3)
    """

    def get(name):
        return np.asarray(result[name] if isinstance(result, dict) else getattr(result, name))

    t = get("t")
    mask = (t >= t0) & (t <= t1)
    if mask.sum() < 2:
        raise InputError(f"window [{t0}, {t1}] s holds fewer than 2 samples")
    if weight is None:
        weight = result.car.weight
    tw = t[mask]
    x1, x2, d = get("x1")[mask], get("x2")[mask], get("d")[mask]
    nd = _l2(tw, d)
    ratio = (lambda y: _l2(tw, y) / nd) if nd > 0 else (lambda y: math.nan)
    return {
        "J1": ratio(x2),
        "J2": ratio(x2 - x1),
        "J3": ratio(x1),
        "J4": float(np.sqrt(np.mean(get("x2_ddot")[mask] ** 2))),
        "J5": float(np.max(np.abs(get("f")[mask]))) / weight,
        "J6": float(np.sqrt(np.mean(get("v")[mask] ** 2))),
    }


def improvement(j_ref: float, j: float) -> float:
    """Improvement of ``j`` over ``j_ref`` in %: ``100 (j_ref - j) / j_ref`` (negative = worse).

    ``nan`` when ``j_ref`` is 0 or either value is undefined.
    """
    if not (math.isfinite(j_ref) and math.isfinite(j)) or j_ref == 0:
        return math.nan
    return 100.0 * (j_ref - j) / j_ref


def improvement_table(values: dict, ref: str, names=INDEX_NAMES) -> dict:
    """Improvement % of every controller against ``ref``, per stage and index.

    Parameters
    ----------
    values : dict
        ``values[controller][stage][J] -> float``.
    ref : str
        The reference controller's name.

    Returns
    -------
    dict
        ``out[controller][stage][J] -> %`` for every controller other than ``ref``.
    """
    out = {}
    for name, stages in values.items():
        if name == ref:
            continue
        out[name] = {
            stage: {j: improvement(values[ref][stage][j], js[j]) for j in names}
            for stage, js in stages.items()
        }
    return out
