"""MR-damper models, each a compiled kernel behind one small interface.

The paper's damper is the modified LuGre model (2)-(3):

.. math::

    f = \\sigma_a z + \\sigma_0 z v + \\sigma_1 \\dot z + \\sigma_2 \\dot x + \\sigma_b \\dot x v,
    \\qquad \\dot z = \\dot x - a_0 |\\dot x| z

with rod velocity :math:`\\dot x` (extension positive) and command voltage :math:`v \\ge 0`.

**The damper-kernel interface.** The engine (:func:`semiactive.simulate`) knows no damper
model. A model is registered once as a :class:`DamperKernel`:

* ``params``: a named tuple type of its parameters (SI units, "per volt" for voltage terms),
  made by :func:`semiactive.core.jit.kernel_type`; the model object's ``kernel_params()`` returns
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
:mod:`semiactive.models.damper_kernels`, imported on first use, so that a model can be built and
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
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, overload

import numpy as np

from semiactive.core.errors import InputError, check_finite, check_nonnegative, check_positive
from semiactive.models.damper_formulas import LUGRE_FIELDS, MAX_DAMPER_STATE, lugre_force
from semiactive.models.envelope import FitEnvelope

if TYPE_CHECKING:
    from semiactive.models.damper_kernels import DamperKernel

__all__ = [
    "MAX_DAMPER_STATE",
    "DamperModel",
    "ModifiedLuGre",
    "LinearDamper",
    "LuGreStiffness",
    "Dahl",
    "TanhDamper",
    "BoucWen",
    "DAMPER_MODELS",
    "PLACEHOLDER_LUGRE",
    "damper_from_dict",
    "damper_parameters",
    "damper_toml",
    "lugre_state",
    "model_name",
    "default_damper",
    "load_damper",
    "lugre_toml",
    "damper_for",
    "vehicle_dampers",
    "with_parameters",
    "damper_record",
    "damper_from_record",
]


class _Kernel:
    """Class attribute ``kernel`` of a built-in model: its registered ``DamperKernel`` in
    :mod:`semiactive.models.damper_kernels`, imported (with numba) on first use."""

    def __init__(self, attr: str) -> None:
        self.attr = attr

    def resolve(self) -> DamperKernel:
        from semiactive.models import damper_kernels

        kernel: DamperKernel = getattr(damper_kernels, self.attr)
        return kernel

    @overload
    def __get__(self, obj: None, cls: type | None = None) -> _Kernel: ...

    @overload
    def __get__(self, obj: DamperModel, cls: type | None = None) -> DamperKernel: ...

    def __get__(self, obj: DamperModel | None, cls: type | None = None) -> _Kernel | DamperKernel:
        # on the class (``dataclass`` looks at class attributes when it builds the class) the
        # descriptor stands in for the kernel and forwards to it; on a model it is the kernel
        return self if obj is None else self.resolve()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.resolve(), name)


DEFAULT_RESISTANCE = 5.0
"""Coil resistance of the RD-1005-3 [ohm]: ``v = R i`` (voltage from a rig's current, and
the coil power ``v^2 / R`` of the indices)."""


@dataclass(frozen=True)
class DamperModel:
    """Base class of the damper models (see the module docstring).

    Parameters
    ----------
    coil_tau : float, keyword-only
        Time constant [s] of the coil's first-order lag, >= 0 (0: the effective voltage is the
        command).
    envelope : FitEnvelope, keyword-only, optional
        The range of the rig tests the model was fitted on (:mod:`semiactive.models.envelope`;
        a parameter file's ``[envelope]``); not a parameter: equal dampers may differ in it.
    """

    coil_tau: float = field(default=0.0, kw_only=True)
    envelope: FitEnvelope | None = field(default=None, kw_only=True, compare=False, repr=False)
    kernel: ClassVar[DamperKernel]

    def __post_init__(self) -> None:
        object.__setattr__(self, "coil_tau", check_nonnegative("coil_tau", self.coil_tau))
        if self.envelope is not None and not isinstance(self.envelope, FitEnvelope):
            raise InputError(f"envelope must be a FitEnvelope, got {type(self.envelope).__name__}")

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
        :func:`semiactive.sim.engine.largest_stable_step` to check the step before a run)."""
        raise NotImplementedError

    def rig_force(self, x, x_dot, v, dt: float) -> np.ndarray:
        """Force [N] for a sampled rig test from rest: stroke ``x`` [m], velocity ``x_dot``
        [m/s] and voltage ``v`` [V] at the samples ``t_k = k dt`` (identification's model)."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, float]:
        """Parameters by name (SI units; not the envelope)."""
        return {k: getattr(self, k) for k in damper_parameters(self)}


def damper_parameters(damper: DamperModel | type[DamperModel]) -> list[str]:
    """The parameter names of a damper model (instance or class) in declaration order: its
    fields but the :attr:`~DamperModel.envelope`."""
    return [f.name for f in fields(damper) if f.name != "envelope"]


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
    kernel: ClassVar[_Kernel] = _Kernel("LUGRE_KERNEL")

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
        """Damper force f of equation (2) [N] (z' substituted from (3);
        :func:`~semiactive.models.damper_formulas.lugre_force`)."""
        return lugre_force(self, z, x_dot, np.abs(x_dot), v)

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
        from semiactive.models.damper_kernels import inverse_array

        v = inverse_array(f_c, z, x_dot, self.as_array(), self.v_max, eps).reshape(shape)
        return v if v.ndim else float(v)

    # -- kernel interface --------------------------------------------------------------------
    def as_array(self) -> np.ndarray:
        """``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]`` (for the rig and inverse
        kernels)."""
        return np.array([getattr(self, name) for name in LUGRE_FIELDS], dtype=float)

    def kernel_params(self):
        """:data:`~semiactive.models.damper_kernels.LuGreParams` of this damper (the engine's kernel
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
        from semiactive.models.damper_kernels import lugre_response

        return lugre_response(x_dot, v, check_positive("dt", dt), float(z0), self.as_array())

    def rig_force(self, x, x_dot, v, dt: float) -> np.ndarray:
        """Force [N] of :meth:`response` (``x`` unused: (2) has no stroke term)."""
        return self.response(x_dot, v, dt)[0]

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
    kernel: ClassVar[_Kernel] = _Kernel("LINEAR_KERNEL")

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


# -- the model zoo: LuGre with an accumulator, Dahl, hyperbolic tangent ------------
def lugre_state(x_dot, dt, a0) -> np.ndarray:
    """The internal state ``z' = x' - a0 |x'| z`` (3) from ``z = 0`` for a sampled velocity
    (the exact update of :meth:`ModifiedLuGre.response`)."""
    from semiactive.models.damper_kernels import lugre_response

    x_dot = np.ascontiguousarray(x_dot, dtype=float)
    p = np.array([1.0, 0.0, 0.0, 0.0, 0.0, a0])
    return lugre_response(x_dot, np.zeros_like(x_dot), dt, 0.0, p)[1]


@dataclass(frozen=True)
class LuGreStiffness(ModifiedLuGre):
    """The modified LuGre model (2)-(3) plus a gas-accumulator stiffness and a force offset:
    ``f = (2) + k_acc x + f_offset``, ``x`` the stroke from mid-stroke (extension positive).

    Still linear in its parameters for a fixed ``a0``. In a vehicle the stroke is measured
    from static equilibrium, where the car's weight carries the offset (a gas preload), so the
    engine applies ``k_acc x`` only; ``f_offset`` is the rig's.

    Parameters
    ----------
    sigma_a ... v_max
        As :class:`ModifiedLuGre`.
    k_acc : float
        Accumulator stiffness [N/m], >= 0.
    f_offset : float
        Force at mid-stroke and rest [N] (rig only).
    """

    k_acc: float = 0.0
    f_offset: float = 0.0
    kernel: ClassVar[_Kernel] = _Kernel("LUGRE_STIFFNESS_KERNEL")
    units: ClassVar[dict] = {"sigma_a": "N/m", "sigma_0": "N/(m V)", "sigma_1": "N s/m",
                             "sigma_2": "N s/m", "sigma_b": "N s/(m V)", "a0": "1/m",
                             "k_acc": "N/m", "f_offset": "N", "v_max": "V"}  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "k_acc", check_nonnegative("k_acc", self.k_acc))
        object.__setattr__(self, "f_offset", check_finite("f_offset", self.f_offset))

    def kernel_params(self):
        return self.kernel.params(*self.as_array().tolist(), float(self.k_acc))

    def linearization(self) -> tuple[float, float, float]:
        k_state, _, c = super().linearization()
        return k_state, self.k_acc, c

    def rig_force(self, x, x_dot, v, dt: float) -> np.ndarray:
        """Force [N] for a sampled stroke ``x`` [m], velocity [m/s] and voltage [V] from rest."""
        f, _ = self.response(x_dot, v, dt)
        return f + self.k_acc * np.asarray(x, dtype=float) + self.f_offset

    def to_dict(self) -> dict[str, float]:
        d = super().to_dict()
        d.update(k_acc=self.k_acc, f_offset=self.f_offset)
        return d


