"""The one simulation engine: quarter car (1) + damper (2)-(3) + any controller.

Scheme (fixed step ``h``, Strang splitting of the fast internal state)
----------------------------------------------------------------------
The damper's internal state obeys ``z' = x' - a0 |x'| z`` (3); its rate ``a0 |x'|`` reaches
thousands per second, far faster than the car's modes. Each step therefore splits the system:

1. ``z`` is advanced half a step by the *exact* solution of (3) with ``x'`` frozen
   (:func:`semiactive.dampers._z_relax`): unconditionally stable and it preserves
   ``|z| <= 1/a0`` exactly;
2. the car ``(x1, x2, x1', x2')`` is advanced a full step by classical RK4 with ``z`` frozen and
   the force (2) re-evaluated at every stage from the stage velocity; the road is sampled at
   ``t, t + h/2, t + h``;
3. ``z`` is advanced the second half step with the new ``x'``.

Strang splitting of two accurately solved parts is second-order accurate: the tests measure the
observed order and check that J1-J5 change by less than 0.5 % from ``dt`` to ``dt/4``.

The controller is sampled at every step (``v`` held over the step, zero-order hold); besides
the paper's measurements it is handed the damper force that a load cell reads at ``t_k`` while
the previous command still acts. At sample ``k`` the engine records the state, ``z``, the
applied ``v_k``, the force ``f_k = f(z_k, x'_k, v_k)`` and the body acceleration from (1) with
that force.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit, types

from .controllers import KERNEL_SIGNATURE, KERNEL_TYPE, Controller, Passive
from .dampers import _lugre_force, _z_relax, default_damper
from .errors import InputError, check_positive
from .vehicle import QuarterCar

__all__ = ["simulate", "SimulationResult", "SIGNALS"]

SIGNALS = ("t", "d", "x1", "x2", "x1_dot", "x2_dot", "x2_ddot", "z", "f", "v")
"""Recorded time series: s, m, m, m, m/s, m/s, m/s^2, m, N, V."""

UNITS = dict(zip(SIGNALS, ("s", "m", "m", "m", "m/s", "m/s", "m/s^2", "m", "N", "V"), strict=True))


@njit(cache=True, inline="always", error_model="numpy")
def _accelerations(x1, x2, v1, v2, d, f, car):
    """Equation (1) solved for ``x1'', x2''``; ``car = [m1, m2, c, k1, k2, 1/m1, 1/m2]``."""
    c = car[2]
    k2 = car[4]
    fs = c * (v2 - v1) + k2 * (x2 - x1)  # suspension spring + parasitic damping on the wheel
    a1 = (fs + car[3] * (d - x1) + f) * car[5]
    a2 = (-fs - f) * car[6]
    return a1, a2


# Reassociation and fused multiply-add let LLVM shorten the RK4 stages' dependency chains
# (about 25 % faster); NaN/inf semantics are kept, so the NaN guard on v stays valid.
_FASTMATH = {"reassoc", "contract", "arcp", "nsz"}


_v = types.float64[::1]
_m = types.float64[:, ::1]
_RUN_SIGNATURE = types.float64(
    _v, types.float64, _v, types.float64, types.int64, _v, _v, types.float64,
    KERNEL_TYPE, _v, _v, _m, _m,
)  # fmt: skip


@njit(_RUN_SIGNATURE, cache=True, error_model="numpy", fastmath=_FASTMATH)
def _run(x0, z0, d_half, dt, n, car, dp, vmax, ctrl, cp, cs, rec, out):
    """Compiled loop. ``d_half[j]`` = road at ``t0 + j dt/2``; ``out`` rows follow SIGNALS[1:]."""
    x1, x2, v1, v2 = x0[0], x0[1], x0[2], x0[3]
    z = z0
    a0 = dp[5]
    h = dt
    ez = 1.0
    meas = np.empty(6)
    v = 0.0
    for k in range(n + 1):
        t = k * h
        d = d_half[2 * k]
        meas[0] = x1
        meas[1] = x2
        meas[2] = v1
        meas[3] = v2
        meas[4] = d
        meas[5] = _lugre_force(z, v2 - v1, v, dp)  # load cell, before the new command acts
        v = ctrl(k, t, h, meas, cp, cs, rec)
        if not v > 0.0:  # also catches NaN
            v = 0.0
        elif v > vmax:
            v = vmax
        f = _lugre_force(z, v2 - v1, v, dp)
        a1, a2 = _accelerations(x1, x2, v1, v2, d, f, car)
        out[0, k] = d
        out[1, k] = x1
        out[2, k] = x2
        out[3, k] = v1
        out[4, k] = v2
        out[5, k] = a2
        out[6, k] = z
        out[7, k] = f
        out[8, k] = v
        if k == n:
            break
        # 1. half step of the exact z flow (its decay factor is the one the previous step's
        #    second half used: same x', so one exp per step)
        if k == 0:
            ez = np.exp(-a0 * abs(v2 - v1) * 0.5 * h)
        z = _z_relax(z, v2 - v1, a0, ez)
        # 2. RK4 on the car with z frozen: (2) is then fz + cv x' - cz |x'|
        dm = d_half[2 * k + 1]
        de = d_half[2 * k + 2]
        fz = (dp[0] + dp[1] * v) * z
        cv = dp[2] + dp[3] + dp[4] * v
        cz = dp[2] * a0 * z
        k1x1, k1x2 = v1, v2
        xr = v2 - v1
        k1v1, k1v2 = _accelerations(x1, x2, v1, v2, d, fz + cv * xr - cz * abs(xr), car)
        y1 = x1 + 0.5 * h * k1x1
        y2 = x2 + 0.5 * h * k1x2
        w1 = v1 + 0.5 * h * k1v1
        w2 = v2 + 0.5 * h * k1v2
        k2x1, k2x2 = w1, w2
        xr = w2 - w1
        k2v1, k2v2 = _accelerations(y1, y2, w1, w2, dm, fz + cv * xr - cz * abs(xr), car)
        y1 = x1 + 0.5 * h * k2x1
        y2 = x2 + 0.5 * h * k2x2
        w1 = v1 + 0.5 * h * k2v1
        w2 = v2 + 0.5 * h * k2v2
        k3x1, k3x2 = w1, w2
        xr = w2 - w1
        k3v1, k3v2 = _accelerations(y1, y2, w1, w2, dm, fz + cv * xr - cz * abs(xr), car)
        y1 = x1 + h * k3x1
        y2 = x2 + h * k3x2
        w1 = v1 + h * k3v1
        w2 = v2 + h * k3v2
        k4x1, k4x2 = w1, w2
        xr = w2 - w1
        k4v1, k4v2 = _accelerations(y1, y2, w1, w2, de, fz + cv * xr - cz * abs(xr), car)
        x1 += h / 6.0 * (k1x1 + 2.0 * k2x1 + 2.0 * k3x1 + k4x1)
        x2 += h / 6.0 * (k1x2 + 2.0 * k2x2 + 2.0 * k3x2 + k4x2)
        v1 += h / 6.0 * (k1v1 + 2.0 * k2v1 + 2.0 * k3v1 + k4v1)
        v2 += h / 6.0 * (k1v2 + 2.0 * k2v2 + 2.0 * k3v2 + k4v2)
        # 3. second half step of the exact z flow
        ez = np.exp(-a0 * abs(v2 - v1) * 0.5 * h)
        z = _z_relax(z, v2 - v1, a0, ez)
    return z


def _car_vector(car: QuarterCar) -> np.ndarray:
    """``[m1, m2, c, k1, k2, 1/m1, 1/m2]`` for the kernel (no division in the loop)."""
    return np.concatenate([car.as_array(), [1.0 / car.m1, 1.0 / car.m2]])


@dataclass
class SimulationResult:
    """Time series of one simulation (SI units, see :data:`SIGNALS` / ``UNITS``).

    Attributes
    ----------
    t, d, x1, x2, x1_dot, x2_dot, x2_ddot, z, f, v : ndarray, shape (n,)
        Time [s], road [m], wheel and body displacement [m] and velocity [m/s], body
        acceleration [m/s^2], damper internal state [m], damper force [N], voltage [V].
    record : dict[str, ndarray]
        The controller's recorded internal signals (e.g. parameter estimates), by name.
    car, damper, controller, road : objects used (for configuration and metrics).
    dt : float
        Step [s].
    """

    t: np.ndarray
    d: np.ndarray
    x1: np.ndarray
    x2: np.ndarray
    x1_dot: np.ndarray
    x2_dot: np.ndarray
    x2_ddot: np.ndarray
    z: np.ndarray
    f: np.ndarray
    v: np.ndarray
    record: dict[str, np.ndarray] = field(default_factory=dict)
    car: QuarterCar | None = None
    damper: object = None
    controller: Controller | None = None
    road: object = None
    dt: float = 0.0

    def signals(self) -> dict[str, np.ndarray]:
        """The recorded time series (and controller records), by name."""
        out = {name: getattr(self, name) for name in SIGNALS}
        out.update(self.record)
        return out

    def metrics(self, t0: float = -np.inf, t1: float = np.inf) -> dict[str, float]:
        """J1-J6 (30)-(33) over ``t0 <= t <= t1``; see :func:`semiactive.metrics.indices`."""
        from .metrics import indices

        return indices(self, t0, t1)

    def to_npz(self, path: str | Path) -> None:
        """Save all series (plus controller records) to a compressed ``.npz`` file."""
        np.savez_compressed(path, **self.signals())

    def to_csv(self, path: str | Path) -> None:
        """Save all series to CSV; the header names each column with its unit, e.g. ``x2[m]``."""
        sig = self.signals()
        header = ",".join(f"{n}[{UNITS[n]}]" if n in UNITS else n for n in sig)
        data = np.column_stack(list(sig.values()))
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.10g")

    def config(self) -> dict:
        """Everything needed to repeat the run (car, damper, controller, road, dt)."""
        from . import __version__

        return {
            "car": self.car.to_dict() if self.car else None,
            "damper": {**self.damper.to_dict(), "v_max": self.damper.v_max}
            if self.damper
            else None,
            "controller": self.controller.to_config() if self.controller else None,
            "road": self.road.to_config() if hasattr(self.road, "to_config") else None,
            "dt": self.dt,
            "duration": float(self.t[-1] - self.t[0]),
            "version": __version__,
        }

    def to_json_config(self, path: str | Path) -> None:
        """Write :meth:`config` as JSON."""
        Path(path).write_text(json.dumps(self.config(), indent=2))


def simulate(
    road,
    controller: Controller | None = None,
    *,
    duration: float,
    dt: float = 1e-4,
    car: QuarterCar | None = None,
    damper=None,
    x0=None,
    z0: float = 0.0,
) -> SimulationResult:
    """Simulate the quarter car with an MR damper and a controller on a road.

    Parameters
    ----------
    road : Road
        Any object with ``profile(t) -> d`` [m] (see :mod:`semiactive.roads`).
    controller : Controller, optional
        Default :class:`~semiactive.controllers.Passive` (``v = 0``).
    duration : float
        Simulated time [s], > 0 (keyword-only, no default: it always matters).
    dt : float
        Fixed step [s], > 0. The default 1e-4 s is what the convergence tests validate.
    car : QuarterCar, optional
        Default :class:`~semiactive.vehicle.QuarterCar` ().
    damper : ModifiedLuGre or LinearDamper, optional
        Default :func:`~semiactive.dampers.default_damper`.
    x0 : array_like, shape (4,), optional
        Initial ``[x1, x2, x1', x2']`` [m, m, m/s, m/s]; default rest at equilibrium.
    z0 : float
        Initial damper internal state [m].

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> from semiactive import simulate, roads
    >>> res = simulate(roads.BumpRoad(), duration=2.0, dt=1e-4)
    >>> res.t.shape
    (20001,)
    """
    duration = check_positive("duration", duration)
    dt = check_positive("dt", dt)
    controller = Passive() if controller is None else controller
    car = QuarterCar() if car is None else car
    damper = default_damper() if damper is None else damper
    n = int(round(duration / dt))
    if n < 1:
        raise InputError(f"duration {duration} s is shorter than one step dt = {dt} s")
    if n > 50_000_000:
        raise InputError(f"duration/dt = {n} steps is too many (limit 5e7); increase dt")
    x0 = np.zeros(4) if x0 is None else np.array(x0, dtype=float).reshape(4)
    t_half = np.arange(2 * n + 1) * (0.5 * dt)
    d_half = np.ascontiguousarray(road.profile(t_half), dtype=float)
    if d_half.shape != t_half.shape or not np.all(np.isfinite(d_half)):
        raise InputError(f"road {getattr(road, 'name', road)!r} returned non-finite values")
    kernel = controller.kernel
    if KERNEL_SIGNATURE not in getattr(kernel, "nopython_signatures", ()):
        raise TypeError(
            f"controller {controller.name!r}: its kernel must be compiled with "
            "@semiactive.controllers.controller_kernel (signature KERNEL_SIGNATURE)"
        )
    rec = np.zeros((n + 1, len(controller.record_names)))
    out = np.empty((9, n + 1))
    cs = np.array(controller.initial_state(), dtype=float)  # a fresh, contiguous copy
    _run(
        x0, float(z0), d_half, dt, n, _car_vector(car), damper.kernel_params(),
        float(damper.v_max), kernel, np.ascontiguousarray(controller.params(), dtype=float),
        cs, rec, out,
    )  # fmt: skip
    t = t_half[::2].copy()
    return SimulationResult(
        t, *out, record={name: rec[:, i] for i, name in enumerate(controller.record_names)},
        car=car, damper=damper, controller=controller, road=road, dt=dt,
    )  # fmt: skip
