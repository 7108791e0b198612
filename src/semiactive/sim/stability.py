"""The engine's step check: the largest step for which the split scheme is stable on a vehicle
with its dampers linearised (:func:`largest_stable_step`, :func:`step_is_stable`,
:func:`check_step`)."""

from __future__ import annotations

import functools
import math

import numpy as np

from semiactive.core.errors import Outcome, SimulationError
from semiactive.models.vehicles import Vehicle

__all__ = ["check_step", "largest_stable_step", "step_is_stable"]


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


def _linearised(
    vehicle: Vehicle, dampers: tuple
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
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