@dataclass(frozen=True)
class Dahl(DamperModel):
    """The viscous + Dahl MR-damper model (Aguirre, Ikhouane, Rodellar and Christenson, 2012;
    after Dahl, 1968)::

        f = (k_a + k_b v) x + (c_a + c_b v) x' + (F_a + F_b v) w + f_offset
        w' = rho (x' - |x'| w),   |w| <= 1

    Linear in its parameters for a fixed ``rho``. ``w = rho z`` with ``z`` the LuGre state of
    (3) at ``a0 = rho``, which is how the kernel keeps it (exactly integrated).

    Parameters
    ----------
    k_a, k_b : float
        Stiffness [N/m] and its voltage slope [N/(m V)], >= 0.
    c_a, c_b : float
        Viscous damping [N s/m] and its slope [N s/(m V)], >= 0.
    F_a, F_b : float
        Dahl (friction) force amplitude [N] and its slope [N/V], >= 0.
    rho : float
        Rate of the Dahl state [1/m], > 0.
    f_offset : float
        Rig force offset [N] (not applied in a vehicle, see :class:`LuGreStiffness`).
    v_max : float
        Largest command [V].
    """

    k_a: float
    k_b: float
    c_a: float
    c_b: float
    F_a: float
    F_b: float
    rho: float
    f_offset: float = 0.0
    v_max: float = 5.0
    kernel: ClassVar[_Kernel] = _Kernel("DAHL_KERNEL")
    units: ClassVar[dict] = {"k_a": "N/m", "k_b": "N/(m V)", "c_a": "N s/m", "c_b": "N s/(m V)",
                             "F_a": "N", "F_b": "N/V", "rho": "1/m", "f_offset": "N",
                             "v_max": "V"}  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("k_a", "k_b", "c_a", "c_b", "F_a", "F_b", "v_max"):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        object.__setattr__(self, "rho", check_positive("rho", self.rho))
        object.__setattr__(self, "f_offset", check_finite("f_offset", self.f_offset))

    def kernel_params(self):
        return self.kernel.params(self.k_a, self.k_b, self.c_a, self.c_b, self.F_a, self.F_b,
                                  self.rho)  # fmt: skip

    def initial_state(self) -> np.ndarray:
        """``[z = 0, no cached decay]`` (the LuGre layout)."""
        return np.array([0.0, np.nan, np.nan, 1.0])

    def linearization(self) -> tuple[float, float, float]:
        """In pre-sliding ``w' = rho x'``: a spring ``(F_a + F_b v_max) rho`` on the state, the
        stroke stiffness and the viscous part at full voltage."""
        vm = self.v_max
        return ((self.F_a + self.F_b * vm) * self.rho, self.k_a + self.k_b * vm,
                self.c_a + self.c_b * vm)  # fmt: skip

    def rig_force(self, x, x_dot, v, dt: float) -> np.ndarray:
        """Force [N] for a sampled stroke, velocity and voltage, from ``w = 0``."""
        x, x_dot = np.asarray(x, dtype=float), np.asarray(x_dot, dtype=float)
        v = np.broadcast_to(np.asarray(v, dtype=float), x_dot.shape)
        w = self.rho * lugre_state(x_dot, dt, self.rho)
        return ((self.k_a + self.k_b * v) * x + (self.c_a + self.c_b * v) * x_dot
                + (self.F_a + self.F_b * v) * w + self.f_offset)  # fmt: skip


