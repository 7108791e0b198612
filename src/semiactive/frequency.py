"""Frequency-domain performance of a (nonlinear) semi-active quarter car, by Savaresi's method:
sinusoidal road inputs one frequency at a time, and the steady-state gains of body acceleration
and of dynamic tyre load (Savaresi et al., *Semi-Active Suspension Control Design for
Vehicles*, 2010; Poussot-Vassal et al., Annual Reviews in Control 36(1), 2012).

The road at frequency ``f`` is ``d(t) = A(f) sin(2 pi f t)`` with a constant road-velocity
amplitude ``A(f) = ROAD_VELOCITY / (2 pi f)``: the amplitude an ISO 8608 road (displacement
PSD falling as ``n^-2``) gives every frequency alike, from 6.4 mm at 0.5 Hz to 0.13 mm at 25 Hz.
The gain is the RMS of the output over the RMS of the road displacement, taken over whole
periods after a settling time: for a linear car it is the modulus of the transfer function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError, check_positive

__all__ = ["ROAD_VELOCITY", "FrequencyResponse", "frequency_response", "default_frequencies"]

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


def frequency_response(controller, freqs=None, *, vehicle=None, damper=None, dt: float = 1e-4,
                       road_velocity: float = ROAD_VELOCITY) -> FrequencyResponse:  # fmt: skip
    """The gains of ``controller`` on the quarter car at each of ``freqs`` [Hz] (default
    :func:`default_frequencies`), each from its own run from rest (see the module docstring).

    Raises
    ------
    InputError
        Bad frequencies, a vehicle that is not a quarter car.
    SimulationError
        A run failed.
    """
    from .engine import simulate
    from .roads import SineRoad
    from .vehicles import QuarterCar

    car = QuarterCar() if vehicle is None else vehicle
    if car.name != "quarter":
        raise InputError("frequency_response: the quarter car is needed")
    check_positive("road_velocity", road_velocity)
    f = default_frequencies() if freqs is None else np.asarray(freqs, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError("frequencies must be a non-empty list of positive numbers [Hz]")
    amp = road_velocity / (2.0 * math.pi * f)
    acc, tyre = np.empty(f.size), np.empty(f.size)
    for i, (fi, ai) in enumerate(zip(f, amp, strict=True)):
        period = 1.0 / fi
        settle = max(SETTLE_SECONDS, 3.0 * period)
        span = max(MEASURE_PERIODS, math.ceil(0.5 / period)) * period
        res = simulate(SineRoad(amplitude=float(ai), frequency=float(fi)), controller,
                       duration=settle + span, dt=dt, vehicle=car, damper=damper)  # fmt: skip
        m = res.t >= res.t[-1] - span + 0.5 * dt  # whole periods, one sample per step
        d = res.d[m]
        rms_d = math.sqrt(float(np.mean(d**2)))
        acc[i] = math.sqrt(float(np.mean(res.x2_ddot[m] ** 2))) / rms_d
        load = car.k1 * (res.x1[m] - d) / car.weight
        tyre[i] = math.sqrt(float(np.mean(load**2))) / rms_d
    return FrequencyResponse(f, amp, acc, tyre)
