"""Identification of the modified LuGre model (2)-(3) from damper test-rig data.

The structure makes it a one-dimensional search: for a fixed ``a0`` the internal state ``z``
depends only on the measured velocity (3), so the force (2)

.. math::

    f = \\sigma_a z + \\sigma_0 z v + \\sigma_1 \\dot z + \\sigma_2 \\dot x + \\sigma_b \\dot x v
        \\; (+ \\text{offset})

is *linear* in the sigmas: a (bounded, ``sigma >= 0``) linear least-squares problem. ``a0`` is
found by a log-spaced grid followed by a bounded scalar search of the profiled cost (variable
projection). The fit runs on one or many tests at once; tests at two or more voltages are needed
to separate ``sigma_a`` from ``sigma_0`` and ``sigma_2`` from ``sigma_b``.

Weighting: by default each test's residuals are divided by ``range(F) sqrt(n)``, so the cost
is the sum of the tests' squared NRMSE and a 200 N test counts as much as a 1.5 kN test.

Uncertainty: standard errors from the Gauss-Newton covariance ``s^2 (J^T J)^-1`` of all six
parameters (the ``a0`` column by a central difference), with the residual variance ``s^2``
computed over an *effective* sample count ``N (1 - rho) / (1 + rho)`` (``rho`` = lag-one
autocorrelation of the residuals), because model error makes rig residuals strongly correlated
and the naive formula would give intervals far too narrow. Intervals are ``+-1.96`` SE; a
parameter at its bound 0 is reported as such.

NRMSE of a test: ``RMS(F_model - F) / (max F - min F)`` over the samples after the burn-in
(the first ``burn_in`` seconds, during which ``z`` forgets its unknown initial value 0).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear, minimize_scalar

from .damper_kernels import lugre_response
from .dampers import ModifiedLuGre
from .errors import InputError, check_nonnegative, check_positive
from .rigdata import RigTest

__all__ = ["LuGreIdentifier", "IdentificationError", "nrmse", "evaluate", "PARAM_NAMES"]

PARAM_NAMES = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")


class IdentificationError(InputError):
    """The data cannot determine the parameters (ill-conditioned or failed fit)."""


def nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    """``RMS(model - measured) / (max(measured) - min(measured))``."""
    span = float(np.ptp(measured))
    return float(np.sqrt(np.mean((model - measured) ** 2)) / span) if span > 0 else math.nan


def _fit_mask(test: RigTest, burn_in: float) -> np.ndarray:
    mask = test.t >= test.t[0] + burn_in
    if mask.sum() < 3:
        raise InputError(f"{test.name}: shorter than the burn-in of {burn_in} s")
    return mask


def _internal_state(test: RigTest, a0: float) -> np.ndarray:
    """z of (3) for the test's velocity, from z = 0 (the kernel of ModifiedLuGre.response)."""
    p = np.array([1.0, 0.0, 0.0, 0.0, 0.0, a0])
    _, z = lugre_response(test.x_dot, np.zeros_like(test.x_dot), test.dt, 0.0, p)
    return z


def _regressors(test: RigTest, a0: float) -> np.ndarray:
    """Columns ``[z, v z, z', x', v x']`` of (2), so that ``f = columns @ sigmas``."""
    z = _internal_state(test, a0)
    xd, v = test.x_dot, test.voltage
    zd = xd - a0 * np.abs(xd) * z  # (3)
    return np.column_stack([z, v * z, zd, xd, v * xd])


def evaluate(damper: ModifiedLuGre, tests, burn_in: float = 0.5) -> dict[str, float]:
    """NRMSE of ``damper`` on each test (after the burn-in), by test name."""
    out = {}
    for test in tests:
        f, _ = damper.response(test.x_dot, test.voltage, test.dt)
        m = _fit_mask(test, burn_in)
        out[test.name] = nrmse(f[m], test.force[m])
    return out


@dataclass
class _Problem:
    """Stacked, weighted design of all tests for one a0."""

    A: np.ndarray
    y: np.ndarray
    slices: list