@dataclass(frozen=True)
class TanhDamper(DamperModel):
    """The hyperbolic-tangent MR-damper model of Kwok, Ha, Nguyen, Li and Samali (2006)::

        f = (c_a + c_b v) x' + (k_a + k_b v) x + (alpha_a + alpha_b v) tanh(beta x'
            + delta sign(x)) + f_offset

    No internal state; linear in its parameters for fixed ``beta`` and ``delta`` (the
    hysteresis: ``delta`` shifts the tanh with the sign of the stroke).

    Parameters
    ----------
    c_a, c_b : float
        Viscous damping [N s/m] and its slope [N s/(m V)], >= 0.
    k_a, k_b : float
        Stiffness [N/m] and its slope [N/(m V)], >= 0.
    alpha_a, alpha_b : float
        Hysteretic (yield) force [N] and its slope [N/V], >= 0.
    beta : float
        Sharpness of the tanh [s/m], > 0.
    delta : float
        Hysteresis shift [-], >= 0.
    f_offset : float
        Rig force offset [N] (not applied in a vehicle).
    v_max : float
        Largest command [V].
    """

    c_a: float
    c_b: float
    k_a: float
    k_b: float
    alpha_a: float
    alpha_b: float
    beta: float
    delta: float
    f_offset: float = 0.0
    v_max: float = 5.0
    kernel: ClassVar[_Kernel] = _Kernel("TANH_KERNEL")
    units: ClassVar[dict] = {"c_a": "N s/m", "c_b": "N s/(m V)", "k_a": "N/m", "k_b": "N/(m V)",
                             "alpha_a": "N", "alpha_b": "N/V", "beta": "s/m", "delta": "-",
                             "f_offset": "N", "v_max": "V"}  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("c_a", "c_b", "k_a", "k_b", "alpha_a", "alpha_b", "delta", "v_max"):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        object.__setattr__(self, "beta", check_positive("beta", self.beta))
        object.__setattr__(self, "f_offset", check_finite("f_offset", self.f_offset))

    def kernel_params(self):
        return self.kernel.params(self.c_a, self.c_b, self.k_a, self.k_b, self.alpha_a,
                                  self.alpha_b, self.beta, self.delta)  # fmt: skip

    def linearization(self) -> tuple[float, float, float]:
        """No state; the steepest slope of the force in ``x'`` (the tanh's at its centre)."""
        vm = self.v_max
        return (
            0.0,
            self.k_a + self.k_b * vm,
            self.c_a + self.c_b * vm + (self.alpha_a + self.alpha_b * vm) * self.beta,
        )

    def rig_force(self, x, x_dot, v, dt: float | None = None) -> np.ndarray:
        """Force [N] for sampled stroke, velocity and voltage (no state: ``dt`` unused)."""
        x, x_dot = np.asarray(x, dtype=float), np.asarray(x_dot, dtype=float)
        v = np.broadcast_to(np.asarray(v, dtype=float), x_dot.shape)
        h = np.tanh(self.beta * x_dot + self.delta * np.sign(x))
        return ((self.c_a + self.c_b * v) * x_dot + (self.k_a + self.k_b * v) * x
                + (self.alpha_a + self.alpha_b * v) * h + self.f_offset)  # fmt: skip


