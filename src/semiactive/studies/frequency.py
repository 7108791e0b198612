"""Frequency-domain performance of a (nonlinear) semi-active quarter car, by Savaresi's method:
sinusoidal road inputs one frequency at a time, and the steady-state gains of body acceleration
and of dynamic tyre load (Savaresi et al., *Semi-Active Suspension Control Design for
Vehicles*, 2010; Poussot-Vassal et al., Annual Reviews in Control 36(1), 2012).

The road at frequency ``f`` is ``d(t) = A(f) sin(2 pi f t)`` with a constant road-velocity
amplitude ``A(f) = ROAD_VELOCITY / (2 pi f)``: the amplitude an ISO 8608 road (displacement
PSD falling as ``n^-2``) gives every frequency alike, from 6.4 mm at 0.5 Hz to 0.13 mm at 25 Hz.
The gain is the RMS of the output over the RMS of the road displacement, taken over whole
periods after a settling time: for a linear car it is the modulus of the transfer function.

On a half or full car (:func:`frequency_response` with ``vehicle``) the road is the same sine
under every wheel, the rear ones ``wheelbase / speed`` later (heave and pitch, as a car meets
a corrugated road); ``acc`` is the vertical acceleration at the driver's seat
(:data:`~semiactive.analysis.metrics.DRIVER_SEAT`), ``tyre`` the worst wheel's, and
``channels`` adds the heave, pitch and each wheel's gains. The full car also runs with its
right track half a period behind its left (roll): ``roll`` and ``seat_roll``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from semiactive.core.errors import InputError, check_positive

__all__ = [
    "CHANNEL_UNITS",
    "ROAD_VELOCITY",
    "FrequencyResponse",
    "band_indices",
    "crossing_frequency",
    "default_frequencies",
    "frequency_response",
    "shadd_crossing",
    "build_controller",
]

ROAD_VELOCITY = 0.02
"""Road-velocity amplitude of the sinusoidal inputs [m/s]."""
SETTLE_SECONDS = 3.0
"""Time [s] (at least 3 periods) left out before the gains are measured."""
MEASURE_PERIODS = 5
"""Whole periods over which the steady-state RMS values are taken (at least 0.5 s)."""


def default_frequencies(n: int = 30, f_lo: float = 0.5, f_hi: float = 25.0) -> np.ndarray:
    """``n`` frequencies [Hz] spaced logarithmically over ``[f_lo, f_hi]``."""
    return np.geomspace(f_lo, f_hi, n)


@dataclass(frozen=True)
class FrequencyResponse:
    """Steady-state gains of one controller.

    Attributes
    ----------
    f : ndarray
        Frequencies [Hz].
    amplitude : ndarray
        Road amplitudes [m].
    acc : ndarray
        Body acceleration gain ``RMS(x2'') / RMS(d)`` [1/s^2].
    tyre : ndarray
        Dynamic tyre load gain ``RMS(k1 (x1 - d)) / RMS(d)`` over the static load [1/m].
    """

    f: np.ndarray
    amplitude: np.ndarray
    acc: np.ndarray
    tyre: np.ndarray
    channels: dict[str, np.ndarray] = field(default_factory=dict)
    """On a half or full car: ``heave`` [1/s^2] and ``pitch`` [rad/s^2 per m] gains, per wheel
    ``tyre_<wheel>`` [1/m]; on the full car, with the tracks in antiphase, ``roll`` [rad/s^2
    per m] and ``seat_roll`` [1/s^2]."""


CHANNEL_UNITS = {"acc": "1/s^2", "tyre": "1/m", "heave": "1/s^2", "pitch": "rad/(s^2 m)",
                 "roll": "rad/(s^2 m)", "seat_roll": "1/s^2"}  # fmt: skip
"""Units of the gains (``tyre_<wheel>``: 1/m)."""


def _settle_and_span(period: float) -> tuple[float, float]:
    """[s] The time left out before the gains are measured (:data:`SETTLE_SECONDS`, at least 3
    periods) and the whole periods they are measured over (:data:`MEASURE_PERIODS`, at least
    0.5 s), for a sine of ``period`` [s]."""
    return (max(SETTLE_SECONDS, 3.0 * period),
            max(MEASURE_PERIODS, math.ceil(0.5 / period)) * period)  # fmt: skip


def _vehicle_gains(controller, f, amp, car, damper, dt, control_dt, delay) -> FrequencyResponse:
    """:func:`frequency_response` of a half or full car (see the module docstring)."""
    from semiactive.analysis.metrics import seat_acceleration, tyre_loads
    from semiactive.models.roads import SineRoad
    from semiactive.sim.engine import simulate

    names = [ri.name for ri in car.road_inputs()]
    body = [car.coordinates[b] for b in car.body_coordinates]
    modes = [("heave", 0.0)] + ([("roll", 0.5)] if "roll" in body else [])
    out: dict[str, np.ndarray] = {}
    for i, (fi, ai) in enumerate(zip(f, amp, strict=True)):
        period = 1.0 / fi
        settle, span = _settle_and_span(period)
        for mode, lag in modes:  # the right track `lag` periods behind the left
            left = SineRoad(amplitude=float(ai), frequency=float(fi))
            right = SineRoad(amplitude=float(ai), frequency=float(fi), t_start=lag * period)
            roads = [left, right][: car.n_tracks]
            res = simulate(roads, controller, duration=settle + span, dt=dt, vehicle=car,
                           damper=damper, control_dt=control_dt, delay=delay)  # fmt: skip
            m = res.t >= res.t[-1] - span + 0.5 * dt
            sig = res.signals
            rms_d = math.sqrt(float(np.mean(sig[names[0]][m] ** 2)))

            def gain(y, m=m, rms_d=rms_d):
                return math.sqrt(float(np.mean(y[m] ** 2))) / rms_d

            rows = {"acc" if mode == "heave" else "seat_roll": gain(seat_acceleration(car, sig))}
            if mode == "heave":
                rows |= {b: gain(sig[f"{b}_ddot"]) for b in body if b != "roll"}
                for j, load in enumerate(tyre_loads(car, sig)):
                    rows[car.damper_signal("tyre", j)] = gain(load)
                rows["tyre"] = max(rows[car.damper_signal("tyre", j)]
                                   for j in range(car.n_dampers))  # fmt: skip
            else:
                rows["roll"] = gain(sig["roll_ddot"])
            for k, g in rows.items():
                out.setdefault(k, np.empty(f.size))[i] = g
    acc, tyre = out.pop("acc"), out.pop("tyre")
    return FrequencyResponse(f, amp, acc, tyre, out)


def frequency_response(controller, freqs=None, *, vehicle=None, damper=None, dt: float = 1e-4,
                       road_velocity: float = ROAD_VELOCITY, control_dt: float | None = None,
                       delay: float = 0.0) -> FrequencyResponse:  # fmt: skip
    """The gains of ``controller`` on ``vehicle`` (default: the quarter car) at each of
    ``freqs`` [Hz] (default :func:`default_frequencies`), each from its own run from rest (see
    the module docstring; a full car runs twice, heave and roll), at the step ``dt`` [s] and
    with the control loop ``control_dt``, ``delay`` [s] of
    :func:`~semiactive.sim.engine.simulate`.

    Raises
    ------
    InputError
        Bad frequencies.
    SimulationError
        A run failed.
    """
    from semiactive.models.roads import SineRoad
    from semiactive.models.vehicles import QuarterCar
    from semiactive.sim.engine import simulate

    car = QuarterCar() if vehicle is None else vehicle
    check_positive("road_velocity", road_velocity)
    f = default_frequencies() if freqs is None else np.asarray(freqs, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError("frequencies must be a non-empty list of positive numbers [Hz]")
    amp = road_velocity / (2.0 * math.pi * f)
    if car.name != "quarter":
        return _vehicle_gains(controller, f, amp, car, damper, dt, control_dt, delay)
    acc, tyre = np.empty(f.size), np.empty(f.size)
    for i, (fi, ai) in enumerate(zip(f, amp, strict=True)):
        period = 1.0 / fi
        settle, span = _settle_and_span(period)
        res = simulate(SineRoad(amplitude=float(ai), frequency=float(fi)), controller,
                       duration=settle + span, dt=dt, vehicle=car, damper=damper,
                       control_dt=control_dt, delay=delay)  # fmt: skip
        m = res.t >= res.t[-1] - span + 0.5 * dt  # whole periods, one sample per step
        d = res.d[m]
        rms_d = math.sqrt(float(np.mean(d**2)))
        acc[i] = math.sqrt(float(np.mean(res.x2_ddot[m] ** 2))) / rms_d
        load = car.k1 * (res.x1[m] - d) / car.weight
        tyre[i] = math.sqrt(float(np.mean(load**2))) / rms_d
    return FrequencyResponse(f, amp, acc, tyre)


def crossing_frequency(low: FrequencyResponse, high: FrequencyResponse) -> float:
    """The frequency [Hz] to switch from the law ``low`` (used below it) to the law ``high``
    (used above it): among the frequencies where ``high``'s body-acceleration gain crosses
    below ``low``'s (sign changes of ``log(high.acc / low.acc)`` from + to -, interpolated
    linearly in log frequency), the one that minimises the Wk-weighted band integral of the
    switched response, ``int_{f < fx} |Wk G_low|^2 df + int_{f > fx} |Wk G_high|^2 df`` (the
    envelope the mixed law aims at).

    Raises
    ------
    InputError
        Different grids, or no crossing from ``low`` better to ``high`` better.
    """
    from semiactive.analysis.metrics import iso2631_wk

    if low.f.shape != high.f.shape or not np.allclose(low.f, high.f):
        raise InputError("crossing_frequency: the two responses need the same frequencies")
    r = np.log(high.acc / low.acc)
    ups = np.flatnonzero((r[:-1] >= 0) & (r[1:] < 0))
    if ups.size == 0:
        raise InputError("crossing_frequency: the second law never becomes the better one "
                         "above the first, so there is no frequency to switch at")  # fmt: skip
    lf = np.log(high.f)
    wk2 = np.abs(iso2631_wk(high.f)) ** 2
    best, best_cost = math.nan, math.inf
    for i in ups:
        fx = float(np.exp(lf[i] + (lf[i + 1] - lf[i]) * r[i] / (r[i] - r[i + 1])))
        g = np.where(high.f < fx, low.acc, high.acc)
        cost = float(np.trapezoid(wk2 * g**2, high.f))
        if cost < best_cost:
            best, best_cost = fx, cost
    return best


def shadd_crossing(vehicle=None, damper=None, freqs=None, dt: float = 1e-4) -> float:
    """The frequency [Hz] where two-state skyhook and ADD cross in body acceleration
    (Savaresi and Spelta, 2007: mixed SH-ADD switches there, ``alpha = 2 pi f``), measured on
    the nonlinear car with ``damper`` by :func:`frequency_response` (default grid: 24 points
    over 0.5-25 Hz) and :func:`crossing_frequency`."""
    from semiactive.control.laws import ADD, SkyhookOnOff
    from semiactive.models.dampers import default_damper

    damper = default_damper() if damper is None else damper
    v_max = damper.v_max
    f = default_frequencies(24) if freqs is None else freqs
    kw = {"vehicle": vehicle, "damper": damper, "dt": dt}
    sky = frequency_response(SkyhookOnOff(v_on=v_max), f, **kw)
    add = frequency_response(ADD(v_on=v_max), f, **kw)
    return crossing_frequency(sky, add)


def band_indices(resp: FrequencyResponse, passive: FrequencyResponse,
                 band: tuple[float, float] = (0.5, 25.0)) -> dict[str, float]:  # fmt: skip
    """Comfort and road-holding indices of a frequency response over ``band`` [Hz], normalised
    by the passive response (1 = passive, below 1 = better; Savaresi et al., 2010):

    * ``comfort``: ``sqrt(int |Wk(f) G_acc(f)|^2 df)`` over the passive one (ISO 2631-1 Wk,
      :func:`~semiactive.analysis.metrics.iso2631_wk`);
    * ``road_holding``: ``sqrt(int |G_tyre(f)|^2 df)`` over the passive one;

    integrals by the trapezoidal rule on the responses' grid inside the band."""
    from semiactive.analysis.metrics import iso2631_wk

    if resp.f.shape != passive.f.shape or not np.allclose(resp.f, passive.f):
        raise InputError("band_indices: the response and the passive one need the same grid")
    m = (resp.f >= band[0] - 1e-9) & (resp.f <= band[1] + 1e-9)
    if m.sum() < 2:
        raise InputError(f"band_indices: fewer than 2 frequencies in {band} Hz")
    f = resp.f[m]
    wk2 = np.abs(iso2631_wk(f)) ** 2

    def norm(y):
        return math.sqrt(float(np.trapezoid(y, f)))

    return {
        "comfort": norm(wk2 * resp.acc[m] ** 2) / norm(wk2 * passive.acc[m] ** 2),
        "road_holding": norm(resp.tyre[m] ** 2) / norm(passive.tyre[m] ** 2),
    }


def build_controller(setup):
    """The registered controller for ``setup``
    (:class:`~semiactive.control.registry.ControllerSetup`),
    with what a law needs measured measured first: ``sh-add`` on a car or damper other than the
    package's gets its crossing frequency from :func:`shadd_crossing` (about 50 short runs at
    ``setup.dt``; on a half or full car, on each corner's quarter car,
    :meth:`~semiactive.models.vehicles.Vehicle.corner_cars`) unless ``alpha`` is among the
    options."""
    from dataclasses import replace

    from semiactive.control.laws import SHADD
    from semiactive.control.registry import CONTROLLERS

    if (setup.name == "sh-add" and "alpha" not in setup.options
            and not SHADD.default_crossing_applies(setup)):  # fmt: skip
        crossings: dict = {}  # the full car's two front (and two rear) corners are one car
        for car in setup.vehicle.corner_cars():
            if car not in crossings:
                crossings[car] = 2.0 * np.pi * shadd_crossing(car, setup.damper, dt=setup.dt)
        alpha = tuple(crossings[car] for car in setup.vehicle.corner_cars())
        setup = replace(setup, options={**setup.options, "alpha": alpha})
    return CONTROLLERS.build(setup)
