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

For a vehicle with several dampers, wheels or road inputs (half and full car) the same
definitions apply to the body heave (``x2`` -> the vehicle's first body coordinate) and to
mean squares over the components: ``||y||^2 = mean_i int y_i^2 dt`` for the strokes ``x2 - x1``,
the wheels ``x1`` and the road inputs ``d``; J5 is the largest ``|f_j| / w_j`` with ``w_j`` the
static load at damper ``j``'s corner; J6 the RMS of all dampers' voltages. On the quarter car
these are the paper's indices exactly.

The engine accumulates these indices inside its compiled loop from every step
(:attr:`SimulationResult.indices`); :func:`indices` computes them from a recorded series with
NumPy and is the engine's slow twin in the tests.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

__all__ = [
    "INDEX_NAMES",
    "UNDEFINED_REASONS",
    "improvement",
    "improvement_table",
    "indices",
    "stage_indices",
    "undefined_reason",
]

INDEX_NAMES = ("J1", "J2", "J3", "J4", "J5", "J6")


def _l2(t: np.ndarray, y: np.ndarray) -> float:
    return math.sqrt(float(np.trapezoid(y * y, t))) if t.size > 1 else 0.0


def _mean_l2(t: np.ndarray, rows: list[np.ndarray]) -> float:
    return math.sqrt(sum(_l2(t, y) ** 2 for y in rows) / len(rows))


def indices(result, t0: float = -np.inf, t1: float = np.inf, *, weight: float | None = None):
    """J1-J6 of a simulation over the window ``t0 <= t <= t1``, from its recorded series.

    Parameters
    ----------
    result : SimulationResult or mapping
        A :class:`~semiactive.engine.SimulationResult` (any vehicle, recorded at every step
        for exact indices), or a mapping with the quarter car's ``t, d, x1, x2, x2_ddot, f,
        v``.
    t0, t1 : float
        Window [s] (inclusive).
    weight : float, optional
        ``w_qcar`` [N] for J5 (32) of a mapping; a result uses its vehicle's corner loads.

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

    if isinstance(result, dict):
        sig = {k: np.asarray(v) for k, v in result.items()}
        roads, body, wheels, forces, volts = ["d"], "x2", ["x1"], ["f"], ["v"]
        strokes = [sig["x2"] - sig["x1"]]
        weights = [weight]
    else:
        veh = result.vehicle
        sig = {"t": result.t, **result.signals}
        roads = [ri.name for ri in veh.road_inputs()]
        body = veh.coordinates[veh.body_coordinates[0]]
        wheels = [veh.coordinates[i] for i in veh.wheel_coordinates]
        forces = [veh.damper_signal("f", j) for j in range(veh.n_dampers)]
        volts = [veh.damper_signal("v", j) for j in range(veh.n_dampers)]
        _, _, _, H, _ = veh.matrices()
        q = np.vstack([sig[c] for c in veh.coordinates])
        strokes = list(H.T @ q)
        weights = list(veh.corner_loads())
    t = sig["t"]
    mask = (t >= t0) & (t <= t1)
    if mask.sum() < 2:
        raise InputError(f"window [{t0}, {t1}] s holds fewer than 2 samples")
    tw = t[mask]
    nd = _mean_l2(tw, [sig[r][mask] for r in roads])

    def ratio(rows):
        return _mean_l2(tw, [y[mask] for y in rows]) / nd if nd > 0 else math.nan

    return {
        "J1": ratio([sig[body]]),
        "J2": ratio(strokes),
        "J3": ratio([sig[w] for w in wheels]),
        "J4": float(np.sqrt(np.mean(sig[f"{body}_ddot"][mask] ** 2))),
        "J5": max(
            float(np.max(np.abs(sig[f][mask]))) / w for f, w in zip(forces, weights, strict=True)
        ),  # fmt: skip
        "J6": float(np.sqrt(np.mean(np.concatenate([sig[v][mask] for v in volts]) ** 2))),
    }


def stage_indices(result, stages: dict[str, tuple[float, float]]) -> dict:
    """J1-J6 of ``result`` in each named window ``{stage: (t0, t1)}`` (from its recorded
    series, :func:`indices`)."""
    return {name: indices(result, t0, t1) for name, (t0, t1) in stages.items()}


UNDEFINED_REASONS = {
    **{
        j: f"{j} is a ratio to the road's L2 norm ||d||, which is zero in this window"
        for j in ("J1", "J2", "J3")
    },
    "ours": "the reference (H-infinity) value is zero or undefined",
}
"""Why a value is undefined (NaN), by its name: the reasons written beside ``null`` in the
JSON outputs (:func:`undefined_reason`)."""


def undefined_reason(place: str) -> str | None:
    """The reason a value at ``place`` (a JSON path such as ``"stages.bump.J1"``) is NaN, or
    ``None`` if there is no known one."""
    key = place.rsplit(".", 1)[-1]
    return UNDEFINED_REASONS.get(key)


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
