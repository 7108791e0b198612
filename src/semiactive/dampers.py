"""MR-damper models, each a compiled kernel behind one small interface.

The paper's damper is the modified LuGre model (2)-(3):

.. math::

    f = \\sigma_a z + \\sigma_0 z v + \\sigma_1 \\dot z + \\sigma_2 \\dot x + \\sigma_b \\dot x v,
    \\qquad \\dot z = \\dot x - a_0 |\\dot x| z

with rod velocity :math:`\\dot x` (extension positive) and command voltage :math:`v \\ge 0`.

**The damper-kernel interface.** The engine (:func:`semiactive.simulate`) knows no damper
model. A model is registered once as a :class:`DamperKernel`:

* ``params``: a named tuple type of its parameters (SI units, "per volt" for voltage terms),
  made by :func:`semiactive.jit.kernel_type`; the model object's ``kernel_params()`` returns
  one;
* ``force(p, s, o, x, xd, v) -> f`` [N]: the force from the parameters ``p``, the internal
  state ``s[o : o + n_state]``, the rod stroke ``x`` [m], rod velocity ``xd`` [m/s] and the
  effective voltage ``v`` [V];
* ``update(p, s, o, x, xd, v, h)``: advance the internal state in place over a time ``h`` [s]
  with ``x``, ``xd`` and ``v`` held (the engine's splitting calls it for half steps; for LuGre it
  is the exact exponential solution of (3));
* ``state_names`` / ``state_units``: the recorded internal states (the first slots of ``s``);
  ``n_state`` <= :data:`MAX_DAMPER_STATE` slots in all.

The compiled side (the registry, the dispatch and the built-in kernels) is
:mod:`semiactive.damper_kernels`, imported on first use, so that a model can be built and
checked without numba. ``force`` and ``update`` are ``@njit(inline="always")`` functions; the
engine calls them through
:func:`damper_force` / :func:`damper_update`, which pick a damper's kernel from the type of its
parameters when the engine is compiled, so the model's code is inlined into the engine's loop
(no function-pointer call) and each damper of a vehicle may have its own model. A new model
(Bouc-Wen, hyperbolic tangent, Dahl, ...) plugs in by defining its parameters type, its two
functions and a :class:`DamperModel` subclass; the engine does not change.

Every model object (:class:`DamperModel`) also has the NumPy algebra (``force``), ``v_max``
(the amplifier's largest command [V]), ``coil_tau`` (an optional first-order coil lag: the
effective voltage follows the command with time constant ``coil_tau`` [s], 0 = none, applied
by the engine for every model), ``linearization()`` (its stiffest small-motion behaviour, for
the engine's step check) and ``to_dict()``.
"""

from __future__ import annotations

import functools
import importlib
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .errors import InputError, check_nonnegative, check_positive

if TYPE_CHECKING:
    from .damper_kernels import DamperKernel

__all__ = [
    "MAX_DAMPER_STATE",
    "DamperModel",
    "ModifiedLuGre",
    "LinearDamper",
    "PLACEHOLDER_LUGRE",
    "damper_from_dict",
    "default_damper",
    "load_damper",
    "lugre_toml",
]

MAX_DAMPER_STATE = 4
"""Internal-state slots a damper kernel may use (the engine keeps them on its stack)."""

_KERNEL_NAMES = ("DamperKernel", "LuGreParams", "LinearParams", "damper_force", "damper_update",
                 "kernel_of", "lugre_force_array", "lugre_inverse", "lugre_response",
                 "register_damper_kernel", "z_relax")  # fmt: skip


