"""Linear vehicle models: quarter, half and full car, each given by the matrices of (1).

Every vehicle here is a linear mechanical system with generalised coordinates ``q`` (absolute
displacements from static equilibrium [m], and body angles [rad]), MR dampers between body and
wheels (forces ``f``, one per damper) and road inputs ``d`` (one per tyre contact):

.. math::

    M \\ddot q = -C \\dot q - K q - H f - L d                                  \\qquad (1)

in the paper's sign convention (its quarter car has :math:`H = [-1, 1]^T`,
:math:`L = [-k_1, 0]^T`). Column ``j`` of ``H`` is also damper ``j``'s kinematics: its rod stroke
(extension positive) is :math:`x_j = H_{:,j}^T q` and its rod velocity :math:`\\dot x_j =
H_{:,j}^T \\dot q`, so the power the dampers take from the car is :math:`f^T \\dot x` and
``f > 0`` resists extension. ``C`` holds the suspension's own small (parasitic) damping; the MR
dampers do the rest. The simulation engine integrates (1) from these matrices alone: no
equation of motion is written anywhere else.

Each vehicle also says which road realization ("track") and which delay each road input sees
(a rear wheel meets the road ``wheelbase / speed`` seconds after the front one), which
coordinates are the body's (their accelerations are recorded; the first is the heave used by
J1 and J4), which are wheels (J3, tyre deflection), the static load under each damper's corner
(J5) and the bounds beyond which a run counts as diverged.

Parameters outside physically meaningful ranges (:data:`PLAUSIBLE`) are refused with
:class:`~semiactive.core.errors.InputError`: a 1e-9 kg body or a 1e12 N/m tyre is not a vehicle.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar

import numpy as np

from semiactive.core.errors import InputError, check_finite
from semiactive.core.layout import Layout

__all__ = [
    "GRAVITY",
    "PLAUSIBLE",
    "FULL_CAR_SOURCE",
    "PASSENGER_CAR",
    "STROKE_BOUND",
    "TYRE_DEFLECTION_BOUND",
    "RoadInput",
    "Mode",
    "Vehicle",
    "QuarterCar",
    "HalfCar",
    "FullCar",
    "VEHICLES",
    "make_vehicle",
]

GRAVITY = 9.80665
"""Standard gravity [m/s^2], for static loads (J5 (32))."""

PLAUSIBLE = {
    "mass": (0.1, 1e5, "kg"),
    "inertia": (1e-3, 1e6, "kg m^2"),
    "stiffness": (1.0, 1e8, "N/m"),
    "optional stiffness": (0.0, 1e8, "N/m"),
    "damping": (0.0, 1e6, "N s/m"),
    "length": (0.01, 20.0, "m"),
    "speed": (0.1, 150.0, "m/s"),
}
"""Accepted ranges ``(low, high, unit)`` of vehicle parameters, by kind. They span laboratory
quarter-car rigs (a few kg) to heavy trucks (tens of tonnes per axle); outside them the linear
model of (1) describes no road vehicle, and its modes would be far outside any step a
simulation can take."""

STROKE_BOUND = 1.0
"""Largest |rod stroke| [m] of a run that has not diverged (real dampers move < 0.2 m)."""
TYRE_DEFLECTION_BOUND = 1.0
"""Largest |wheel - road| [m] of a run that has not diverged (tyres deflect a few cm)."""
LINEAR_VELOCITY_BOUND = 50.0
"""Largest |velocity| [m/s] of a coordinate of a run that has not diverged."""
ANGULAR_VELOCITY_BOUND = 50.0
"""Largest |angular velocity| [rad/s] of a body angle of a run that has not diverged."""


def _check(name: str, value, kind: str) -> float:
    lo, hi, unit = PLAUSIBLE[kind]
    x = check_finite(name, value)
    if not lo <= x <= hi:
        raise InputError(
            f"{name} = {value!r} {unit} is outside the physically meaningful range "
            f"[{lo:g}, {hi:g}] {unit} of a {kind}"
        )
    return x


@dataclass(frozen=True)
class RoadInput:
    """One road input of a vehicle (one tyre contact).

    Attributes
    ----------
    name : str
        Signal name, e.g. ``"d"`` or ``"d_fl"``.
    track : int
        Which road realization it follows (0: the left or only track, 1: the right track).
    delay : float
        Delay [s] after the front axle: the input is ``d_track(t - delay)``.
    """

    name: str
    track: int
    delay: float


@dataclass(frozen=True)
class Mode:
    """An undamped natural mode of a vehicle (from ``M`` and ``K``).

    Attributes
    ----------
    name : str
        ``"heave"``, ``"pitch"``, ``"roll"`` (the body coordinate with the largest share of
        the mode's kinetic energy) or ``"wheel hop (x1)"`` when a wheel has it.
    frequency : float
        Natural frequency [Hz].
    shape : ndarray
        Mode shape over the coordinates (largest component +1).
    """

    name: str
    frequency: float
    shape: np.ndarray


class Vehicle:
    """Base class: a linear vehicle (1). Subclasses define the class attributes and
    :meth:`matrices`, :meth:`road_inputs` and :meth:`corner_loads`."""

    name: ClassVar[str] = "vehicle"
    coordinates: ClassVar[tuple[str, ...]] = ()
    """Names of the generalised coordinates ``q``."""
    coordinate_units: ClassVar[tuple[str, ...]] = ()
    """Unit of each coordinate (``"m"`` or ``"rad"``)."""
    damper_names: ClassVar[tuple[str, ...]] = ()
    """One name per damper (``""`` for the quarter car's single damper)."""
    body_coordinates: ClassVar[tuple[int, ...]] = ()
    """Indices of the body coordinates (heave first): their accelerations are recorded."""
    wheel_coordinates: ClassVar[tuple[int, ...]] = ()
    """Indices of the wheel coordinates."""
    wheel_inputs: ClassVar[tuple[int, ...]] = ()
    """Index of the road input under each wheel (same order as :attr:`wheel_coordinates`)."""
    n_tracks: ClassVar[int] = 1
    """Number of road realizations the vehicle runs on (2 for left and right tracks)."""
    _KINDS: ClassVar[dict[str, str]] = {}
    __dataclass_fields__: ClassVar[dict[str, Any]]
    """Every vehicle is a dataclass (for the type checker: :func:`dataclasses.fields`)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _check(f.name, getattr(self, f.name),
                                                    self._KINDS[f.name]))  # fmt: skip

    # -- what each vehicle defines -----------------------------------------------------------
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``M, C, K`` (n x n), ``H`` (n x dampers), ``L`` (n x road inputs) of (1)."""
        raise NotImplementedError

    def road_inputs(self) -> tuple[RoadInput, ...]:
        """The road inputs, in the order of the columns of ``L``."""
        raise NotImplementedError

    def corner_loads(self) -> np.ndarray:
        """Static tyre load [N] at each damper's corner (the normaliser of J5 (32))."""
        raise NotImplementedError

    def corner_cars(self) -> tuple[QuarterCar, ...]:
        """Each damper's corner as a quarter car: its wheel, its tyre, its suspension spring
        and parasitic damping, and its share of the sprung mass (the static load the body
        puts on that corner: ``m_body b / (a + b)`` on a front axle, split equally between
        the two sides of a full car). Anti-roll bars are left out (they act between corners).
        The per-corner laws' default gains are designed on these
        (:mod:`semiactive.control.laws`)."""
        raise InputError(
            f"the {self.name} car defines no corner_cars(): the per-corner laws "
            "design their gains on them (define it, or use passive or constant)"
        )

    # -- derived -------------------------------------------------------------------------------
    @property
    def n_dof(self) -> int:
        """Number of generalised coordinates."""
        return len(self.coordinates)

    @property
    def n_dampers(self) -> int:
        """Number of dampers."""
        return len(self.damper_names)

    def to_dict(self) -> dict[str, float]:
        """Parameters by name (SI units)."""
        return asdict(self)

    def body_point(self, x: float = 0.0, y: float = 0.0) -> np.ndarray:
        """The vertical displacement of the body's point ``x`` [m] ahead of and ``y`` [m] left
        of the centre of gravity as a row over the coordinates ``q``: ``heave + x pitch + y
        roll`` (1 on the heave, ``x`` on the pitch, ``y`` on the roll, of the body coordinates
        the car has; the quarter car's ``x2``)."""
        lever = {"pitch": x, "roll": y}
        row = np.zeros(self.n_dof)
        body = self.body_coordinates
        row[body[0]] = 1.0
        for b in body[1:]:
            row[b] = lever[self.coordinates[b]]
        return row

    def damper_signal(self, base: str, j: int) -> str:
        """Signal name of damper ``j``: ``base`` for a single damper, else ``base_<name>``."""
        name = self.damper_names[j]
        return f"{base}_{name}" if name else base

    def measurement_layout(self) -> Layout:
        """Layout of the measurement vector a controller kernel receives at every step:
        ``q``, ``q'``, the road inputs ``d``, then per damper its stroke ``x``, rod velocity
        ``x'`` and the load cell's force reading ``f_meas``, then the body accelerometers'
        readings ``q''`` of the body coordinates and the wheel accelerometers' of the wheels
        (SI units). Every element is what a sensor reads at ``t_k``, before the controller's
        new command acts: the force and the accelerations are those of the state at ``t_k``
        with the previous voltages."""
        n, r, m = self.n_dof, len(self.road_inputs()), self.n_dampers
        nb, nw = len(self.body_coordinates), len(self.wheel_coordinates)
        return Layout(q=n, q_dot=n, d=r, stroke=m, stroke_dot=m, f_meas=m, body_ddot=nb,
                      wheel_ddot=nw)  # fmt: skip

    def measurement_names(self) -> list[str]:
        """One name per element of the measurement vector (see :meth:`measurement_layout`)."""
        names = list(self.coordinates) + [f"{c}_dot" for c in self.coordinates]
        names += [ri.name for ri in self.road_inputs()]
        for base in ("stroke", "stroke_dot", "f_meas"):
            names += [self.damper_signal(base, j) for j in range(self.n_dampers)]
        names += [f"{self.coordinates[b]}_ddot" for b in self.body_coordinates]
        names += [f"{self.coordinates[w]}_ddot" for w in self.wheel_coordinates]
        return names

    def velocity_bounds(self) -> np.ndarray:
        """Largest |velocity| of each coordinate of a run that has not diverged."""
        return np.array([ANGULAR_VELOCITY_BOUND if u == "rad" else LINEAR_VELOCITY_BOUND
                         for u in self.coordinate_units])  # fmt: skip

    def state_space(self):
        """The linear plant (1) as a python-control ``StateSpace``.

        States ``[q, q']``; inputs ``[d..., f...]`` (road inputs [m], damper forces [N]);
        outputs ``[q, q', q''_body]`` (the accelerations of the body coordinates).
        """
        import control

        M, C, K, H, L = self.matrices()
        n = self.n_dof
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        B = np.block([[np.zeros((n, L.shape[1] + H.shape[1]))], [-Minv @ L, -Minv @ H]])
        body = list(self.body_coordinates)
        Cout = np.vstack([np.eye(2 * n), A[[n + i for i in body], :]])
        Dout = np.vstack([np.zeros((2 * n, B.shape[1])), B[[n + i for i in body], :]])
        inputs = [ri.name for ri in self.road_inputs()]
        inputs += [self.damper_signal("f", j) for j in range(self.n_dampers)]
        states = list(self.coordinates) + [f"{c}_dot" for c in self.coordinates]
        outputs = states + [f"{self.coordinates[i]}_ddot" for i in body]
        return control.ss(A, B, Cout, Dout, inputs=inputs, outputs=outputs, states=states)

    def modes(self) -> list[Mode]:
        """Undamped natural modes (``det(K - w^2 M) = 0``), by increasing frequency."""
        from scipy.linalg import eigh

        M, _, K, _, _ = self.matrices()
        w2, vecs = eigh(K, M)
        out = []
        for k in np.argsort(w2):
            shape = vecs[:, k] / vecs[np.argmax(np.abs(vecs[:, k])), k]
            energy = np.diag(M) * shape**2
            i = int(np.argmax(energy))
            label = (self.coordinates[i] if i in self.body_coordinates
                     else f"wheel hop ({self.coordinates[i]})")  # fmt: skip
            out.append(Mode(label, math.sqrt(max(w2[k], 0.0)) / (2 * math.pi), shape))
        return out

    def modal_frequencies(self) -> dict[str, float]:
        """Natural frequency [Hz] of every mode, by mode name (a repeated name gets ``#2``)."""
        out: dict[str, float] = {}
        for mode in self.modes():
            name, i = mode.name, 2
            while name in out:
                name, i = f"{mode.name} #{i}", i + 1
            out[name] = mode.frequency
        return out


def _outer(h: np.ndarray) -> np.ndarray:
    return np.outer(h, h)


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QuarterCar(Vehicle):
    """Quarter car of the paper, equation (1): wheel ``x1`` (mass ``m1``) and body ``x2``
    (``m2``), suspension spring ``k2`` with parasitic damping ``c``, tyre spring ``k1``.

    .. math::

        M = \\mathrm{diag}(m_1, m_2),\\; C = c \\begin{bmatrix}1&-1\\\\-1&1\\end{bmatrix},\\;
        K = \\begin{bmatrix}k_1+k_2&-k_2\\\\-k_2&k_2\\end{bmatrix},\\;
        H = \\begin{bmatrix}-1\\\\1\\end{bmatrix},\\; L = \\begin{bmatrix}-k_1\\\\0\\end{bmatrix}

    The paper's Table 2 is missing from our copy; the defaults are a realistic passenger-car
    set (stated here, where they are chosen): a 300 kg quarter body on a
    16 kN/m spring (body mode 1.1 Hz) and a 40 kg wheel on a 190 kN/m tyre (wheel hop 11 Hz).

    Parameters
    ----------
    m1, m2 : float
        Unsprung (wheel) and sprung (body) mass [kg].
    c : float
        Parasitic suspension damping [N s/m].
    k1, k2 : float
        Tyre and suspension stiffness [N/m].

    Examples
    --------
    >>> car = QuarterCar()
    >>> round(car.weight, 1)
    3334.3
    >>> {k: round(v, 2) for k, v in car.modal_frequencies().items()}
    {'x2': 1.12, 'wheel hop (x1)': 11.43}
    """

    m1: float = 40.0
    m2: float = 300.0
    c: float = 300.0
    k1: float = 190e3
    k2: float = 16e3

    name: ClassVar[str] = "quarter"
    coordinates: ClassVar[tuple[str, ...]] = ("x1", "x2")
    coordinate_units: ClassVar[tuple[str, ...]] = ("m", "m")
    damper_names: ClassVar[tuple[str, ...]] = ("",)
    body_coordinates: ClassVar[tuple[int, ...]] = (1,)
    wheel_coordinates: ClassVar[tuple[int, ...]] = (0,)
    wheel_inputs: ClassVar[tuple[int, ...]] = (0,)
    _KINDS: ClassVar[dict[str, str]] = {"m1": "mass", "m2": "mass", "c": "damping",
                                        "k1": "stiffness", "k2": "stiffness"}  # fmt: skip

    @property
    def weight(self) -> float:
        """Quarter-car weight ``w_qcar = (m1 + m2) g`` [N], the normaliser of J5 (32)."""
        return (self.m1 + self.m2) * GRAVITY

    def as_array(self) -> np.ndarray:
        """``[m1, m2, c, k1, k2]`` — the paper's parameter vector phi (8)."""
        return np.array([self.m1, self.m2, self.c, self.k1, self.k2])

    def matrices(self):
        """The matrices ``M, C, K, H, L`` of equation (1) (shapes 2x2, 2x2, 2x2, 2x1, 2x1)."""
        M = np.diag([self.m1, self.m2])
        C = self.c * np.array([[1.0, -1.0], [-1.0, 1.0]])
        K = np.array([[self.k1 + self.k2, -self.k2], [-self.k2, self.k2]])
        H = np.array([[-1.0], [1.0]])
        L = np.array([[-self.k1], [0.0]])
        return M, C, K, H, L

    def road_inputs(self):
        return (RoadInput("d", 0, 0.0),)

    def corner_loads(self):
        return np.array([self.weight])

    def corner_cars(self):
        return (self,)


# ---------------------------------------------------------------------------------------------
FULL_CAR_SOURCE = (
    "Table 2 of 'Equivalent Air Spring Suspension Model for Quarter-Passive Model of Passenger "
    "Vehicles', ISRN Automotive Engineering 2015, article 974020 "
    "(https://www.hindawi.com/journals/isrn/2015/974020/tab2)"
)
"""Source of the half- and full-car defaults (masses, inertias, springs, tyres, geometry).
Its passive damping (1290 / 1690 N s/m) is replaced by the MR dampers; ``c`` is the parasitic
damping of the quarter car's default (300 N s/m per corner), its 14.6 N s/m tyre damping is
neglected as in the quarter car."""

PASSENGER_CAR = {
    "m_body": 1460.0,  # sprung mass [kg]
    "i_pitch": 2460.0,  # pitch inertia [kg m^2]
    "i_roll": 460.0,  # roll inertia [kg m^2]
    "m_front": 40.0,  # each front wheel [kg]
    "m_rear": 35.5,  # each rear wheel [kg]
    "k_front": 19960.0,  # each front spring [N/m]
    "k_rear": 17500.0,  # each rear spring [N/m]
    "c_parasitic": 300.0,  # parasitic damping per corner [N s/m] (as the quarter car's c)
    "k_tyre": 175500.0,  # each tyre [N/m]
    "a": 1.011,  # centre of gravity to front axle [m]
    "b": 1.803,  # centre of gravity to rear axle [m]
    "track": 1.51,  # front and rear track [m]
    "speed": 20.0,  # forward speed [m/s] (the paper's road (29))
}
"""The passenger car of :data:`FULL_CAR_SOURCE`: the defaults of :class:`FullCar`, and of
:class:`HalfCar` (one side: half the sprung mass and pitch inertia)."""
_P = PASSENGER_CAR


@dataclass(frozen=True)
class HalfCar(Vehicle):
    """Half car (pitch plane, one side of the car): body heave and pitch, front and rear wheels
    (4 DOF), one suspension spring, parasitic damping and MR damper per axle.

    Coordinates ``q = [heave, pitch, x_front, x_rear]``: body heave at the centre of gravity
    [m], pitch [rad] (positive: nose up), wheel displacements [m]. The body point above the
    front axle moves ``heave + a pitch``, above the rear axle ``heave - b pitch``; the front
    damper's stroke is ``heave + a pitch - x_front``. The rear road input is the front one
    delayed by ``(a + b) / speed``.

    Defaults: one side of the passenger car of :data:`FULL_CAR_SOURCE` (half its 1460 kg
    sprung mass and of its 2460 kg m^2 pitch inertia).

    Parameters
    ----------
    m_body : float
        Sprung mass of the half car [kg].
    i_pitch : float
        Pitch inertia of the half car about the centre of gravity [kg m^2].
    m_front, m_rear : float
        Unsprung masses [kg].
    k_front, k_rear : float
        Suspension springs [N/m].
    c_front, c_rear : float
        Parasitic suspension damping [N s/m].
    k_tyre : float
        Tyre stiffness [N/m].
    a, b : float
        Distance from the centre of gravity to the front and rear axle [m].
    speed : float
        Forward speed [m/s] (sets the rear input's delay).

    Examples
    --------
    >>> car = HalfCar()
    >>> round(car.road_inputs()[1].delay, 4)   # s: wheelbase / speed
    0.1407
    """

    m_body: float = _P["m_body"] / 2
    i_pitch: float = _P["i_pitch"] / 2
    m_front: float = _P["m_front"]
    m_rear: float = _P["m_rear"]
    k_front: float = _P["k_front"]
    k_rear: float = _P["k_rear"]
    c_front: float = _P["c_parasitic"]
    c_rear: float = _P["c_parasitic"]
    k_tyre: float = _P["k_tyre"]
    a: float = _P["a"]
    b: float = _P["b"]
    speed: float = _P["speed"]

    name: ClassVar[str] = "half"
    coordinates: ClassVar[tuple[str, ...]] = ("heave", "pitch", "x_front", "x_rear")
    coordinate_units: ClassVar[tuple[str, ...]] = ("m", "rad", "m", "m")
    damper_names: ClassVar[tuple[str, ...]] = ("front", "rear")
    body_coordinates: ClassVar[tuple[int, ...]] = (0, 1)
    wheel_coordinates: ClassVar[tuple[int, ...]] = (2, 3)
    wheel_inputs: ClassVar[tuple[int, ...]] = (0, 1)
    _KINDS: ClassVar[dict[str, str]] = {
        "m_body": "mass", "i_pitch": "inertia", "m_front": "mass", "m_rear": "mass",
        "k_front": "stiffness", "k_rear": "stiffness", "c_front": "damping", "c_rear": "damping",
        "k_tyre": "stiffness", "a": "length", "b": "length", "speed": "speed",
    }  # fmt: skip

    def _strokes(self) -> np.ndarray:
        return np.array([[1.0, self.a, -1.0, 0.0], [1.0, -self.b, 0.0, -1.0]]).T

    def matrices(self):
        H = self._strokes()
        M = np.diag([self.m_body, self.i_pitch, self.m_front, self.m_rear])
        K = self.k_front * _outer(H[:, 0]) + self.k_rear * _outer(H[:, 1])
        C = self.c_front * _outer(H[:, 0]) + self.c_rear * _outer(H[:, 1])
        K[2, 2] += self.k_tyre
        K[3, 3] += self.k_tyre
        L = np.zeros((4, 2))
        L[2, 0] = L[3, 1] = -self.k_tyre
        return M, C, K, H, L

    def road_inputs(self):
        return (RoadInput("d_front", 0, 0.0),
                RoadInput("d_rear", 0, (self.a + self.b) / self.speed))  # fmt: skip

    def corner_loads(self):
        share = self.m_body * np.array([self.b, self.a]) / (self.a + self.b)
        return GRAVITY * (share + np.array([self.m_front, self.m_rear]))

    def corner_cars(self):
        front, rear = self.m_body * np.array([self.b, self.a]) / (self.a + self.b)
        return (QuarterCar(self.m_front, front, self.c_front, self.k_tyre, self.k_front),
                QuarterCar(self.m_rear, rear, self.c_rear, self.k_tyre, self.k_rear))  # fmt: skip


@dataclass(frozen=True)
class FullCar(Vehicle):
    """Full car: body heave, pitch and roll plus four wheels (7 DOF), one suspension spring,
    parasitic damping and MR damper per corner, optional anti-roll bars.

    Coordinates ``q = [heave, pitch, roll, x_fl, x_fr, x_rl, x_rr]``: heave at the centre of
    gravity [m], pitch [rad] (positive: nose up), roll [rad] (positive: left side up), wheel
    displacements [m]. The body point above corner (``s`` ahead of the centre of gravity, ``y``
    to its left) moves ``heave + s pitch + y roll``; a damper's stroke is that minus its
    wheel. An anti-roll bar of stiffness ``k_arb`` [N/m] acts on the difference of the left
    and right strokes of its axle. The left wheels follow road track 0, the right wheels
    track 1; the rear inputs are the front ones delayed by ``(a + b) / speed``.

    Defaults: the passenger car of :data:`FULL_CAR_SOURCE`, no anti-roll bars.

    Parameters
    ----------
    m_body, i_pitch, i_roll : float
        Sprung mass [kg], pitch and roll inertia about the centre of gravity [kg m^2].
    m_front, m_rear : float
        Unsprung mass of each front and rear wheel [kg].
    k_front, k_rear, c_front, c_rear : float
        Suspension spring [N/m] and parasitic damping [N s/m] of each front and rear corner.
    k_tyre : float
        Tyre stiffness [N/m].
    a, b : float
        Centre of gravity to front and rear axle [m].
    track_front, track_rear : float
        Track widths [m].
    k_arb_front, k_arb_rear : float
        Anti-roll bar stiffness [N/m] on the left-right stroke difference (0: none).
    speed : float
        Forward speed [m/s].

    Examples
    --------
    >>> car = FullCar()
    >>> car.n_dof, car.n_dampers, [ri.name for ri in car.road_inputs()]
    (7, 4, ['d_fl', 'd_fr', 'd_rl', 'd_rr'])
    """

    m_body: float = _P["m_body"]
    i_pitch: float = _P["i_pitch"]
    i_roll: float = _P["i_roll"]
    m_front: float = _P["m_front"]
    m_rear: float = _P["m_rear"]
    k_front: float = _P["k_front"]
    k_rear: float = _P["k_rear"]
    c_front: float = _P["c_parasitic"]
    c_rear: float = _P["c_parasitic"]
    k_tyre: float = _P["k_tyre"]
    a: float = _P["a"]
    b: float = _P["b"]
    track_front: float = _P["track"]
    track_rear: float = _P["track"]
    k_arb_front: float = 0.0
    k_arb_rear: float = 0.0
    speed: float = _P["speed"]

    name: ClassVar[str] = "full"
    coordinates: ClassVar[tuple[str, ...]] = ("heave", "pitch", "roll", "x_fl", "x_fr", "x_rl",
                                              "x_rr")  # fmt: skip
    coordinate_units: ClassVar[tuple[str, ...]] = ("m", "rad", "rad", "m", "m", "m", "m")
    damper_names: ClassVar[tuple[str, ...]] = ("fl", "fr", "rl", "rr")
    body_coordinates: ClassVar[tuple[int, ...]] = (0, 1, 2)
    wheel_coordinates: ClassVar[tuple[int, ...]] = (3, 4, 5, 6)
    wheel_inputs: ClassVar[tuple[int, ...]] = (0, 1, 2, 3)
    n_tracks: ClassVar[int] = 2
    _KINDS: ClassVar[dict[str, str]] = {
        "m_body": "mass", "i_pitch": "inertia", "i_roll": "inertia", "m_front": "mass",
        "m_rear": "mass", "k_front": "stiffness", "k_rear": "stiffness", "c_front": "damping",
        "c_rear": "damping", "k_tyre": "stiffness", "a": "length", "b": "length",
        "track_front": "length", "track_rear": "length", "k_arb_front": "optional stiffness",
        "k_arb_rear": "optional stiffness", "speed": "speed",
    }  # fmt: skip

    def _strokes(self) -> np.ndarray:
        tf, tr = 0.5 * self.track_front, 0.5 * self.track_rear
        corners = ((self.a, tf), (self.a, -tf), (-self.b, tr), (-self.b, -tr))
        H = np.zeros((7, 4))
        for j, (s, y) in enumerate(corners):
            H[0:3, j] = (1.0, s, y)
            H[3 + j, j] = -1.0
        return H

    def matrices(self):
        H = self._strokes()
        M = np.diag([self.m_body, self.i_pitch, self.i_roll, self.m_front, self.m_front,
                     self.m_rear, self.m_rear])  # fmt: skip
        ks = (self.k_front, self.k_front, self.k_rear, self.k_rear)
        cs = (self.c_front, self.c_front, self.c_rear, self.c_rear)
        K = sum(k * _outer(H[:, j]) for j, k in enumerate(ks))
        C = sum(c * _outer(H[:, j]) for j, c in enumerate(cs))
        K = K + self.k_arb_front * _outer(H[:, 0] - H[:, 1])
        K = K + self.k_arb_rear * _outer(H[:, 2] - H[:, 3])
        L = np.zeros((7, 4))
        for j in range(4):
            K[3 + j, 3 + j] += self.k_tyre
            L[3 + j, j] = -self.k_tyre
        return M, C, K, H, L

    def road_inputs(self):
        rear = (self.a + self.b) / self.speed
        return (RoadInput("d_fl", 0, 0.0), RoadInput("d_fr", 1, 0.0),
                RoadInput("d_rl", 0, rear), RoadInput("d_rr", 1, rear))  # fmt: skip

    def corner_loads(self):
        front = 0.5 * self.m_body * self.b / (self.a + self.b) + self.m_front
        rear = 0.5 * self.m_body * self.a / (self.a + self.b) + self.m_rear
        return GRAVITY * np.array([front, front, rear, rear])

    def corner_cars(self):
        front, rear = 0.5 * self.m_body * np.array([self.b, self.a]) / (self.a + self.b)
        f = QuarterCar(self.m_front, front, self.c_front, self.k_tyre, self.k_front)
        r = QuarterCar(self.m_rear, rear, self.c_rear, self.k_tyre, self.k_rear)
        return (f, f, r, r)


VEHICLES: dict[str, type[Vehicle]] = {"quarter": QuarterCar, "half": HalfCar, "full": FullCar}
"""The vehicles by their command-line name."""


def make_vehicle(name: str, **params) -> Vehicle:
    """A vehicle by its command-line name (``quarter``, ``half``, ``full``) with parameter
    overrides; an unknown name or parameter is an :class:`InputError`."""
    if name not in VEHICLES:
        raise InputError(f"unknown vehicle {name!r} (choose {', '.join(VEHICLES)})")
    cls = VEHICLES[name]
    known = {f.name for f in fields(cls)}
    bad = sorted(set(params) - known)
    if bad:
        raise InputError(f"unknown {name}-car parameter(s) {bad} (known: {', '.join(known)})")
    return cls(**params)