@dataclass(frozen=True)
class BoucWen(DamperModel):
    """The phenomenological MR-damper model of Spencer, Dyke, Sain and Carlson (1997): a
    Bouc-Wen element and a dashpot ``c0`` in parallel, in series with a dashpot ``c1``, springs
    ``k0`` and ``k1``, and a first-order coil filter::

        f  = c1 y' + k1 (x - x0)                          (here: k1 x + f_offset)
        y' = (alpha z + c0 x' + k0 (x - y)) / (c0 + c1)
        z' = -gamma |x' - y'| z |z|^(n-1) - beta (x' - y') |z|^n + A (x' - y')
        alpha, c0, c1 = (.)_a + (.)_b u,       u' = -eta (u - v)

    Parameters
    ----------
    alpha_a, alpha_b : float
        Bouc-Wen stiffness [N/m] and its slope [N/(m V)], >= 0.
    c0_a, c0_b, c1_a, c1_b : float
        The dashpots [N s/m] and their slopes [N s/(m V)], >= 0; ``c0_a + c1_a > 0``.
    k0, k1 : float
        Springs [N/m] (``k1``: the accumulator), >= 0.
    gamma, beta : float
        Shape of the hysteresis loop [1/m^n], >= 0.
    A : float
        Scale of ``z`` [-], > 0 (not identifiable together with ``alpha``: held at Spencer's
        301 by the identification).
    n : float
        Exponent, >= 1 (held at 2).
    eta : float
        Coil filter rate [1/s], > 0 (constant-current rig tests cannot see it: held at
        Spencer's 190).
    f_offset : float
        Rig force offset [N] (``-k1 x0``; not applied in a vehicle).
    v_max : float
        Largest command [V].
    """

    alpha_a: float
    alpha_b: float
    c0_a: float
    c0_b: float
    c1_a: float
    c1_b: float
    k0: float
    k1: float
    gamma: float
    beta: float
    A: float = 301.0
    n: float = 2.0
    eta: float = 190.0
    f_offset: float = 0.0
    v_max: float = 5.0
    kernel: ClassVar[_Kernel] = _Kernel("BOUC_WEN_KERNEL")
    units: ClassVar[dict] = {"alpha_a": "N/m", "alpha_b": "N/(m V)", "c0_a": "N s/m",
                             "c0_b": "N s/(m V)", "c1_a": "N s/m", "c1_b": "N s/(m V)",
                             "k0": "N/m", "k1": "N/m", "gamma": "1/m^2", "beta": "1/m^2",
                             "A": "-", "n": "-", "eta": "1/s", "f_offset": "N",
                             "v_max": "V"}  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("alpha_a", "alpha_b", "c0_a", "c0_b", "c1_a", "c1_b", "k0", "k1", "gamma",
                     "beta", "v_max"):  # fmt: skip
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        for name in ("A", "eta"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        if not self.n >= 1.0:
            raise InputError(f"n must be >= 1, got {self.n!r}")
        if not self.c0_a + self.c1_a > 0.0:
            raise InputError("c0_a + c1_a must be > 0 (y' divides by c0 + c1)")
        object.__setattr__(self, "f_offset", check_finite("f_offset", self.f_offset))

    def kernel_params(self):
        return self.kernel.params(*(float(getattr(self, k)) for k in self.kernel.params._fields))

    def linearization(self) -> tuple[float, float, float]:
        """Small motion at full voltage: ``z`` follows ``A (x - y)`` and ``y`` barely moves, so
        a spring ``alpha A`` on the state with the dashpots in series, bounded here by their
        stiffest parts: ``(alpha A, k1, c1)`` at ``v_max``."""
        vm = self.v_max
        return ((self.alpha_a + self.alpha_b * vm) * self.A, self.k1, self.c1_a + self.c1_b * vm)

    def initial_state(self) -> np.ndarray:
        """``[y = 0, z = 0, u = 0, unused]``."""
        return np.zeros(MAX_DAMPER_STATE)

    def rig_force(self, x, x_dot, v, dt: float) -> np.ndarray:
        """Force [N] for a sampled rig test from rest (``y = x[0]``, ``z = 0``, ``u = v[0]``)."""
        from semiactive.models.damper_kernels import bouc_wen_response

        x = np.ascontiguousarray(x, dtype=float)
        x_dot = np.ascontiguousarray(x_dot, dtype=float)
        v = np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), x.shape))
        return bouc_wen_response(x, x_dot, v, check_positive("dt", dt), self.kernel_params(),
                                 float(self.f_offset))  # fmt: skip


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

