"""Wheelbase preview: the rear dampers act on the road the front wheels have just met.

On a car driving straight, a rear wheel meets the road its front wheel met ``wheelbase /
speed`` seconds earlier (0.14 s for the default car at 20 m/s). The law ``wheelbase-preview``
estimates the road under each front wheel from that corner's sensors, keeps the estimates of
the last ``wheelbase / speed`` seconds, and gives the rear dampers the optimal feed-forward of
the road they are about to meet; the front dampers run ``lqr-clipped`` (the whole car's LQR,
:func:`~semiactive.control.laws.lqr_design`) fed by the same estimates.

**The road estimate** (:func:`road_estimator`). The front wheel's row of (1),
``M_ww x_w'' + C_w q' + K_w q + H_w f + L_w,i d_i = 0``, gives the road under it from what its
corner's sensors read: the wheel's accelerometer ``x_w''``, its displacement ``x_w`` and
velocity (the wheel channels the standard laws read), the stroke and rod velocity and the load
cell ``f`` of its damper:

.. math::

    \\hat d_i = -\\big(M_{ww} \\ddot x_w + C_w \\dot q + K_w q + H_w f\\big) / L_{w,i}

(on the half car ``d^ = x_w + (m_w x_w'' - k_s x - c x' - f) / k_t``: the tyre's deflection from
the wheel's force balance). It is exact with exact sensors, and its noise is the sensors' noise
through these coefficients (:func:`estimate_noise`). The road under a rear wheel, at ``t`` and
over the next ``tau = wheelbase / speed`` seconds, is then the front estimate of ``t - tau``
to ``t``; the delay is rounded to a whole number of control periods (at most half a period:
0.05 ms, 1 mm of road at 20 m/s, with the default 1e-4 s). Before the car has covered its
wheelbase the rear road is taken as 0, where the run starts.

**The preview gain.** With ``xi = [q - S d, q']`` (:func:`~semiactive.control.laws.
static_shift`), ``xi' = A xi + B f + E d'`` where ``E = [-S; 0]``, and the LQR criterion of
``lqr-clipped``, the optimal force for a road rate ``d_r'`` known over ``[t, t + tau]`` (and
of zero mean beyond) is (Tomizuka, ASME J. Dyn. Sys. Meas. Control 98, 1976, in continuous
time)

.. math::

    f = -K \\xi - R^{-1} B^T g, \\qquad g(t) = \\int_0^\\tau e^{A_c^T s} P E_r \\, d_r'(t + s)
    \\, ds, \\qquad A_c = A - B K,

integrated by parts so that it needs the road itself, not its rate: ``g = G(tau) d_r(t + tau) -
G(0) d_r(t) - A_c^T int_0^tau G(s) d_r(t + s) ds`` with ``G(s) = e^{A_c^T s} P E_r``; the
integral by the trapezoidal rule on the estimates, one per control period. Only the rear
dampers get the feed-forward (``preview_front=True`` gives it to every damper: the whole car's
optimal preview). The criterion is ``lqr-clipped``'s with softer stroke and tyre terms
(:func:`preview_weights`): with its own, the feed-forward helped on some roads and hurt on
others. The force is then clipped to what the damper can produce (``f x' > 0``) and
turned into a voltage by the inverse model (34) with the observer ``z^`` (17), as
``lqr-clipped`` does. The law reads no road sensor.

Measured on the default half car (the benchmark guide): the feed-forward lowers the driver's
seat's ``a_v`` by 0.4-1.5 % on ISO C against the same law without it (:func:`preview_weights`),
and the law closes 3 % of the gap between the best other causal law and the bound; the rear
dampers knowing their road perfectly, with the front ones run as this law runs them, closed
21-30 % (the bound with the front voltages fixed, ``optimal_preview(..., fixed=...)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from semiactive.control.controllers import LuGreLike, controller_kernel
from semiactive.control.corners import C_XD, corner_signal, corner_wiring
from semiactive.control.laws import CorneredLaw, lqr_design, static_shift
from semiactive.core.errors import InputError
from semiactive.core.layout import Layout
from semiactive.models.damper_kernels import LUGRE_ARRAY, track_force

__all__ = [
    "WheelbasePreview",
    "estimate_noise",
    "preview_gains",
    "preview_layout",
    "preview_sources",
    "preview_weights",
    "road_estimator",
    "STROKE_TYRE_RELAXATION",
]


STROKE_TYRE_RELAXATION = 0.3
"""The preview law's criterion is ``lqr-clipped``'s with the stroke and tyre weights times this
(acceptable stroke 67 mm and tyre deflection 17 mm instead of 20 and 5; see
:func:`preview_weights`)."""


def preview_weights():
    """The LQR weights of ``wheelbase-preview``: those of ``lqr-clipped``
    (:class:`~semiactive.control.hinf.HinfWeights`) with the stroke and tyre weights times
    :data:`STROKE_TYRE_RELAXATION`. Chosen on ISO C seed 0 (the tuning seed) between 1 and 0.3
    for that factor (the force weight kept: 0.3 and 0.1 times it gained 0.3 % more on seed 0,
    not tried on the others): with ``lqr-clipped``'s own weights
    the feed-forward moved the driver's seat's ``a_v`` by +0.9 % on seed 0, +0.3 % on seed 1,
    -2.0, -1.1, -1.2 % on seeds 2-4 and +0.4 % on the bump; with these, -1.0 % on seed 0 and
    -0.9, -1.5, -0.4, -0.8 % on the held-out seeds 1-4, 0.0 % on the bump (against the same
    law without the feed-forward, 2 s at 20 m/s, dt = 1e-4 s)."""
    from dataclasses import replace

    from semiactive.control.hinf import HinfWeights

    w = HinfWeights()
    return replace(w, susp=w.susp * STROKE_TYRE_RELAXATION, tyre=w.tyre * STROKE_TYRE_RELAXATION)


def road_estimator(vehicle) -> np.ndarray:
    """``E`` (``inputs x measurements``): the estimate of road input ``i`` is ``E[i] @ meas``
    (:meth:`~semiactive.models.vehicles.Vehicle.measurement_layout`) for each input without
    delay (the front wheels'), from its wheel's row of (1) (see the module docstring), written
    in the corner's sensors: the wheel's displacement, velocity and accelerometer, the dampers'
    strokes, rod velocities and load cells (``K_w q = sum_j a_j x_j + b x_w`` and likewise
    ``C_w q'``, exact for these cars: their suspension forces on a wheel are its dampers'
    spring and parasitic damping, the tyre's acting on the wheel alone). Rows of the delayed
    inputs are 0 (they are the front estimates, later). A car whose wheel rows cannot be
    written so is an :class:`InputError`."""
    M, C, K, H, L = vehicle.matrices()
    lay = vehicle.measurement_layout()
    inputs = vehicle.road_inputs()
    out = np.zeros((len(inputs), lay.size))
    for k, (w, i) in enumerate(zip(vehicle.wheel_coordinates, vehicle.wheel_inputs,
                                   strict=True)):  # fmt: skip
        if inputs[i].delay != 0.0:
            continue
        others = [j for j in range(vehicle.n_dof) if j != w]
        if np.count_nonzero(L[w]) != 1 or np.any(M[w, others] != 0.0):
            raise InputError(f"wheelbase-preview: the {vehicle.name} car's wheel "
                             f"{vehicle.coordinates[w]} is not driven by its road "
                             "alone")  # fmt: skip
        scale = -1.0 / L[w, i]
        basis = np.vstack([H.T, np.eye(vehicle.n_dof)[w]])  # the strokes, then x_w
        for row, strokes, own in ((K[w], "stroke", "q"), (C[w], "stroke_dot", "q_dot")):
            coef, *_ = np.linalg.lstsq(basis.T, row, rcond=None)
            tol = 1e-9 * np.abs(row).max()
            coef[np.abs(coef) < tol] = 0.0  # (least squares' rounding: no other sensor)
            if not np.allclose(basis.T @ coef, row, rtol=0, atol=tol):
                raise InputError(f"wheelbase-preview: the {vehicle.name} car's wheel "
                                 f"{vehicle.coordinates[w]} row of K or C is not a sum of "
                                 "its strokes and its own motion")  # fmt: skip
            out[i, lay.slice(strokes)] = scale * coef[:-1]
            out[i, lay.offset(own) + w] = scale * coef[-1]
        out[i, lay.slice("f_meas")] = scale * H[w]
        out[i, lay.offset("wheel_ddot") + k] = scale * M[w, w]
    return out


def estimate_noise(vehicle, sensor_noise: dict[str, float]) -> np.ndarray:
    """The standard deviation [m] of each front road estimate for white sensor noise of the
    standard deviations ``sensor_noise`` (by measurement name, SI units; the engine's
    ``sensor_noise``): ``sqrt(sum_k E_ik^2 sigma_k^2)``."""
    names = vehicle.measurement_names()
    sigma = np.array([float(sensor_noise.get(n, 0.0)) for n in names])
    return np.sqrt((road_estimator(vehicle) ** 2) @ sigma**2)


def preview_sources(vehicle, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """For each road input, the input without delay on its track (``source``) and its delay
    after it in control periods ``dt`` [s] (``lag``, rounded; 0 for the front inputs).
    :class:`InputError` for a car with no delayed input (no rear wheel to preview)."""
    inputs = vehicle.road_inputs()
    source = np.zeros(len(inputs), dtype=np.int64)
    lag = np.zeros(len(inputs), dtype=np.int64)
    for i, ri in enumerate(inputs):
        fronts = [k for k, o in enumerate(inputs) if o.track == ri.track and o.delay == 0.0]
        if len(fronts) != 1:
            raise InputError(f"wheelbase-preview: the {vehicle.name} car's road input "
                             f"{ri.name} has no front input on its track")  # fmt: skip
        source[i], lag[i] = fronts[0], round(ri.delay / dt)
    if not np.any(lag > 0):
        raise InputError(f"wheelbase-preview needs a car with rear wheels that follow the front "
                         f"ones (a half or full car), not the {vehicle.name} car")  # fmt: skip
    return source, lag


def preview_gains(vehicle, dt: float, weights=None, front: bool = False) -> np.ndarray:
    """``W`` (``dampers x inputs x (lag + 1)``): the feed-forward force of damper ``j`` is
    ``-sum_i sum_l W[j, i, l] d^_src(i)(t - l dt)`` over the delayed inputs ``i`` and the lags
    ``l = 0 .. lag_i`` of their source's estimates (see the module docstring; ``dt`` the
    control period [s]). Rows of the front dampers are 0 unless ``front``."""
    from scipy.linalg import expm

    design = lqr_design(vehicle, weights)
    S = static_shift(vehicle)
    source, lag = preview_sources(vehicle, dt)
    n2, m = design.A.shape[0], design.B.shape[1]
    Act = (design.A - design.B @ design.K).T
    gain = np.linalg.solve(design.R, design.B.T)  # R^-1 B^T
    phi = expm(Act * dt)
    W = np.zeros((m, len(lag), int(lag.max()) + 1))
    for i in np.flatnonzero(lag > 0):
        n_lag = int(lag[i])
        E_r = np.concatenate([-S[:, i], np.zeros(n2 // 2)])
        G = np.empty((n_lag + 1, n2))  # G(k dt), s = k dt ahead of the rear wheel
        G[0] = design.P @ E_r
        for k in range(n_lag):
            G[k + 1] = phi @ G[k]
        c = np.full(n_lag + 1, dt)
        c[[0, -1]] = dt / 2  # the trapezoidal rule over [0, tau]
        vec = -(c[:, None] * G) @ Act.T  # -A_c^T int G(s) d(t + s) ds, per node
        vec[-1] += G[-1]  # + G(tau) d(t + tau)
        vec[0] -= G[0]  # - G(0) d(t)
        # node k (s = k dt) reads the source's estimate of lag l = n_lag - k
        W[:, i, : n_lag + 1] = (vec @ gain.T).T[:, ::-1]
    if not front:  # the dampers over a front wheel (whose road is not delayed)
        W[lag[corner_wiring(vehicle).roads()] == 0] = 0.0
    return W


def preview_layout(m: int, n: int, r: int, n_meas: int, n_ring: int,
                   wiring_size: int) -> Layout:  # fmt: skip
    """Parameters of the preview kernel for ``m`` dampers, ``n`` coordinates, ``r`` road
    inputs, ``n_meas`` measurements and rings of ``n_ring`` estimates: the damper model,
    ``v_max`` [V], the sizes, the LQR gain ``K`` (``m x 2n``) and shift ``S`` (``n x r``), the
    estimator ``E`` (``r x n_meas``), per input its ``source`` and ``lag``, per damper the
    input under its wheel (``road``) and whether it has a feed-forward (``ff``, 1 or 0), the
    feed-forward gains ``W`` (``m x r x n_ring``) and the corners' wiring."""
    return Layout(damper=LUGRE_ARRAY.size, v_max=1, n=1, r=1, n_meas=1, n_ring=1, K=m * 2 * n,
                  S=n * r, E=r * n_meas, source=r, lag=r, road=m, ff=m, W=m * r * n_ring,
                  wiring=wiring_size)  # fmt: skip


_PL = preview_layout(0, 0, 0, 0, 0, 0)
_P_DAMPER, _P_VMAX, _P_N, _P_R = (_PL.offset(k) for k in ("damper", "v_max", "n", "r"))
_P_NMEAS, _P_NRING, _P_K = (_PL.offset(k) for k in ("n_meas", "n_ring", "K"))


@njit(inline="always", error_model="numpy")
def _ring_at(s, m, n_ring, src, back):
    """The estimate of input ``src`` ``back`` decisions ago (state ``s``: ``z^`` per damper,
    the ring's head, then one ring of ``n_ring`` per input)."""
    head = int(s[m])
    return s[m + 1 + src * n_ring + (head - back) % n_ring]


@controller_kernel
def _preview_kernel(k, t, dt, meas, p, s, v, rec):
    """p = :func:`preview_layout`; s = [z^ per damper, head, rings]. Records per damper the
    road estimate under its wheel ``d_hat``, the LQR force ``f_lqr``, the feed-forward
    ``f_pre``, the wanted (dissipative) force ``f_c`` and ``z_hat``."""
    m, n, r = v.shape[0], int(p[_P_N]), int(p[_P_R])
    n_meas, n_ring = int(p[_P_NMEAS]), int(p[_P_NRING])
    o_s = _P_K + m * 2 * n
    o_e = o_s + n * r
    o_src = o_e + r * n_meas
    o_lag = o_src + r
    o_road = o_lag + r
    o_ff = o_road + m
    o_w = o_ff + m
    wiring = o_w + m * r * n_ring
    # the front estimates of this decision, into the rings
    head = (int(s[m]) + 1) % n_ring
    s[m] = head
    for i in range(r):
        if p[o_lag + i] == 0.0:
            est = 0.0
            for c in range(n_meas):
                est += p[o_e + i * n_meas + c] * meas[c]
            s[m + 1 + i * n_ring + head] = est
    for j in range(m):
        kj = _P_K + j * 2 * n
        acc = 0.0
        for i in range(n):
            xi = meas[i]  # q_i - (S d^)_i
            for q in range(r):
                d_q = _ring_at(s, m, n_ring, int(p[o_src + q]), int(p[o_lag + q]))
                xi -= p[o_s + i * r + q] * d_q
            acc += p[kj + i] * xi
        for i in range(n):
            acc += p[kj + n + i] * meas[n + i]
        f_lqr = -acc
        f_pre = 0.0
        for q in range(r if p[o_ff + j] == 1.0 else 0):
            n_lag = int(p[o_lag + q])
            src = int(p[o_src + q])
            wq = o_w + (j * r + q) * n_ring
            for back in range(n_lag + 1 if n_lag > 0 else 0):
                f_pre -= p[wq + back] * _ring_at(s, m, n_ring, src, back)
        f = f_lqr + f_pre
        xd = corner_signal(meas, p, wiring, j, C_XD)
        fc = f if f * xd > 0.0 else 0.0  # clipped to the dissipative set
        zh = s[j]
        v[j], s[j] = track_force(fc, zh, xd, p, _P_DAMPER, p[_P_VMAX], dt)  # (34), observer
        q = int(p[o_road + j])
        rec[j] = _ring_at(s, m, n_ring, int(p[o_src + q]), int(p[o_lag + q]))
        rec[m + j] = f_lqr
        rec[2 * m + j] = f_pre
        rec[3 * m + j] = fc
        rec[4 * m + j] = zh


@dataclass(frozen=True, eq=False)
class WheelbasePreview(CorneredLaw):
    """``wheelbase-preview``: ``lqr-clipped`` on road estimates from the front corners' sensors,
    and on the rear dampers the optimal feed-forward of the road the front wheels met
    ``wheelbase / speed`` earlier (see the module docstring).

    Parameters
    ----------
    K : ndarray
        LQR gain (``dampers x 2n``) on ``xi = [q - S d, q']``.
    shift : ndarray
        ``S`` (``n x road inputs``).
    estimator : ndarray
        ``E`` (``road inputs x measurements``), :func:`road_estimator`.
    source, lag : tuple of int
        Per road input, :func:`preview_sources`.
    W : ndarray
        Feed-forward gains (``dampers x road inputs x (max lag + 1)``), :func:`preview_gains`.
    damper : ModifiedLuGre
    preview_front : bool
        Whether the front dampers get the feed-forward too (``W`` has their rows).
    """

    K: np.ndarray
    shift: np.ndarray
    estimator: np.ndarray
    source: tuple[int, ...]
    lag: tuple[int, ...]
    W: np.ndarray
    damper: LuGreLike
    preview_front: bool = False
    name = "wheelbase-preview"
    record_bases = ("d_hat", "f_lqr", "f_pre", "f_c", "z_hat")
    record_base_units = ("m", "N", "N", "N", "m")
    kernel = staticmethod(_preview_kernel)

    @classmethod
    def from_setup(cls, setup):
        car, dt = setup.vehicle, setup.dt
        weights = setup.options.get("weights") or preview_weights()
        front = setup.options.get("preview_front", False)
        if not isinstance(front, bool):
            raise InputError(f"wheelbase-preview: preview_front must be true or false, got "
                             f"{front!r}")  # fmt: skip
        source, lag = preview_sources(car, dt)
        return cls(lqr_design(car, weights).K, static_shift(car), road_estimator(car),
                   tuple(int(x) for x in source), tuple(int(x) for x in lag),
                   preview_gains(car, dt, weights, front), setup.damper, front,
                   wiring=corner_wiring(car))  # fmt: skip

    @property
    def n_ring(self) -> int:
        """Estimates kept per input: the longest lag, plus one."""
        return int(max(self.lag)) + 1

    def params(self) -> np.ndarray:
        m, w = self.n_corners, self.wiring
        n, r = w.n_dof, w.n_roads
        E = np.asarray(self.estimator, dtype=float)
        W = np.asarray(self.W, dtype=float)
        if np.asarray(self.K).shape != (m, 2 * n) or E.shape != (r, w.n_meas) or W.shape != (
                m, r, self.n_ring):  # fmt: skip
            raise InputError(f"wheelbase-preview: K, the estimator or W does not fit the "
                             f"{w.vehicle} car")  # fmt: skip
        return preview_layout(m, n, r, w.n_meas, self.n_ring, w.size).pack(
            damper=self.damper.as_array(), v_max=self.damper.v_max, n=n, r=r, n_meas=w.n_meas,
            n_ring=self.n_ring, K=self.K, S=self.shift, E=E, source=self.source, lag=self.lag,
            road=self.wiring.roads(), ff=[float(np.any(W[j] != 0.0)) for j in range(m)], W=W,
            wiring=w.as_array())  # fmt: skip

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_corners + 1 + self.wiring.n_roads * self.n_ring)

    def to_config(self) -> dict:
        return {
            "controller": self.name,
            "lag_steps": list(self.lag),
            "preview_front": self.preview_front,
        }
