"""Quarter-car model, equation (1) of the paper.

Two masses: the unsprung mass ``m1`` (wheel, absolute displacement ``x1``) and the sprung mass
``m2`` (body, ``x2``), joined by the suspension spring ``k2``, its parasitic damping ``c`` and the
MR damper (force ``f``); the tyre spring ``k1`` joins the wheel to the road ``d``. Displacements
are absolute and measured from static equilibrium.

.. math::

    M \\ddot x_s = -C \\dot x_s - K x_s - H f - L d, \\qquad x_s = [x_1, x_2]^T

with :math:`M = \\mathrm{diag}(m_1, m_2)`, :math:`C = c\\,[[1,-1],[-1,1]]`,
:math:`K = [[k_1+k_2, -k_2], [-k_2, k_2]]`, :math:`H = [-1, 1]^T`, :math:`L = [-k_1, 0]^T`.
The damper's rod stroke is ``x = x2 - x1`` (extension positive) and ``f > 0`` resists extension.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .errors import check_nonnegative, check_positive

__all__ = ["QuarterCar", "GRAVITY"]

GRAVITY = 9.80665
"""Standard gravity [m/s^2], used for the quarter-car weight in J5 (32)."""


@dataclass(frozen=True)
class QuarterCar:
    """Quarter-car parameters (SI units).

    The paper's Table 2 is not available (an image missing from our copy). The defaults are
    the documented realistic passenger-car set of ``shared/docs/system.md`` section 1: a 300 kg
    quarter body on a 16 kN/m spring (body mode about 1.1 Hz) and a 40 kg wheel on a 190 kN/m
    tyre (wheel hop about 11 Hz); ``c`` is the suspension's own small parasitic damping, the MR
    damper provides the rest.

    Parameters
    ----------
    m1 : float
        Unsprung (wheel) mass [kg], > 0.
    m2 : float
        Sprung (body) mass [kg], > 0.
    c : float
        Parasitic suspension damping [N s/m], >= 0.
    k1 : float
        Tyre stiffness [N/m], > 0.
    k2 : float
        Suspension spring stiffness [N/m], > 0.

    Examples
    --------
    >>> car = QuarterCar()
    >>> round(car.weight, 1)
    3334.3
    """

    m1: float = 40.0
    m2: float = 300.0
    c: float = 300.0
    k1: float = 190e3
    k2: float = 16e3

    def __post_init__(self) -> None:
        for name in ("m1", "m2", "k1", "k2"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        object.__setattr__(self, "c", check_nonnegative("c", self.c))

    @property
    def weight(self) -> float:
        """Quarter-car weight ``w_qcar = (m1 + m2) g`` [N], the normaliser of J5 (32)."""
        return (self.m1 + self.m2) * GRAVITY

    def to_dict(self) -> dict[str, float]:
        """Parameters as a plain dict with the names ``m1, m2, c, k1, k2``."""
        return asdict(self)

    def as_array(self) -> np.ndarray:
        """``[m1, m2, c, k1, k2]`` — the paper's parameter vector phi (8)."""
        return np.array([self.m1, self.m2, self.c, self.k1, self.k2])

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The matrices ``M, C, K, H, L`` of equation (1).

        Returns
        -------
        M, C, K : ndarray, shape (2, 2)
        H, L : ndarray, shape (2, 1)
        """
        M = np.diag([self.m1, self.m2])
        C = self.c * np.array([[1.0, -1.0], [-1.0, 1.0]])
        K = np.array([[self.k1 + self.k2, -self.k2], [-self.k2, self.k2]])
        H = np.array([[-1.0], [1.0]])
        L = np.array([[-self.k1], [0.0]])
        return M, C, K, H, L

    def state_space(self):
        """Linear plant of (1) as a python-control ``StateSpace``.

        States ``[x1, x2, x1', x2']``; inputs ``[d, f]`` (road [m], damper force [N]);
        outputs ``[x1, x2, x1', x2', x2'']``.

        Examples
        --------
        >>> sys = QuarterCar().state_space()
        >>> sys.nstates, sys.ninputs, sys.noutputs
        (4, 2, 5)
        """
        import control

        M, C, K, H, L = self.matrices()
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
        B = np.block([[np.zeros((2, 2))], [-Minv @ L, -Minv @ H]])
        Cout = np.vstack([np.eye(4), A[3:4, :]])
        Dout = np.vstack([np.zeros((4, 2)), B[3:4, :]])
        return control.ss(
            A,
            B,
            Cout,
            Dout,
            inputs=["d", "f"],
            outputs=["x1", "x2", "x1_dot", "x2_dot", "x2_ddot"],
            states=["x1", "x2", "x1_dot", "x2_dot"],
        )