def __getattr__(name: str):
    """The compiled side (:mod:`semiactive.damper_kernels`) by its old names, imported on use."""
    if name in _KERNEL_NAMES:
        return getattr(importlib.import_module(".damper_kernels", __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _Kernel:
    """Class attribute ``kernel`` of a built-in model: its registered ``DamperKernel`` in
    :mod:`semiactive.damper_kernels`, imported (with numba) on first use."""

    def __init__(self, attr: str) -> None:
        self.attr = attr

    def resolve(self) -> DamperKernel:
        return getattr(importlib.import_module(".damper_kernels", __package__), self.attr)

    def __get__(self, obj, cls=None):
        # on the class (``dataclass`` looks at class attributes when it builds the class) the
        # descriptor stands in for the kernel and forwards to it; on a model it is the kernel
        return self if obj is None else self.resolve()

    def __getattr__(self, name: str):
        return getattr(self.resolve(), name)


@dataclass(frozen=True)
class DamperModel:
    """Base class of the damper models (see the module docstring).

    Parameters
    ----------
    coil_tau : float, keyword-only
        Time constant [s] of the coil's first-order lag, >= 0 (0: the effective voltage is the
        command).
    """

    coil_tau: float = field(default=0.0, kw_only=True)
    kernel: ClassVar[DamperKernel]

    def __post_init__(self) -> None:
        object.__setattr__(self, "coil_tau", check_nonnegative("coil_tau", self.coil_tau))

    @property
    def v_max(self) -> float:  # overridden by controllable models
        """Largest command [V]."""
        return 0.0

    def kernel_params(self):
        """The kernel's parameters tuple (:attr:`kernel` ``.params``)."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """The kernel's internal state at rest (:data:`MAX_DAMPER_STATE` slots)."""
        return np.zeros(MAX_DAMPER_STATE)

    def linearization(self) -> tuple[float, float, float]:
        """The stiffest small-amplitude behaviour over ``0 <= v <= v_max``, as
        ``(k_state, k_stroke, c)``: the force ``k_state w + k_stroke x + c x'`` with an internal
        state ``w' = x'`` advanced in the damper's own half steps [N/m, N/m, N s/m] (used by
        :func:`semiactive.engine.largest_stable_step` to check the step before a run)."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, float]:
        """Parameters by name (SI units)."""
        return asdict(self)


# -- modified LuGre (2)-(3) ---------------------------------------------------------------------
@dataclass(frozen=True)
class ModifiedLuGre(DamperModel):
    """Modified LuGre MR damper, equations (2)-(3) (SI units, "per volt" for the v terms).

    Parameters
    ----------
    sigma_a : float
        Stiffness of the internal state z at 0 V [N/m], >= 0.
    sigma_0 : float
        Voltage-dependent stiffness of z [N/(m V)], >= 0.
    sigma_1 : float
        Damping of the internal state rate z' [N s/m], >= 0.
    sigma_2 : float
        Viscous damping at 0 V [N s/m], >= 0.
    sigma_b : float
        Voltage-dependent viscous damping [N s/(m V)], >= 0.
    a0 : float
        Rate constant of z [1/m], > 0; ``|z| <= 1/a0`` whenever ``|z(0)| <= 1/a0``.
    v_max : float
        Largest command voltage [V], >= 0 (5 V = 1 A through the 5 ohm coil).
    coil_tau : float, keyword-only
        Coil lag [s] (0: none).

    Notes
    -----
    Under steady sliding at constant ``x'``, ``z -> sign(x')/a0`` and ``z' -> 0``, so the force
    tends to :meth:`steady_state_force`: a yield force ``(sigma_a + sigma_0 v)/a0`` plus the
    viscous part ``(sigma_2 + sigma_b v) x'``. In pre-sliding (``|z| << 1/a0``) ``z`` follows
    the stroke, so the damper is a spring ``sigma_a + sigma_0 v`` in parallel with a dashpot
    ``sigma_1 + sigma_2 + sigma_b v`` (:meth:`linearization`).

    Examples
    --------
    >>> d = ModifiedLuGre(1e5, 2e5, 100.0, 900.0, 400.0, 1000.0)
    >>> float(d.steady_state_force(0.1, 0.0))   # N: 100 N yield + 90 N viscous
    190.0
    """

    sigma_a: float
    sigma_0: float
    sigma_1: float
    sigma_2: float
    sigma_b: float
    a0: float
    v_max: float = 5.0
    kernel: ClassVar[DamperKernel] = _Kernel("LUGRE_KERNEL")

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "v_max"):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        object.__setattr__(self, "a0", check_positive("a0", self.a0))

    # -- the model ---------------------------------------------------------------------------
    def z_rate(self, z, x_dot):
        """Internal-state rate z' of equation (3) [m/s]."""
        return x_dot - self.a0 * np.abs(x_dot) * z

    def force(self, z, x_dot, v):
        """Damper force f of equation (2) [N] (z' substituted from (3))."""
        return (
            self.sigma_a * z
            + self.sigma_0 * z * v
            + self.sigma_1 * self.z_rate(z, x_dot)
            + self.sigma_2 * x_dot
            + self.sigma_b * x_dot * v
        )

    def steady_state_force(self, x_dot, v):
        """Force under steady sliding at constant velocity ``x_dot`` and voltage ``v`` [N]."""
        return (self.sigma_a + self.sigma_0 * v) / self.a0 * np.sign(x_dot) + (
            self.sigma_2 + self.sigma_b * v
        ) * x_dot

    # -- linear-in-parameters ("theta") form, used by the adaptive controller ----------------
    def theta(self) -> tuple[np.ndarray, np.ndarray]:
        """``theta1 = [sa, s0, s1 a0]`` and ``theta2 = [s1 + s2, sb]`` of the theta-form.

        ``f = rho1 . theta1 + rho2 . theta2`` with :meth:`regressors`.
        """
        th1 = np.array([self.sigma_a, self.sigma_0, self.sigma_1 * self.a0])
        th2 = np.array([self.sigma_1 + self.sigma_2, self.sigma_b])
        return th1, th2

    @staticmethod
    def regressors(z, x_dot, v) -> tuple[np.ndarray, np.ndarray]:
        """``rho1 = [z, v z, -|x'| z]`` and ``rho2 = [x', v x']`` (last axis = components)."""
        z, x_dot, v = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (z, x_dot, v)))
        rho1 = np.stack([z, v * z, -np.abs(x_dot) * z], axis=-1)
        rho2 = np.stack([x_dot, v * x_dot], axis=-1)
        return rho1, rho2

    # -- inverse model (34) ------------------------------------------------------------------
    def inverse(self, f_c, z, x_dot, eps: float = 1e-12):
        """Voltage that makes the damper produce the wanted force ``f_c``, equation (34).

        .. math::

            v = \\frac{f_c - (\\sigma_a z - \\sigma_1 a_0 |\\dot x| z
                       + (\\sigma_1 + \\sigma_2) \\dot x)}{\\sigma_0 z + \\sigma_b \\dot x}

        clipped to ``[0, v_max]``: a semi-active damper can only dissipate, so where the
        denominator vanishes (``|den| < eps``) or the wanted force needs a negative voltage,
        the clip decides (0 V if the 0 V force already exceeds the wish in the direction of
        the voltage's action, ``v_max`` otherwise).
        """
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (f_c, z, x_dot)))
        shape = arrays[0].shape
        f_c, z, x_dot = (np.ascontiguousarray(a).ravel() for a in arrays)
        from .damper_kernels import inverse_array

        v = inverse_array(f_c, z, x_dot, self.as_array(), self.v_max, eps).reshape(shape)
        return v if v.ndim else float(v)

    # -- kernel interface --------------------------------------------------------------------
    def as_array(self) -> np.ndarray:
        """``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]`` (for the rig and inverse
        kernels)."""
        return np.array(
            [self.sigma_a, self.sigma_0, self.sigma_1, self.sigma_2, self.sigma_b, self.a0]
        )

    def kernel_params(self):
        """:data:`~semiactive.damper_kernels.LuGreParams` of this damper (the engine's kernel
        parameters)."""
        return self.kernel.params(*self.as_array().tolist())

    def initial_state(self) -> np.ndarray:
        """``[z = 0, no cached decay]``."""
        return np.array([0.0, np.nan, np.nan, 1.0])

    def linearization(self) -> tuple[float, float, float]:
        """Pre-sliding at full voltage: ``z`` follows the stroke (``z' = x'`` for ``|z| <<
        1/a0``), so ``(sigma_a + sigma_0 v_max, 0, sigma_1 + sigma_2 + sigma_b v_max)``."""
        return (self.sigma_a + self.sigma_0 * self.v_max, 0.0,
                self.sigma_1 + self.sigma_2 + self.sigma_b * self.v_max)  # fmt: skip

    def response(self, x_dot, v, dt: float, z0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Force and internal state for a sampled velocity history (rig simulation).

        Parameters
        ----------
        x_dot, v : array_like, shape (n,)
            Rod velocity [m/s] and voltage [V] at the samples ``t_k = k dt``.
        dt : float
            Sample time [s].
        z0 : float
            Initial internal state [m].

        Returns
        -------
        f, z : ndarray, shape (n,)
            Force (2) [N] and internal state [m] at the samples. ``z`` is advanced by the exact
            solution of (3) with the velocity held at the interval's mid value.
        """
        x_dot = np.ascontiguousarray(x_dot, dtype=float)
        v = np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), x_dot.shape))
        from .damper_kernels import lugre_response

        return lugre_response(x_dot, v, check_positive("dt", dt), float(z0), self.as_array())

    def to_dict(self) -> dict[str, float]:
        """Parameters with the names ``sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0, v_max``
        (and ``coil_tau`` when the coil lag is on)."""
        d = {k: getattr(self, k) for k in (*LUGRE_KEYS, "v_max")}
        if self.coil_tau:
            d["coil_tau"] = self.coil_tau
        return d


# -- linear viscous damper ----------------------------------------------------------------------
@dataclass(frozen=True)
class LinearDamper(DamperModel):
    """Linear viscous damper ``f = c_damper x'`` (not controllable: ``v_max = 0``, no state).

    Used for analytic checks: with it a vehicle is linear, so it must match python-control's
    linear simulation and the analytic transmissibility.

    Parameters
    ----------
    c_damper : float
        Damping coefficient [N s/m], >= 0.
    """

    c_damper: float
    kernel: ClassVar[DamperKernel] = _Kernel("LINEAR_KERNEL")

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "c_damper", check_nonnegative("c_damper", self.c_damper))

    def force(self, z, x_dot, v):
        """``c_damper x'`` [N] (``z`` and ``v`` are ignored)."""
        return self.c_damper * np.asarray(x_dot, dtype=float)

    def kernel_params(self):
        return self.kernel.params(float(self.c_damper))

    def linearization(self) -> tuple[float, float, float]:
        return 0.0, 0.0, self.c_damper

    def to_dict(self) -> dict[str, float]:
        """``{"c_damper": ...}``."""
        return {"c_damper": self.c_damper}


PLACEHOLDER_LUGRE = ModifiedLuGre(
    sigma_a=1.0e5,
    sigma_0=2.2e5,
    sigma_1=100.0,
    sigma_2=900.0,
    sigma_b=400.0,
    a0=1000.0,
    v_max=5.0,
)
"""PLACEHOLDER damper parameters (not identified from any data).

Of the RD-1005-3's order of magnitude (yield force about 100 N at 0 V and 1.2 kN at 5 V,
pre-sliding range 1/a0 = 1 mm). No longer the default: :func:`default_damper` is identified
from measured data. Kept for tests that want a damper independent of the data file.
"""


DEFAULT_DAMPER_FILE = "utfsm_lugre.toml"
"""Package data file of the default damper: identified from the measured UTFSM tests."""

LUGRE_KEYS = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")
LUGRE_UNITS = {
    "sigma_a": "N/m",
    "sigma_0": "N/(m V)",
    "sigma_1": "N s/m",
    "sigma_2": "N s/m",
    "sigma_b": "N s/(m V)",
    "a0": "1/m",
    "v_max": "V",
    "coil_tau": "s",
}


@functools.cache
def default_damper() -> ModifiedLuGre:
    """The package's default damper: the modified LuGre model identified from the 20 measured
    UTFSM rig tests (package data ``utfsm_lugre.toml``, with its provenance)."""
    from importlib.resources import files

    return load_damper(files("semiactive") / "data" / DEFAULT_DAMPER_FILE)


def damper_from_dict(d: dict, source: str = "damper parameters") -> ModifiedLuGre:
    """Build a :class:`ModifiedLuGre` from a dict, naming a missing key in the error."""
    missing = [k for k in LUGRE_KEYS if k not in d]
    if missing:
        raise InputError(f"{source}: missing key(s) {', '.join(missing)}")
    try:
        return ModifiedLuGre(
            **{k: d[k] for k in LUGRE_KEYS},
            v_max=d.get("v_max", 5.0),
            coil_tau=d.get("coil_tau", 0.0),
        )
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None


def load_damper(path) -> ModifiedLuGre:
    """Read a damper parameter file (TOML with a ``[lugre]`` table, SI units, per volt)."""
    from .io import read_toml

    data = read_toml(path)
    if not isinstance(data.get("lugre"), dict):
        raise InputError(f"{path}: no [lugre] table")
    return damper_from_dict(data["lugre"], source=f"{path} [lugre]")


def lugre_toml(damper: ModifiedLuGre, **tables) -> str:
    """TOML text of a damper file: ``[lugre]`` with units as comments, then other tables."""
    from .io import dumps_toml

    head = "# Modified LuGre MR damper, equations (2)-(3); SI units, sigma_0 and sigma_b per volt\n"
    return head + dumps_toml({"lugre": damper.to_dict(), **tables}, comments=LUGRE_UNITS)