class LuGreIdentifier:
    """Fit the modified LuGre model (2)-(3) to rig tests (scikit-learn style: ``fit``, then use).

    Parameters
    ----------
    a0_bounds : (float, float)
        Search range of ``a0`` [1/m].
    offset : bool
        Fit one constant force offset [N] per test (load-cell zero), reported in ``offsets_``.
    weighting : {"range", "none"}
        ``"range"``: each test's residuals divided by ``range(F) sqrt(n)`` (cost = sum of squared
        NRMSE); ``"none"``: plain least squares in N.
    burn_in : float
        Leading time [s] of each test excluded from the cost and the NRMSE.
    v_max : float
        ``v_max`` [V] of the returned damper.

    Attributes (after ``fit``)
    --------------------------
    params_ : ModifiedLuGre
    stderr_, ci_ : dict
        Standard error and 95 % interval ``(lo, hi)`` of each parameter (SI, per volt).
    nrmse_ : dict
        NRMSE of each training test (by name); ``mean_nrmse_`` their mean.
    offsets_ : dict
        Force offset [N] of each test (0 without ``offset``); no intervals are given for them.
    condition_ : float
        Condition number of the column-scaled Jacobian (large = poorly determined).
    at_bound_ : list of str
        Sigmas that ended at their bound 0.

    Examples
    --------
    >>> from semiactive.rigdata import rig_experiment
    >>> test, true = rig_experiment(seed=0, duration=20.0)
    >>> ident = LuGreIdentifier().fit([test])
    >>> abs(ident.params_.a0 / true.a0 - 1) < 5e-3
    True
    """

    def __init__(self, a0_bounds=(10.0, 1e6), offset=False, weighting="range", burn_in=0.5,
                 v_max=5.0):  # fmt: skip
        self.a0_bounds = a0_bounds
        self.offset = offset
        self.weighting = weighting
        self.burn_in = burn_in
        self.v_max = v_max

    # -- the profiled problem ----------------------------------------------------------------
    def _problem(self, tests, masks, a0) -> _Problem:
        """Weighted design; with ``offset`` each test's columns and force are de-meaned, which
        eliminates its free offset exactly (Frisch-Waugh-Lovell)."""
        blocks, ys, slices, start = [], [], [], 0
        for test, m in zip(tests, masks, strict=True):
            X = _regressors(test, a0)[m]
            y = test.force[m]
            if self.offset:
                X = X - X.mean(axis=0)
                y = y - y.mean()
            w = (
                1.0 / (np.ptp(test.force[m]) * math.sqrt(y.size))
                if self.weighting == "range"
                else 1.0
            )
            blocks.append(X * w)
            ys.append(y * w)
            slices.append(slice(start, start + y.size))
            start += y.size
        return _Problem(np.vstack(blocks), np.concatenate(ys), slices)

    @staticmethod
    def _solve(prob: _Problem):
        scale = np.linalg.norm(prob.A, axis=0)
        scale[scale == 0] = 1.0
        sol = lsq_linear(prob.A / scale, prob.y, bounds=(0.0, np.inf), method="bvls")
        theta = sol.x / scale
        r = prob.A @ theta - prob.y
        return theta, float(r @ r)

    def fit(self, tests) -> LuGreIdentifier:
        """Identify the parameters from one or many :class:`~semiactive.rigdata.RigTest`.

        Raises
        ------
        IdentificationError
            If the tests cannot determine the parameters (e.g. a single voltage), or the
            search fails.
        """
        tests = list(tests)
        if not tests:
            raise InputError("identification needs at least one test")
        if self.weighting not in ("range", "none"):
            raise InputError(f"weighting must be 'range' or 'none', got {self.weighting!r}")
        lo, hi = (check_positive("a0 bound", b) for b in self.a0_bounds)
        check_nonnegative("burn_in", self.burn_in)
        volts = np.concatenate([t.voltage for t in tests])
        if np.ptp(volts) < 1e-9:
            raise IdentificationError(
                f"all tests are at one voltage ({volts[0]:g} V): sigma_a/sigma_0 and "
                "sigma_2/sigma_b cannot be separated; give tests at two or more currents"
            )
        masks = [_fit_mask(t, self.burn_in) for t in tests]

        def cost(log_a0):
            return self._solve(self._problem(tests, masks, math.exp(log_a0)))[1]

        grid = np.linspace(math.log(lo), math.log(hi), 41)
        costs = [cost(g) for g in grid]
        i = int(np.argmin(costs))
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(cost, bounds=(a, b), method="bounded", options={"xatol": 1e-6})
        if not res.success:
            raise IdentificationError(f"the a0 search failed: {res.message}")
        log_a0 = float(res.x)
        a0 = math.exp(log_a0)
        if log_a0 - math.log(lo) < 1e-3 or math.log(hi) - log_a0 < 1e-3:
            warnings.warn(f"a0 = {a0:.4g} 1/m is at the end of its search range {self.a0_bounds}",
                          stacklevel=2)  # fmt: skip
        prob = self._problem(tests, masks, a0)
        theta, sse = self._solve(prob)
        self._uncertainty(tests, masks, prob, theta, a0)
        sig = dict(zip(PARAM_NAMES[:5], theta[:5], strict=True))
        self.params_ = ModifiedLuGre(**sig, a0=a0, v_max=self.v_max)
        self.at_bound_ = [k for k, v in sig.items() if v <= 0.0]
        self.offsets_, self.nrmse_ = {}, {}
        for test, m in zip(tests, masks, strict=True):
            f = self.predict(test)
            off = float(np.mean(test.force[m] - f[m])) if self.offset else 0.0
            self.offsets_[test.name] = off
            self.nrmse_[test.name] = nrmse(f[m] + off, test.force[m])
        self.mean_nrmse_ = float(np.mean(list(self.nrmse_.values())))
        self.tests_ = [t.name for t in tests]
        self.cost_ = sse
        return self

    def _uncertainty(self, tests, masks, prob, theta, a0) -> None:
        h = 1e-4  # central difference in log a0
        up = self._problem(tests, masks, a0 * math.exp(h)).A @ theta
        dn = self._problem(tests, masks, a0 * math.exp(-h)).A @ theta
        J = np.column_stack([prob.A, (up - dn) / (2 * h) / a0])  # d model / d a0
        r = prob.A @ theta - prob.y
        n, p = J.shape
        rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if n > 3 else 0.0
        n_eff = max(n * (1 - rho) / (1 + rho), p + 1.0) if rho > 0 else float(n)
        s2 = float(r @ r) / (n_eff - p)
        scale = np.linalg.norm(J, axis=0)
        scale[scale == 0] = 1.0
        Js = J / scale
        sv = np.linalg.svd(Js, compute_uv=False)
        self.condition_ = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
        if not math.isfinite(self.condition_) or self.condition_ > 1e10:
            raise IdentificationError(
                f"ill-conditioned fit (condition number {self.condition_:.3g}): the tests do not "
                "excite every term of the model; add tests at other currents, amplitudes or "
                "frequencies"
            )
        cov = s2 * np.linalg.inv(Js.T @ Js) / np.outer(scale, scale)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        names = PARAM_NAMES
        values = list(theta) + [a0]
        self.stderr_ = {k: float(s) for k, s in zip(names, se, strict=True)}
        self.ci_ = {
            k: (float(v - 1.96 * s), float(v + 1.96 * s))
            for k, v, s in zip(names, values, se, strict=True)
        }
        self.effective_samples_ = n_eff
        self.residual_lag1_correlation_ = rho

    # -- use ---------------------------------------------------------------------------------
    def predict(self, test: RigTest) -> np.ndarray:
        """Model force [N] for a test's velocity and voltage (without any offset)."""
        f, _ = self.params_.response(test.x_dot, test.voltage, test.dt)
        return f

    def score(self, tests) -> float:
        """Minus the mean NRMSE over ``tests`` (higher is better)."""
        return -float(np.mean(list(evaluate(self.params_, tests, self.burn_in).values())))


def provenance_tables(ident: LuGreIdentifier, *, files, resistance: float) -> dict:
    """The tables of a damper file besides ``[lugre]``: intervals, errors and provenance."""
    import datetime

    from . import __version__

    return {
        "ci95": {k: list(v) for k, v in ident.ci_.items()},
        "stderr": dict(ident.stderr_),
        "provenance": {
            "method": "modified LuGre (2)-(3): linear least squares in the sigmas for fixed a0, "
            "bounded scalar search in log a0; weighting " + repr(ident.weighting),
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "software": f"semiactive {__version__}",
            "files": [str(f) for f in files],
            "units": "SI; sigma_0 and sigma_b per volt; v = R i",
            "resistance_ohm": float(resistance),
            "burn_in_s": float(ident.burn_in),
            "offset": bool(ident.offset),
            "mean_nrmse": ident.mean_nrmse_,
            "condition_number": ident.condition_,
            "effective_samples": ident.effective_samples_,
            "nrmse": dict(ident.nrmse_),
            "offsets_N": dict(ident.offsets_),
        },
    }