LUGRE_KEYS = LUGRE_FIELDS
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

    damper = load_damper(files("semiactive") / "data" / DEFAULT_DAMPER_FILE)
    if not isinstance(damper, ModifiedLuGre):
        raise InputError(f"the package's {DEFAULT_DAMPER_FILE} is a {damper_label(damper)} "
                         "damper, not the modified LuGre model (2)-(3) it should hold")  # fmt: skip
    return damper


def vehicle_dampers(vehicle, damper=None) -> tuple[DamperModel, ...]:
    """One damper model per damper of ``vehicle``: ``damper`` on every corner if it is one
    model (default :func:`default_damper`), else the sequence itself, one per damper."""
    m = vehicle.n_dampers
    if damper is None:
        return (default_damper(),) * m
    if isinstance(damper, DamperModel):
        return (damper,) * m
    dampers = tuple(damper)
    if len(dampers) != m or not all(isinstance(d, DamperModel) for d in dampers):
        raise InputError(f"the {vehicle.name} car needs {m} damper model(s), got {damper!r}"[:200])
    return dampers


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


DAMPER_MODELS: dict[str, type[DamperModel]] = {
    "lugre": ModifiedLuGre,
    "lugre-stiffness": LuGreStiffness,
    "dahl": Dahl,
    "tanh": TanhDamper,
    "bouc-wen": BoucWen,
}
"""The identifiable damper models by name (``semiactive identify --model NAME``); a damper file
holds one of them as the table of that name."""


