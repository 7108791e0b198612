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
from dataclasses import dataclass

import numpy as np

from semiactive.core.errors import InputError
from semiactive.models.dampers import DEFAULT_RESISTANCE

__all__ = [
    "INDEX_NAMES",
    "WK",
    "comfort_indices",
    "iso2631_we",
    "iso2631_wk",
    "standard_indices",
    "standard_indices_by_window",
    "wk_weighted",
    "we_weighted",
    "WE",
    "ROTATION_FACTORS",
    "DRIVER_SEAT",
    "SeatPoint",
    "seat_acceleration",
    "seat_displacement",
    "seat_row",
    "tyre_loads",
    "vehicle_indices",
    "vehicle_indices_by_window",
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
        A :class:`~semiactive.sim.engine.SimulationResult` (any vehicle, recorded at every step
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
        if weight is None:
            raise InputError("indices of recorded series (a mapping) need weight=, the static "
                             "tyre load w_qcar [N] of J5")  # fmt: skip
        weights = [float(weight)]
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


# -- standard comfort and road-holding metrics ---------------------------------------------------
WK = {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63, "f5": 2.37, "Q5": 0.91,
      "f6": 3.35, "Q6": 0.91}  # fmt: skip
"""Parameters [Hz] of the ISO 2631-1 Wk weighting (vertical whole-body), as ISO 8041 defines
its analog filter: band limits f1, f2 (second-order Butterworth), acceleration-velocity
transition f3, f4, Q4, upward step f5, Q5, f6, Q6; gain 1."""

WE = {"f1": 0.4, "f2": 100.0, "f3": 1.0, "f4": 1.0, "Q4": 0.63, "f5": math.inf, "Q5": 1.0,
      "f6": math.inf, "Q6": 1.0}  # fmt: skip
"""Parameters [Hz] of the ISO 2631-1 We weighting (rotational whole-body vibration), as ISO
8041 defines it: the band limits of :data:`WK`, an acceleration-velocity transition at 1 Hz
(Q4 0.63), no upward step (f5 = f6 = infinity); gain 1."""

ROTATION_FACTORS = {"roll": 0.63, "pitch": 0.40, "yaw": 0.20}
"""ISO 2631-1 axis multiplying factors ``k`` [m/rad] of rotational vibration on the seat
surface of a seated person (comfort): ``rx`` (roll) 0.63, ``ry`` (pitch) 0.40, ``rz`` (yaw)
0.20. A rotational axis's weighted value ``k a_w`` [m/s^2] is then summed with the
translational ones into the point vibration total value."""


def _iso8041_response(f_hz, par: dict[str, float]) -> np.ndarray:
    """The analog weighting of ISO 8041 with the parameters ``par`` (:data:`WK`, :data:`WE`):
    ``H(s) = Hh Hl Ht Hs`` with ``Hh = s^2 / (s^2 + sqrt2 w1 s + w1^2)``, ``Hl = w2^2 / (s^2 +
    sqrt2 w2 s + w2^2)``, ``Ht = (w4^2 / w3) (s + w3) / (s^2 + w4 s / Q4 + w4^2)``, ``Hs = (s^2 +
    w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)`` (1 without an upward step), ``w_i = 2 pi
    f_i``."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    w = {k: 2.0 * np.pi * v for k, v in par.items() if k.startswith("f")}
    hh = s**2 / (s**2 + math.sqrt(2.0) * w["f1"] * s + w["f1"] ** 2)
    hl = w["f2"] ** 2 / (s**2 + math.sqrt(2.0) * w["f2"] * s + w["f2"] ** 2)
    ht = (w["f4"] ** 2 / w["f3"]) * (s + w["f3"]) / (s**2 + w["f4"] * s / par["Q4"] + w["f4"] ** 2)
    if math.isinf(par["f5"]):
        return hh * hl * ht
    hs = (s**2 + w["f5"] * s / par["Q5"] + w["f5"] ** 2) / (
        s**2 + w["f6"] * s / par["Q6"] + w["f6"] ** 2)  # fmt: skip
    return hh * hl * ht * hs


def iso2631_wk(f_hz) -> np.ndarray:
    """Complex response of the ISO 2631-1 Wk weighting (vertical) at the frequencies ``f_hz``
    [Hz]: the analog filter of ISO 8041 with :data:`WK`.

    Examples
    --------
    >>> round(float(abs(iso2631_wk(5.0))), 3)   # the standard's table: 1.039
    1.039
    """
    return _iso8041_response(f_hz, WK)


def iso2631_we(f_hz) -> np.ndarray:
    """Complex response of the ISO 2631-1 We weighting (rotational: pitch, roll, yaw) at the
    frequencies ``f_hz`` [Hz]: the analog filter of ISO 8041 with :data:`WE`.

    Examples
    --------
    >>> round(float(abs(iso2631_we(1.0))), 3)   # the standard's table: 0.880
    0.88
    """
    return _iso8041_response(f_hz, WE)


def _weighted(a: np.ndarray, dt: float, response) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    n = a.size
    spec = np.fft.rfft(a, 2 * n)
    return np.fft.irfft(spec * response(np.fft.rfftfreq(2 * n, dt)), 2 * n)[:n]


def wk_weighted(a: np.ndarray, dt: float) -> np.ndarray:
    """The Wk-weighted acceleration of the uniformly sampled ``a`` [m/s^2] (sample time ``dt``
    [s]), filtered in the frequency domain by :func:`iso2631_wk` (the analog response sampled
    at the FFT's frequencies, no bilinear warping; the record is padded with zeros to twice its
    length, so the filter starts from rest and the wrap-around of the impulse response's tail,
    which decays with the 0.4 Hz high-pass, stays below the record's end for records of more than
    a few seconds)."""
    return _weighted(a, dt, iso2631_wk)


def we_weighted(alpha: np.ndarray, dt: float) -> np.ndarray:
    """The We-weighted angular acceleration of the uniformly sampled ``alpha`` [rad/s^2], as
    :func:`wk_weighted` with :func:`iso2631_we`."""
    return _weighted(alpha, dt, iso2631_we)


def comfort_indices(a: np.ndarray, dt: float) -> dict[str, float]:
    """ISO 2631-1 comfort of a body acceleration record: ``a_w`` [m/s^2], the RMS of the
    Wk-weighted acceleration, and the vibration dose value ``vdv`` [m/s^1.75],
    ``(int a_w(t)^4 dt)^(1/4)``."""
    return _weighted_comfort(wk_weighted(a, dt), dt)


def _weighted_comfort(aw: np.ndarray, dt: float) -> dict[str, float]:
    """``a_w`` and ``vdv`` of an already Wk-weighted acceleration ``aw``."""
    return {"a_w": float(np.sqrt(np.mean(aw**2))), "vdv": float((np.sum(aw**4) * dt) ** 0.25)}


def standard_indices(result, t0: float = -np.inf, t1: float = np.inf,
                     resistance: float | None = None) -> dict[str, float]:  # fmt: skip
    """The standard comfort and road-holding metrics of a quarter-car run over ``t0 <= t <=
    t1`` (from its record, which must be uniformly sampled):

    * ``a_w`` [m/s^2] and ``vdv`` [m/s^1.75]: ISO 2631-1 of ``x2''`` (as
      :func:`comfort_indices`, with the whole record Wk-weighted from rest and then cut to the
      window);
    * ``tyre_load`` [-]: RMS dynamic tyre load ``k1 (x1 - d)`` over the static load
      ``(m1 + m2) g`` (road holding; a peak of 1 would mean the wheel leaves the road);
    * ``susp_rms``, ``susp_peak`` [m]: RMS and largest ``|x2 - x1|`` (rattle space);
    * ``power`` [W]: mean electric power ``v^2 / R`` of the coil (``R`` = ``resistance``,
      default the RD-1005-3's 5 ohm).
    """
    return standard_indices_by_window(result, {"window": (t0, t1)}, resistance)["window"]


def standard_indices_by_window(
    result, windows: dict[str, tuple[float, float]], resistance: float | None = None
) -> dict[str, dict[str, float]]:
    """:func:`standard_indices` of each window ``{name: (t0, t1)}`` [s] of one run, with the
    record Wk-weighted once."""
    car = result.vehicle
    if car is None or car.name != "quarter":
        raise InputError("standard_indices: a quarter-car result is needed")
    t = np.asarray(result.t)
    dt = float(result.record_dt)
    sig = result.signals
    r = DEFAULT_RESISTANCE if resistance is None else float(resistance)
    # Wk weights the whole record from rest, then the window is taken (a window's a_w does not
    # restart the filter: the same as the bound's cost, semiactive.control.optimal.bound_cost)
    aw_all = wk_weighted(sig["x2_ddot"], dt)
    out = {}
    for name, (t0, t1) in windows.items():
        m = (t >= t0) & (t <= t1)
        if m.sum() < 2:
            raise InputError(f"standard_indices: fewer than 2 samples in [{t0}, {t1}] s")
        x1, x2, d = sig["x1"][m], sig["x2"][m], sig["d"][m]
        stroke = x2 - x1
        row = _weighted_comfort(aw_all[m], dt)
        row["tyre_load"] = float(np.sqrt(np.mean((car.k1 * (x1 - d)) ** 2)) / car.weight)
        row["susp_rms"] = float(np.sqrt(np.mean(stroke**2)))
        row["susp_peak"] = float(np.max(np.abs(stroke)))
        row["power"] = float(np.mean(sig["v"][m] ** 2) / r)
        out[name] = row
    return out


@dataclass(frozen=True)
class SeatPoint:
    """Where a passenger sits on the body: ``x`` [m] ahead of the centre of gravity, ``y`` [m]
    to its left (the quarter car has neither; the half car no ``y``)."""

    x: float = 0.0
    y: float = 0.0

    def __post_init__(self) -> None:
        for n in ("x", "y"):
            v = getattr(self, n)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > 10.0:
                raise InputError(f"seat {n} = {v!r} m: a finite distance within 10 m of the "
                                 "centre of gravity")  # fmt: skip


DRIVER_SEAT = SeatPoint(x=-0.30, y=0.37)
"""The default seat of :func:`vehicle_indices`: the driver of a left-hand-drive passenger car,
0.30 m behind the centre of gravity (1.31 m behind the front axle of the default car, whose
centre of gravity is 1.011 m behind it) and 0.37 m left of the centre line (half-way to the left
wheels of its 1.51 m track)."""


def seat_row(vehicle, seat: SeatPoint = DRIVER_SEAT) -> np.ndarray:
    """The seat's vertical motion as a row over the coordinates ``q``
    (:meth:`~semiactive.models.vehicles.Vehicle.body_point` at the seat)."""
    return vehicle.body_point(seat.x, seat.y)


def seat_acceleration(vehicle, signals, seat: SeatPoint = DRIVER_SEAT) -> np.ndarray:
    """The vertical acceleration [m/s^2] at ``seat`` on the body (:func:`seat_row` times the
    body's accelerations), from a result's ``signals``."""
    return _at_seat(vehicle, signals, seat, "_ddot")


def seat_displacement(vehicle, signals, seat: SeatPoint = DRIVER_SEAT) -> np.ndarray:
    """The vertical displacement [m] at ``seat`` from static equilibrium (:func:`seat_row`
    times the body's coordinates; the quarter car's ``x2``), from a result's ``signals``."""
    return _at_seat(vehicle, signals, seat, "")


def _at_seat(vehicle, signals, seat: SeatPoint, suffix: str) -> np.ndarray:
    """:func:`seat_row` times the body's signals ``<coordinate><suffix>``."""
    row = seat_row(vehicle, seat)
    body = vehicle.body_coordinates
    out = signals[f"{vehicle.coordinates[body[0]]}{suffix}"] * row[body[0]]
    return out + sum(row[b] * signals[f"{vehicle.coordinates[b]}{suffix}"] for b in body[1:])


def tyre_loads(vehicle, signals) -> list[np.ndarray]:
    """Each wheel's dynamic tyre load over its static load [-], ``k_tyre (x_wheel - d) / w_j``
    (``k_tyre = -L[w, r]``, ``w_j`` :meth:`~semiactive.models.vehicles.Vehicle.corner_loads`),
    from a result's ``signals``, in the order of the dampers."""
    _, _, _, _, L = vehicle.matrices()
    loads = vehicle.corner_loads()
    roads = [ri.name for ri in vehicle.road_inputs()]
    return [-L[w, r] * (signals[vehicle.coordinates[w]] - signals[roads[r]]) / loads[j]
            for j, (w, r) in enumerate(zip(vehicle.wheel_coordinates, vehicle.wheel_inputs,
                                           strict=True))]  # fmt: skip


def vehicle_indices(result, t0: float = -np.inf, t1: float = np.inf,
                    seat: SeatPoint = DRIVER_SEAT,
                    resistance: float | None = None) -> dict[str, float]:  # fmt: skip
    """ISO 2631-1 comfort and road holding of a run of any vehicle over ``t0 <= t <= t1``
    (from its record, uniformly sampled; each signal weighted from rest, then cut to the
    window):

    * ``seat_a_w`` [m/s^2], ``seat_vdv`` [m/s^1.75]: the vertical acceleration at ``seat``
      (``heave'' + x pitch'' + y roll''``; on the quarter car the body's ``x2''``), Wk-weighted;
    * ``pitch_a_w``, ``roll_a_w`` [m/s^2] and ``pitch_vdv``, ``roll_vdv``: the angular
      accelerations We-weighted, times the axis factors :data:`ROTATION_FACTORS` (0.40 and
      0.63 m/rad), where the car has them;
    * ``a_v`` [m/s^2]: the point vibration total value ``sqrt(sum a_w^2)`` over those axes;
    * ``pitch_rms``, ``roll_rms`` [rad];
    * per wheel ``tyre_load_<name>`` [-]: the RMS dynamic tyre load over the static one
      (:meth:`~semiactive.models.vehicles.Vehicle.corner_loads`);
    * per damper ``stroke_rms_<name>``, ``stroke_peak_<name>`` [m];
    * ``power`` [W]: the coils' mean electric power ``sum v^2 / R`` (``R`` default 5 ohm).

    Names on the quarter car have no suffix (``tyre_load``, ``stroke_rms``, ...).
    """
    return vehicle_indices_by_window(result, {"window": (t0, t1)}, seat, resistance)["window"]


def vehicle_indices_by_window(
    result, windows: dict[str, tuple[float, float]], seat: SeatPoint = DRIVER_SEAT,
    resistance: float | None = None,
) -> dict[str, dict[str, float]]:  # fmt: skip
    """:func:`vehicle_indices` of each window ``{name: (t0, t1)}`` [s] of one run."""
    car = result.vehicle
    if car is None:
        raise InputError("vehicle_indices: a simulation result is needed")
    t = np.asarray(result.t)
    dt = float(result.record_dt)
    sig = result.signals
    r = DEFAULT_RESISTANCE if resistance is None else float(resistance)
    coords = car.coordinates
    body = [coords[b] for b in car.body_coordinates]
    weighted = {"seat": wk_weighted(seat_acceleration(car, sig, seat), dt)}
    for b in body[1:]:
        weighted[b] = ROTATION_FACTORS[b] * we_weighted(sig[f"{b}_ddot"], dt)
    _, _, _, H, _ = car.matrices()  # damper j's stroke x_j = H[:, j]^T q
    tyres = tyre_loads(car, sig)
    out = {}
    for name, (t0, t1) in windows.items():
        m = (t >= t0) & (t <= t1)
        if m.sum() < 2:
            raise InputError(f"vehicle_indices: fewer than 2 samples in [{t0}, {t1}] s")
        row: dict[str, float] = {}
        for axis, aw in weighted.items():
            c = _weighted_comfort(aw[m], dt)
            row[f"{axis}_a_w"], row[f"{axis}_vdv"] = c["a_w"], c["vdv"]
        row["a_v"] = float(math.sqrt(sum(row[f"{axis}_a_w"] ** 2 for axis in weighted)))
        for b in body[1:]:
            row[f"{b}_rms"] = float(np.sqrt(np.mean(sig[b][m] ** 2)))
        for j, load in enumerate(tyres):
            row[car.damper_signal("tyre_load", j)] = float(np.sqrt(np.mean(load[m] ** 2)))
        power = 0.0
        for j in range(car.n_dampers):
            stroke = sum(H[i, j] * sig[c][m] for i, c in enumerate(coords) if H[i, j] != 0.0)
            row[car.damper_signal("stroke_rms", j)] = float(np.sqrt(np.mean(stroke**2)))
            row[car.damper_signal("stroke_peak", j)] = float(np.max(np.abs(stroke)))
            power += float(np.mean(sig[car.damper_signal("v", j)][m] ** 2) / r)
        row["power"] = power
        out[name] = row
    return out


def voltage_variation(t: np.ndarray, v: np.ndarray, t0: float = -np.inf,
                      t1: float = np.inf) -> float:  # fmt: skip
    """Chattering measure: the total variation of the voltage per second [V/s] over ``t0 <= t
    <= t1``, ``sum |v[k+1] - v[k]| / (t_last - t_first)``. A smooth command of amplitude ``A``
    at frequency ``f`` scores about ``4 A f``; switching between 0 and ``v_max`` every few
    steps scores ``v_max / dt`` in order of magnitude.

    >>> t = np.linspace(0.0, 1.0, 1001)
    >>> round(voltage_variation(t, 1.0 + np.sin(2 * np.pi * t)), 3)  # 4 A f with A = 1, f = 1
    4.0
    """
    m = (t >= t0) & (t <= t1)
    tm, vm = t[m], v[m]
    if tm.size < 2:
        return math.nan
    return float(np.sum(np.abs(np.diff(vm))) / (tm[-1] - tm[0]))
