"""How a run fails: the one classification of a state beyond its bounds, and the one message.

Both engines (:func:`semiactive.simulate` and the batch engine :mod:`semiactive.sim.batch`) check
the state against the vehicle's bounds and, once it has left them, name the failure by
:func:`classify_state` (compiled, inlined into both loops), in one precedence:

1. ``NONFINITE_STATE``: a coordinate or a velocity is NaN or infinite (nothing else can be
   judged);
2. ``VELOCITY_BOUND``: a velocity beyond its bound (:meth:`Vehicle.velocity_bounds
   <semiactive.models.vehicles.Vehicle.velocity_bounds>`): an integration that runs away;
3. ``STROKE_BOUND``: a damper stroke beyond :data:`~semiactive.models.vehicles.STROKE_BOUND`;
4. ``TYRE_BOUND``: a tyre deflection beyond
:data:`~semiactive.models.vehicles.TYRE_DEFLECTION_BOUND`;

each naming the first coordinate, damper or wheel of its kind that is out. The step has been
checked against the scheme's stable range before the run (``STEP_TOO_LARGE``), so a stroke or
tyre bound is the car running out of travel on its road, not a divergence, and the message says
so. A run's status is a
vector of layout :data:`STATUS`; :func:`describe_failure` turns it into the outcome, the time and
the one-line message, the same text whichever engine ran.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from semiactive.core.errors import Outcome
from semiactive.core.layout import Layout
from semiactive.models.vehicles import STROKE_BOUND, TYRE_DEFLECTION_BOUND, Vehicle

__all__ = ["STATUS", "classify_state", "describe_failure"]

STATUS = Layout(outcome=1, step=1, index=1, value=1)
"""A run's status: its :class:`~semiactive.core.errors.Outcome` code, the step ``k`` it was found
at, the coordinate, damper or wheel it concerns, and the offending value (SI units)."""
ST_OUTCOME, ST_STEP, ST_INDEX, ST_VALUE = (STATUS.offset(n) for n in STATUS.sizes)


@njit(inline="always", error_model="numpy")
def classify_state(q, u, stroke, tyre, vel_max):
    """``(outcome, index, value)`` of a state against its bounds, in the precedence of the
    module docstring (``outcome`` the ``value`` of an :class:`~semiactive.core.errors.Outcome`;
    ``(Outcome.SUCCESS, 0, 0.0)`` if the state is within them all).

    Parameters
    ----------
    q, u : 1-d arrays
        The coordinates and their velocities.
    stroke : 1-d array
        Every damper's stroke [m].
    tyre : 1-d array
        Every wheel's tyre deflection (wheel minus road) [m].
    vel_max : 1-d array
        Every coordinate's velocity bound.
    """
    for i in range(q.shape[0]):
        if not np.isfinite(q[i]):
            return Outcome.NONFINITE_STATE.value, i, q[i]
        if not np.isfinite(u[i]):
            return Outcome.NONFINITE_STATE.value, i, u[i]
    for i in range(u.shape[0]):
        if not abs(u[i]) <= vel_max[i]:
            return Outcome.VELOCITY_BOUND.value, i, u[i]
    for j in range(stroke.shape[0]):
        if not abs(stroke[j]) <= STROKE_BOUND:
            return Outcome.STROKE_BOUND.value, j, stroke[j]
    for w in range(tyre.shape[0]):
        if not abs(tyre[w]) <= TYRE_DEFLECTION_BOUND:
            return Outcome.TYRE_BOUND.value, w, tyre[w]
    return Outcome.SUCCESS.value, 0, 0.0


def describe_failure(vehicle: Vehicle, status, dt: float) -> tuple[Outcome, float, str]:
    """The outcome, time [s] and one-line message of a failed run from its :data:`STATUS`."""
    outcome = Outcome(int(status[ST_OUTCOME]))
    idx, value = int(status[ST_INDEX]), float(status[ST_VALUE])
    t = int(status[ST_STEP]) * dt
    if outcome == Outcome.STROKE_BOUND:
        what = f"the stroke of damper {vehicle.damper_names[idx] or 0} left +-{STROKE_BOUND} m"
    elif outcome == Outcome.TYRE_BOUND:
        wheel = vehicle.coordinates[vehicle.wheel_coordinates[idx]]
        what = f"the tyre deflection under {wheel} left +-{TYRE_DEFLECTION_BOUND} m"
    elif outcome == Outcome.VELOCITY_BOUND:
        bound, unit = vehicle.velocity_bounds()[idx], vehicle.coordinate_units[idx]
        what = f"the velocity of {vehicle.coordinates[idx]} left +-{bound:g} {unit}/s"
    elif outcome == Outcome.NONFINITE_STATE:
        what = f"the state became NaN or infinite ({vehicle.coordinates[idx]} or its velocity)"
    elif outcome == Outcome.NONFINITE_COMMAND:
        what = ("the controller returned a non-finite voltage for damper "
                f"{vehicle.damper_names[idx] or 0}")  # fmt: skip
    else:
        raise ValueError(f"describe_failure: {outcome.name} is not a failure of a run")
    if outcome == Outcome.NONFINITE_COMMAND:
        hint = "check the controller's kernel"
    elif outcome in (Outcome.STROKE_BOUND, Outcome.TYRE_BOUND):  # dt is in the stable range
        hint = ("the road exceeds what the car can travel (dt is within the stable range, so a "
                "smaller one will not help): try a smoother road, or stiffer springs")  # fmt: skip
    else:
        hint = "the run diverged: try a smaller dt, or check the parameters and the road"
    return outcome, t, f"simulation failed at t = {t:.6g} s: {what} (value {value:.6g}); {hint}"
