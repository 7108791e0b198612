"""MR-damper models behind one small interface.

The paper's damper is the modified LuGre model (2)-(3):

.. math::

    f = \\sigma_a z + \\sigma_0 z v + \\sigma_1 \\dot z + \\sigma_2 \\dot x + \\sigma_b \\dot x v,
    \\qquad \\dot z = \\dot x - a_0 |\\dot x| z

with rod velocity :math:`\\dot x = \\dot x_2 - \\dot x_1` (extension positive) and command
voltage :math:`v \\ge 0`. Every damper here exposes the same interface:

* ``force(z, x_dot, v)`` and ``z_rate(z, x_dot)``: the model's algebra (NumPy, vectorised);
* ``kernel_params()``: six numbers ``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]`` that the
  compiled engine uses; a linear viscous damper is the special case with only ``sigma_2 != 0``;
* ``v_max``: the largest command [V] the amplifier can apply;
* ``to_dict()``: the parameters for a configuration file.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from .errors import InputError, check_nonnegative, check_positive

__all__ = [
    "ModifiedLuGre",
    "LinearDamper",
    "PLACEHOLDER_LUGRE",
    "default_damper",
    "load_damper",
    "lugre_response",
]


@dataclass(frozen=True)
class ModifiedLuGre:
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

    Notes
    -----
    Under steady sliding at constant ``x'``, ``z -> sign(x')/a0`` and ``z' -> 0``, so the force
    tends to :meth:`steady_state_force`: a yield force ``(sigma_a + sigma_0 v)/a0`` plus the
    viscous part ``(sigma_2 + sigma_b v) x'``.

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

    def __post_init__(self) -> None:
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
        v = _inverse_array(f_c, z, x_dot, self.kernel_params(), self.v_max, eps).reshape(shape)
        return v if v.ndim else float(v)

    # -- engine interface --------------------------------------------------------------------
    def kernel_params(self) -> np.ndarray:
        """``[sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0]`` for the compiled kernels."""
        return np.array(
            [self.sigma_a, self.sigma_0, self.sigma_1, self.sigma_2, self.sigma_b, self.a0]
        )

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
        return lugre_response(x_dot, v, check_positive("dt", dt), float(z0), self.kernel_params())

    def to_dict(self) -> dict[str, float]:
        """Parameters with the names ``sigma_a, sigma_0, sigma_1, sigma_2, sigma_b, a0, v_max``."""
        return asdict(self)


@dataclass(frozen=True)
class LinearDamper:
    """Linear viscous damper ``f = c_damper x'`` (not controllable: ``v_max = 0``).

    Used for analytic checks: with it the quarter car is linear, so it must match
    python-control's linear simulation and the analytic transmissibility.

    Parameters
    ----------
    c_damper : float
        Damping coefficient [N s/m], >= 0.
    """

    c_damper: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "c_damper", check_nonnegative("c_damper", self.c_damper))

    @property
    def v_max(self) -> float:
        """A passive damper takes no command: 0 V."""
        return 0.0

    def z_rate(self, z, x_dot):
        """No internal dynamics that matter; the engine's z is a dummy (a0 = 1)."""
        return x_dot - np.abs(x_dot) * z

    def force(self, z, x_dot, v):
        """``c_damper x'`` [N]."""
        return self.c_damper * np.asarray(x_dot, dtype=float) + 0.0 * np.asarray(z)

    def kernel_params(self) -> np.ndarray:
        """The LuGre form with only ``sigma_2 = c_damper`` (and a dummy ``a0 = 1``)."""
        return np.array([0.0, 0.0, 0.0, self.c_damper, 0.0, 1.0])

    def to_dict(self) -> dict[str, float]:
        """``{"c_damper": ...}``."""
        return asdict(self)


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
        return ModifiedLuGre(**{k: d[k] for k in LUGRE_KEYS}, v_max=d.get("v_max", 5.0))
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


# -- compiled kernels ---------------------------------------------------------------------------
@njit(cache=True, inline="always", error_model="numpy")
def _lugre_force(z, xd, v, p):
    """Equation (2) with z' from (3); ``p = [sa, s0, s1, s2, sb, a0]``."""
    return (p[0] + p[1] * v) * z + p[2] * (xd - p[5] * abs(xd) * z) + (p[3] + p[4] * v) * xd


@njit(cache=True, inline="always", error_model="numpy")
def _z_exact(z, xd, a0, h):
    """Exact solution of (3) over a time ``h`` with ``x'`` held constant.

    ``z(h) = s/a0 + (z - s/a0) exp(-a0 |x'| h)`` with ``s = sign(x')``: unconditionally stable,
    exact for any rate ``a0 |x'|``, and it keeps ``|z| <= 1/a0`` (a convex combination of ``z``
    and ``+-1/a0``).
    """
    return _z_relax(z, xd, a0, np.exp(-a0 * abs(xd) * h))


@njit(cache=True, inline="always", error_model="numpy")
def _z_relax(z, xd, a0, decay):
    """:func:`_z_exact` with its decay factor ``exp(-a0 |x'| h)`` computed by the caller."""
    if xd == 0.0:
        return z
    zs = 1.0 / a0 if xd > 0.0 else -1.0 / a0
    return zs + (z - zs) * decay


@njit(cache=True, inline="always", error_model="numpy")
def _lugre_inverse(fc, z, xd, p, vmax, eps):
    """Inverse model (34), clipped to ``[0, vmax]``; ``p = [sa, s0, s1, s2, sb, a0]``.

    Where ``|s0 z + sb x'| <= eps`` the voltage has no effect: ``vmax`` if more force is wanted
    in the direction the voltage acts, else 0. Shared by :meth:`ModifiedLuGre.inverse` and the
    clipped H-infinity kernel.
    """
    den = p[1] * z + p[4] * xd
    f0 = p[0] * z - p[2] * p[5] * abs(xd) * z + (p[2] + p[3]) * xd
    if abs(den) > eps:
        v = (fc - f0) / den
    else:
        v = vmax if (fc - f0) * den > 0.0 else 0.0
    if not v > 0.0:  # also NaN
        return 0.0
    return vmax if v > vmax else v


@njit(cache=True)
def _inverse_array(fc, z, xd, p, vmax, eps):
    out = np.empty(fc.shape[0])
    for i in range(fc.shape[0]):
        out[i] = _lugre_inverse(fc[i], z[i], xd[i], p, vmax, eps)
    return out


@njit(cache=True)
def lugre_response(x_dot, v, dt, z0, p):
    """Compiled kernel of :meth:`ModifiedLuGre.response` (arrays and scalars only)."""
    n = x_dot.shape[0]
    f = np.empty(n)
    z = np.empty(n)
    zk = z0
    for k in range(n):
        z[k] = zk
        f[k] = _lugre_force(zk, x_dot[k], v[k], p)
        if k + 1 < n:
            zk = _z_exact(zk, 0.5 * (x_dot[k] + x_dot[k + 1]), p[5], dt)
    return f, z
