"""Corners: what each damper's own sensors read, on any vehicle.

The standard laws (:mod:`semiactive.control.laws`) are written for one corner: a wheel, the
body point above it, the damper between them. On a half or a full car each damper is driven
from its own corner's measurements, by the same rule; this module says, once, which elements
of the vehicle's measurement vector
(:meth:`~semiactive.models.vehicles.Vehicle.measurement_layout`) each corner's sensors read.

A corner's view is :data:`CORNER_MEAS`, the quarter car's measurement layout
(:data:`~semiactive.control.controllers.QUARTER_MEAS`) read at that corner:

* ``x1``, ``x1_dot``: its wheel's displacement and velocity;
* ``x2``, ``x2_dot``, ``x2_ddot``: the body point above the damper: ``H_body[:, j]^T q_body``
  (heave ``+ s`` pitch ``+ y`` roll, with ``s`` ahead of and ``y`` left of the centre of gravity)
  and its velocity and acceleration (an accelerometer on the body at the corner);
* ``d``: the road under its wheel;
* ``stroke``, ``stroke_dot``, ``f_meas``: its damper's stroke, rod velocity and load cell;
* ``x1_ddot``: an accelerometer on its wheel.

Each channel is a short sum ``sum_t coef[t] meas[index[t]]`` (one term for a wheel, a road or a
damper signal; one per body coordinate for a body point), packed by :meth:`CornerWiring.as_array`
into a controller's parameters and read in its kernel by :func:`corner_signal`. On the quarter
car every channel is one term with coefficient 1, so a law reads exactly the element it read
before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from semiactive.control.controllers import (
    M_A1,
    M_A2,
    M_D,
    M_F,
    M_X,
    M_X1,
    M_X1D,
    M_X2,
    M_X2D,
    M_XD,
    QUARTER_MEAS,
)
from semiactive.core.errors import InputError

__all__ = [
    "CORNER_MEAS",
    "C_X1",
    "C_X2",
    "C_X1D",
    "C_X2D",
    "C_D",
    "C_X",
    "C_XD",
    "C_F",
    "C_A2",
    "C_A1",
    "QUARTER_WIRING",
    "CornerWiring",
    "corner_signal",
    "corner_wiring",
]

CORNER_MEAS = QUARTER_MEAS
"""The channels of one corner's view: those of the quarter car's measurements (m, m, m/s, m/s,
m, m, m/s, N, m/s^2, m/s^2)."""
N_CHANNELS = CORNER_MEAS.size
C_X1, C_X2, C_X1D, C_X2D, C_D, C_X, C_XD, C_F, C_A2, C_A1 = (
    M_X1,
    M_X2,
    M_X1D,
    M_X2D,
    M_D,
    M_X,
    M_XD,
    M_F,
    M_A2,
    M_A1,
)
"""The channel numbers: the offsets of :data:`CORNER_MEAS` (so that the quarter car's channel
``c`` is its measurement ``c``)."""


@dataclass(frozen=True, eq=False)
class CornerWiring:
    """Which measurements each corner's channels read (built by :func:`corner_wiring`).

    Attributes
    ----------
    vehicle : str
        The vehicle's name (``quarter``, ``half``, ``full``); ``n_dof`` and ``n_roads`` its
        coordinates and road inputs.
    damper_names : tuple of str
        One per corner (``("",)`` for the quarter car).
    n_meas : int
        Size of the vehicle's measurement vector.
    index, coef : ndarray
        Shape ``(corners, channels, terms)``: channel ``c`` of corner ``j`` is
        ``sum_t coef[j, c, t] * meas[index[j, c, t]]`` (unused terms: coefficient 0, index 0).
    """

    vehicle: str
    damper_names: tuple[str, ...]
    n_meas: int
    index: np.ndarray
    coef: np.ndarray
    n_dof: int = 2
    """Coordinates of the car (its measurements begin with ``q``, ``q'``, then the roads)."""
    n_roads: int = 1
    """Road inputs of the car."""

    @property
    def n_corners(self) -> int:
        """Number of corners (dampers)."""
        return len(self.damper_names)

    @property
    def size(self) -> int:
        """Length of :meth:`as_array`."""
        return 3 + 2 * self.index.size

    @property
    def identity(self) -> bool:
        """Whether channel ``c`` of the one corner is measurement ``c`` itself (the quarter
        car's wiring)."""
        m, n_ch, terms = self.index.shape
        return (m == 1 and terms == 1 and bool(np.all(self.coef == 1.0))
                and bool(np.array_equal(self.index.ravel(), np.arange(n_ch))))  # fmt: skip

    def roads(self) -> np.ndarray:
        """The road input under each corner's wheel (the index of its ``d`` channel among
        the car's road inputs)."""
        return self.index[:, C_D, 0] - 2 * self.n_dof

    def as_array(self) -> np.ndarray:
        """``[corners, terms, identity, index (corners x channels x terms), coef (same)]``,
        the block :func:`corner_signal` reads (``identity``: 1.0 if :attr:`identity`)."""
        m, _, terms = self.index.shape
        head = [float(m), float(terms), 1.0 if self.identity else 0.0]
        return np.concatenate([head, self.index.ravel().astype(float), self.coef.ravel()])

    def signal_names(self, bases: tuple[str, ...]) -> tuple[str, ...]:
        """Per-corner names of recorded signals: ``base`` on the quarter car, else
        ``base_<damper>``, grouped by base (``f_c_front, f_c_rear, z_hat_front, ...``)."""
        return tuple(f"{b}_{n}" if n else b for b in bases for n in self.damper_names)

    def __eq__(self, other: object) -> bool:
        """Whether two wirings read the same measurements the same way."""
        return (isinstance(other, CornerWiring) and self.fits(other)
                and bool(np.array_equal(self.coef, other.coef)))  # fmt: skip

    def __hash__(self) -> int:
        return hash((self.vehicle, self.n_meas, self.index.tobytes(), self.coef.tobytes()))

    def fits(self, other: CornerWiring) -> bool:
        """Whether two wirings read the same measurements (perhaps with other coefficients: the
        same kind of car with another geometry)."""
        return (self.vehicle == other.vehicle and self.n_meas == other.n_meas
                and self.index.shape == other.index.shape
                and bool(np.array_equal(self.index, other.index)))  # fmt: skip

    def check(self, controller_name: str, vehicle) -> None:
        """:class:`InputError` unless ``vehicle``'s corners read the same measurements as
        these (a controller built for one kind of car cannot read another's). The same kind of
        car with another geometry is accepted: its body points are then computed with the
        geometry the controller was built for, as a real car's controller computes them from
        its body sensors (what a study of a model mismatch wants)."""
        if not self.fits(corner_wiring(vehicle)):
            raise InputError(f"controller {controller_name!r} was built for the {self.vehicle} "
                             f"car's corners, not this {vehicle.name} car's (build it for the "
                             "car it drives)")  # fmt: skip


def corner_wiring(vehicle) -> CornerWiring:
    """The corners of ``vehicle``: for each damper ``j`` the channels of :data:`CORNER_MEAS`.

    The wheel of corner ``j`` is the wheel coordinate its damper's stroke subtracts
    (``H[w, j] = -1``), its road the input under that wheel
    (:attr:`~semiactive.models.vehicles.Vehicle.wheel_inputs`), its body point
    ``H[body, j]^T q[body]``.
    """
    _, _, _, H, _ = vehicle.matrices()
    lay = vehicle.measurement_layout()
    m = vehicle.n_dampers
    body = list(vehicle.body_coordinates)
    terms = max(1, len(body))
    index = np.zeros((m, N_CHANNELS, terms), dtype=np.int64)
    coef = np.zeros((m, N_CHANNELS, terms))
    q, qd, d = lay.offset("q"), lay.offset("q_dot"), lay.offset("d")
    acc = lay.offset("body_ddot")

    def put(j: int, c: int, pairs) -> None:
        for t, (i, a) in enumerate(pairs):
            index[j, c, t], coef[j, c, t] = i, a

    for j in range(m):
        wheels = [k for k, w in enumerate(vehicle.wheel_coordinates) if H[w, j] == -1.0]
        if len(wheels) != 1 or np.count_nonzero(H[list(vehicle.wheel_coordinates), j]) != 1:
            raise InputError(f"damper {j} of the {vehicle.name} car does not sit between the "
                             "body and one wheel")  # fmt: skip
        wheel = vehicle.wheel_coordinates[wheels[0]]
        road = vehicle.wheel_inputs[wheels[0]]
        point = [(b, H[b, j]) for b in body if H[b, j] != 0.0]
        put(j, C_X1, [(q + wheel, 1.0)])
        put(j, C_X1D, [(qd + wheel, 1.0)])
        put(j, C_X2, [(q + b, h) for b, h in point])
        put(j, C_X2D, [(qd + b, h) for b, h in point])
        put(j, C_A2, [(acc + body.index(b), h) for b, h in point])
        put(j, C_D, [(d + road, 1.0)])
        put(j, C_X, [(lay.offset("stroke") + j, 1.0)])
        put(j, C_XD, [(lay.offset("stroke_dot") + j, 1.0)])
        put(j, C_F, [(lay.offset("f_meas") + j, 1.0)])
        put(j, C_A1, [(lay.offset("wheel_ddot") + wheels[0], 1.0)])
    return CornerWiring(vehicle.name, tuple(vehicle.damper_names), lay.size, index, coef,
                        vehicle.n_dof, len(vehicle.road_inputs()))  # fmt: skip


@njit(inline="always", error_model="numpy")
def corner_signal(meas, p, off, j, c):
    """Channel ``c`` of corner ``j`` (:data:`CORNER_MEAS`), from the wiring packed at
    ``p[off:]`` (:meth:`CornerWiring.as_array`). A one-term channel returns ``1.0 * meas[i]``:
    the element itself, bit for bit; the quarter car's wiring reads ``meas[c]`` directly (one
    load where the others take a chain of three: 5-11 % of a quarter-car step)."""
    if p[off + 2] == 1.0:
        return meas[c]
    m, terms = int(p[off]), int(p[off + 1])
    base = off + 3 + (j * N_CHANNELS + c) * terms
    cb = base + m * N_CHANNELS * terms
    acc = p[cb] * meas[int(p[base])]
    for t in range(1, terms):
        acc += p[cb + t] * meas[int(p[base + t])]
    return acc


def _quarter_wiring() -> CornerWiring:
    from semiactive.models.vehicles import QuarterCar

    return corner_wiring(QuarterCar())


QUARTER_WIRING = _quarter_wiring()
"""The quarter car's corner: every channel the element of the same name."""