def model_name(damper: DamperModel) -> str:
    """The :data:`DAMPER_MODELS` name of a damper."""
    name = damper_label(damper)
    if name in DAMPER_MODELS:
        return name
    raise InputError(f"{type(damper).__name__} is not one of the damper models "
                     f"{', '.join(DAMPER_MODELS)}")  # fmt: skip


def load_damper(path) -> DamperModel:
    """Read a damper parameter file: TOML with one table named after its model
    (:data:`DAMPER_MODELS`: ``[lugre]``, ``[tanh]``, ...), SI units, per volt."""
    from semiactive.io.files import read_toml

    data = read_toml(path)
    found = [k for k in DAMPER_MODELS if isinstance(data.get(k), dict)]
    if len(found) != 1:
        what = "no model table" if not found else f"several model tables {found}"
        raise InputError(f"{path}: {what} (one of [{'], ['.join(DAMPER_MODELS)}])")
    name = found[0]
    envelope = None
    if "envelope" in data:
        if not isinstance(data["envelope"], dict):
            raise InputError(f"{path}: [envelope] must be a table")
        envelope = FitEnvelope.from_dict(data["envelope"], source=f"{path} [envelope]")
    if name == "lugre":
        return replace(damper_from_dict(data["lugre"], source=f"{path} [lugre]"),
                       envelope=envelope)  # fmt: skip
    cls = DAMPER_MODELS[name]
    values = data[name]
    names = set(damper_parameters(cls))
    bad = set(values) - names
    if bad:
        raise InputError(f"{path} [{name}]: unknown key(s) {sorted(bad)}")
    try:
        return cls(**values, envelope=envelope)
    except TypeError as exc:
        raise InputError(f"{path} [{name}]: {exc}") from None
    except InputError as exc:
        raise InputError(f"{path} [{name}]: {exc}") from None


def damper_toml(damper: DamperModel, **tables) -> str:
    """TOML text of a damper file of any model: its table (named by :func:`model_name`), then
    other tables."""
    from semiactive.io.files import dumps_toml

    name = model_name(damper)
    if name == "lugre" and isinstance(damper, ModifiedLuGre):  # ("lugre" is that class only)
        return lugre_toml(damper, **tables)
    head = f"# {type(damper).__name__} MR damper model ({name}); SI units, per volt\n"
    return head + dumps_toml({name: damper.to_dict(), **_with_envelope(damper, tables)})


def lugre_toml(damper: ModifiedLuGre, **tables) -> str:
    """TOML text of a damper file: ``[lugre]`` with units as comments, then other tables (and
    ``[envelope]``, the damper's :attr:`~DamperModel.envelope`, when it has one)."""
    from semiactive.io.files import dumps_toml

    head = "# Modified LuGre MR damper, equations (2)-(3); SI units, sigma_0 and sigma_b per volt\n"
    return head + dumps_toml({"lugre": damper.to_dict(), **_with_envelope(damper, tables)},
                             comments=LUGRE_UNITS)  # fmt: skip


def _with_envelope(damper: DamperModel, tables: dict) -> dict:
    if damper.envelope is None or "envelope" in tables:
        return tables
    return {**tables, "envelope": damper.envelope.to_dict()}


# -- the damper of a command --------------------------------------------------------------------
def damper_for(file=None, overrides: Mapping[str, float] | None = None, *,
               prefix: str = "") -> DamperModel:  # fmt: skip
    """The damper a command runs: the parameter file ``file`` (any model of
    :data:`DAMPER_MODELS`, as ``semiactive identify --out`` writes it) or, without one,
    :func:`default_damper`; then ``overrides`` (parameter name -> value, SI units) on top of it
    (:func:`with_parameters`). Whether the controllers to be built can use it is checked by
    :func:`semiactive.control.registry.check_damper_for`.

    Every problem (a missing, unreadable or invalid file, an unknown parameter, a bad value) is one
    :class:`InputError` naming the file and the reason,
    after ``prefix`` (e.g. ``"--damper"``).
    """
    source = "the default damper" if file is None else str(file)
    try:
        damper = default_damper() if file is None else load_damper(file)
        if overrides:
            damper = with_parameters(damper, overrides, source)
    except InputError as exc:
        raise InputError(f"{prefix} {exc}" if prefix else str(exc)) from None
    return damper


def with_parameters(damper: DamperModel, values: Mapping[str, float],
                    source: str = "the damper") -> DamperModel:  # fmt: skip
    """``damper`` with some of its parameters replaced (name -> value, SI units; checked as
    the model checks them); an unknown name is an :class:`InputError` listing the model's."""
    names = damper_parameters(damper)
    bad = sorted(set(values) - set(names))
    if bad:
        raise InputError(f"{source}: the {damper_label(damper)} damper has no parameter "
                         f"{', '.join(bad)} (its parameters: {', '.join(names)})")  # fmt: skip
    try:
        new: dict[str, Any] = {k: float(v) for k, v in values.items()}
        return replace(damper, **new)
    except (TypeError, ValueError) as exc:  # (InputError, a model's own check, included)
        raise InputError(f"{source}: {exc}") from None


def damper_record(damper: DamperModel, file=None) -> dict:
    """What a result records of the damper it ran: ``{"file": the parameter file's absolute
    path (None: the package's default damper), "model": its :data:`DAMPER_MODELS` name, and
    every parameter}`` (SI units); :func:`damper_from_record` rebuilds the damper."""
    return {"file": None if file is None else str(Path(file).resolve()),
            "model": damper_label(damper), **damper.to_dict()}  # fmt: skip


def damper_from_record(record: Mapping, source: str = "damper record") -> DamperModel:
    """The damper of a :func:`damper_record`."""
    params = {k: v for k, v in record.items() if k not in ("file", "model")}
    model = record.get("model")
    cls = DAMPER_MODELS.get(model) if isinstance(model, str) else None
    if cls is None:
        raise InputError(f"{source}: unknown damper model {record.get('model')!r} (one of "
                         f"{', '.join(DAMPER_MODELS)})")  # fmt: skip
    try:
        return cls(**params)
    except TypeError as exc:
        raise InputError(f"{source}: {exc}") from None


def damper_label(damper: DamperModel) -> str:
    """The :data:`DAMPER_MODELS` name of a damper, else its class's name."""
    return next((n for n, c in DAMPER_MODELS.items() if type(damper) is c), type(damper).__name__)
