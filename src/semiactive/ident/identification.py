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
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numba
import numpy as np
from scipy.linalg import qr
from scipy.optimize import lsq_linear, minimize_scalar

from semiactive.core.errors import InputError, check_nonnegative, check_positive
from semiactive.ident.rigdata import RigTest
from semiactive.models.damper_formulas import LuGreCoefficients, lugre_force
from semiactive.models.damper_kernels import (
    BOUC_WEN_SENSITIVITIES,
    bouc_wen_sensitivity,
)
from semiactive.models.dampers import DamperModel, ModifiedLuGre, lugre_state
from semiactive.models.envelope import FitEnvelope, envelope_of, motion_of, warn_outside_envelope

__all__ = [
    "LuGreIdentifier",
    "DamperIdentifier",
    "IdentificationError",
    "ModelSpec",
    "nrmse",
    "evaluate",
    "rig_envelope",
    "gauss_newton_covariance",
    "bounded_lstsq",
    "PARAM_NAMES",
]

PARAM_NAMES = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")
LOG_A0_STEP = 1e-4
"""The step in ``log a0`` of the central difference that gives the LuGre force's ``a0``
column (the fit's Jacobian and :meth:`DamperIdentifier.force_jacobian`)."""


class IdentificationError(InputError):
    """The data cannot determine the parameters (ill-conditioned or failed fit)."""


def nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    """``RMS(model - measured) / (max(measured) - min(measured))``."""
    span = float(np.ptp(measured))
    return float(np.sqrt(np.mean((model - measured) ** 2)) / span) if span > 0 else math.nan


def fit_mask(test: RigTest, burn_in: float) -> np.ndarray:
    """The samples of ``test`` after its first ``burn_in`` seconds (those the cost and the
    NRMSE use)."""
    mask = test.t >= test.t[0] + burn_in
    if mask.sum() < 3:
        raise InputError(f"{test.name}: shorter than the burn-in of {burn_in} s")
    return mask


def _internal_state(test: RigTest, a0: float) -> np.ndarray:
    """z of (3) for the test's velocity, from z = 0
    (:func:`~semiactive.models.dampers.lugre_state`)."""
    return lugre_state(test.x_dot, test.dt, a0)


def _regressors(test: RigTest, a0: float) -> np.ndarray:
    """Columns ``[z, v z, z', x', v x']`` of (2), so that ``f = columns @ sigmas``: the force (2)
    is linear in the sigmas, so column ``i`` is the force with ``sigma_i = 1`` and the others 0."""
    z = _internal_state(test, a0)
    xd, v = test.x_dot, test.voltage
    axd = np.abs(xd)
    return np.column_stack([lugre_force(LuGreCoefficients(sa, s0, s1, s2, sb, a0), z, xd, axd, v)
                            for sa, s0, s1, s2, sb in np.eye(5).tolist()])  # fmt: skip


def rig_envelope(tests, source: str = "") -> FitEnvelope:
    """The :class:`~semiactive.models.envelope.FitEnvelope` of rig tests (every sample): the
    range of their stroke amplitudes, peak rod velocities, stroke frequencies and voltages."""
    return envelope_of([motion_of(t.x, t.x_dot, t.t, t.voltage) for t in tests], source)


def evaluate(damper, tests, burn_in: float = 0.5) -> dict[str, float]:
    """NRMSE of ``damper`` (any model of :data:`~semiactive.models.dampers.DAMPER_MODELS`) on each
    test (after the burn-in), by test name; warns once
    (:class:`~semiactive.core.errors.EnvelopeWarning`) when a test leaves the range the damper
    was fitted on."""
    tests = list(tests)
    if damper.envelope is not None:
        warn_outside_envelope(damper.envelope, [motion_of(t.x, t.x_dot, t.t, t.voltage)
                                                for t in tests], "evaluate")  # fmt: skip
    out = {}
    for test in tests:
        f = damper.rig_force(test.x, test.x_dot, test.voltage, test.dt)
        m = fit_mask(test, burn_in)
        out[test.name] = nrmse(f[m], test.force[m])
    return out


def bounded_lstsq(A: np.ndarray, y: np.ndarray, lower) -> np.ndarray:
    """``argmin |A c - y|`` subject to ``c >= lower`` (``-inf``: free), by SciPy's BVLS on the
    columns scaled to unit norm, after the reduction of the tall ``A`` to the triangle of the QR
    factorisation of ``[A, y]``: its first ``p`` columns are ``R`` and its last is ``Q^T y``
    (``|A c - y|^2 = |R c - Q^T y|^2 + const``, the same minimiser)."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    p = A.shape[1]
    Rb = qr(np.column_stack([A / scale, y]), mode="r", check_finite=False)[0]
    lo = np.asarray(lower, dtype=float) * scale
    sol = lsq_linear(Rb[:p, :p], Rb[:p, p], bounds=(lo, np.full(lo.shape, np.inf)),
                     method="bvls")  # fmt: skip
    return sol.x / scale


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
    >>> from semiactive.ident.rigdata import rig_experiment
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
        theta = bounded_lstsq(prob.A, prob.y, np.zeros(prob.A.shape[1]))
        r = prob.A @ theta - prob.y
        return theta, float(r @ r)

    def fit(self, tests) -> LuGreIdentifier:
        """Identify the parameters from one or many :class:`~semiactive.ident.rigdata.RigTest`.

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
        masks = [fit_mask(t, self.burn_in) for t in tests]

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
        self.params_ = replace(self.params_, envelope=rig_envelope(tests))
        return self

    def _uncertainty(self, tests, masks, prob, theta, a0) -> None:
        h = LOG_A0_STEP
        up = self._problem(tests, masks, a0 * math.exp(h)).A @ theta
        dn = self._problem(tests, masks, a0 * math.exp(-h)).A @ theta
        J = np.column_stack([prob.A, (up - dn) / (2 * h) / a0])  # d model / d a0
        r = prob.A @ theta - prob.y
        self.cov_, self.condition_, n_eff, rho = gauss_newton_covariance(J, r)
        se = _errors(self.cov_)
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

    from semiactive.core.version import __version__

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


# -- every damper model: variable projection over the nonlinear parameters ---------
def gauss_newton_covariance(J: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, float, float,
                                                                   float]:  # fmt: skip
    """The parameters' covariance of a least-squares fit from its Jacobian ``J`` (n x p) and
    residuals ``r``: ``s^2 (J^T J)^-1`` with ``s^2`` over the effective sample count ``n (1 -
    rho) / (1 + rho)`` (``rho`` the residuals' lag-one autocorrelation). Returns ``(cov,
    condition number of the column-scaled J, n_eff, rho)``; an ill-conditioned ``J`` raises
    :class:`IdentificationError`."""
    n, p = J.shape
    rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if n > 3 else 0.0
    n_eff = max(n * (1 - rho) / (1 + rho), p + 1.0) if rho > 0 else float(n)
    s2 = float(r @ r) / (n_eff - p)
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    Js = J / scale
    sv = np.linalg.svd(Js, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if not math.isfinite(cond) or cond > 1e10:
        raise IdentificationError(
            f"ill-conditioned fit (condition number {cond:.3g}): the tests do not excite every "
            "term of the model; add tests at other currents, amplitudes or frequencies"
        )
    return s2 * np.linalg.inv(Js.T @ Js) / np.outer(scale, scale), cond, n_eff, rho


def _errors(cov: np.ndarray) -> np.ndarray:
    """The standard errors of a covariance."""
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


@dataclass(frozen=True)
class ModelSpec:
    """What the identifier needs to know of a damper model.

    The force is ``columns(test, theta) @ c``: linear in the parameters ``c`` (names
    ``linear``, lower bounds ``lower``) for fixed nonlinear parameters ``theta`` (names
    ``nonlinear``, bounds ``bounds``, searched in log scale where ``log``, from each of
    ``starts``); ``build(values, v_max)`` makes the model from all values by name.
    """

    name: str
    linear: tuple[str, ...]
    lower: tuple[float, ...]
    nonlinear: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    log: tuple[bool, ...]
    starts: tuple[tuple[float, ...], ...]
    columns: Callable[[RigTest, np.ndarray], np.ndarray]
    build: Callable[[dict, float], DamperModel]


def _lugre_stiffness_columns(test: RigTest, theta) -> np.ndarray:
    return np.column_stack([_regressors(test, theta[0]), test.x, np.ones_like(test.x)])


def _dahl_columns(test: RigTest, theta) -> np.ndarray:
    rho = theta[0]
    w = rho * _internal_state(test, rho)
    x, xd, v = test.x, test.x_dot, test.voltage
    return np.column_stack([x, v * x, xd, v * xd, w, v * w, np.ones_like(x)])


def _tanh_columns(test: RigTest, theta) -> np.ndarray:
    beta, delta = theta
    x, xd, v = test.x, test.x_dot, test.voltage
    h = np.tanh(beta * xd + delta * np.sign(x))
    return np.column_stack([xd, v * xd, x, v * x, h, v * h, np.ones_like(x)])


def _theta_derivatives(force_of, theta: np.ndarray) -> list[np.ndarray]:
    """Central differences of ``force_of(theta)`` by each nonlinear parameter of a
    :class:`ModelSpec` (step ``1e-5 max(|theta_i|, 1e-3)``): the fit's Jacobian columns and
    :meth:`DamperIdentifier.force_jacobian`'s."""
    out = []
    for i in range(theta.size):
        h = 1e-5 * max(abs(theta[i]), 1e-3)
        tp, tm = theta.copy(), theta.copy()
        tp[i] += h
        tm[i] -= h
        out.append((force_of(tp) - force_of(tm)) / (2 * h))
    return out


def _model_specs() -> dict[str, ModelSpec]:
    from semiactive.models.dampers import Dahl, LuGreStiffness, TanhDamper

    inf = np.inf
    return {
        "lugre-stiffness": ModelSpec(
            "lugre-stiffness", ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "k_acc",
                                "f_offset"), (0, 0, 0, 0, 0, 0, -inf),
            ("a0",), ((10.0, 1e6),), (True,), ((300.0,), (3000.0,), (30000.0,)),
            _lugre_stiffness_columns, lambda d, vm: LuGreStiffness(**d, v_max=vm)),
        "dahl": ModelSpec(
            "dahl", ("k_a", "k_b", "c_a", "c_b", "F_a", "F_b", "f_offset"),
            (0, 0, 0, 0, 0, 0, -inf), ("rho",), ((10.0, 1e6),), (True,),
            ((300.0,), (3000.0,), (30000.0,)), _dahl_columns, lambda d, vm: Dahl(**d, v_max=vm)),
        "tanh": ModelSpec(
            "tanh", ("c_a", "c_b", "k_a", "k_b", "alpha_a", "alpha_b", "f_offset"),
            (0, 0, 0, 0, 0, 0, -inf), ("beta", "delta"), ((0.1, 1e4), (0.0, 10.0)),
            (True, False), ((10.0, 0.1), (100.0, 0.1), (100.0, 1.0), (1000.0, 0.5)),
            _tanh_columns, lambda d, vm: TanhDamper(**d, v_max=vm)),
    }  # fmt: skip


BOUC_WEN_FITTED = BOUC_WEN_SENSITIVITIES
"""The Bouc-Wen parameters the identification fits (``A``, ``n``, ``eta`` are held)."""
BOUC_WEN_STARTS = (
    # Spencer et al. (1997), SI, the voltage slopes scaled from their 2.25 V to our 5 V
    dict(alpha_a=1.4e4, alpha_b=3.1e4, c0_a=2100.0, c0_b=160.0, c1_a=2.83e4, c1_b=1300.0,
         k0=4690.0, k1=500.0, gamma=3.63e6, beta=3.63e6, f_offset=0.0),
    # a loop ten times wider in z (gamma, beta / 100), stiffness alpha / 10
    dict(alpha_a=1.4e3, alpha_b=3.1e3, c0_a=2100.0, c0_b=160.0, c1_a=2.83e4, c1_b=1300.0,
         k0=4690.0, k1=500.0, gamma=3.63e4, beta=3.63e4, f_offset=0.0),
)  # fmt: skip
"""Starting points of the Bouc-Wen fit."""


class DamperIdentifier:
    """Fit any damper model of :data:`semiactive.models.dampers.DAMPER_MODELS` to rig tests
    (``fit``, then use; scikit-learn style).

    ``"lugre"`` is :class:`LuGreIdentifier` (Table 1). The others are linear in most of their
    parameters (:class:`ModelSpec`): for fixed nonlinear parameters ``theta`` the linear ones
    come from a bounded linear least-squares problem (variable projection), and ``theta`` from
    SciPy's bounded ``least_squares`` on that profiled residual, started from several points,
    the best kept. Weighting, burn-in and the 95 % intervals (all parameters, correlated
    residuals) are as :class:`LuGreIdentifier`'s.

    Parameters
    ----------
    model : str
        A name of :data:`~semiactive.models.dampers.DAMPER_MODELS`.
    burn_in : float
        Leading time [s] of each test left out of the cost and the NRMSE.
    v_max : float
        ``v_max`` [V] of the returned damper.

    Attributes (after ``fit``)
    --------------------------
    params_ : DamperModel
    ci_, stderr_ : dict
        95 % interval and standard error of each fitted parameter.
    cov_ : ndarray
        Covariance of the parameters of ``ci_`` (in that order, SI units).
    nrmse_, mean_nrmse_ : dict, float
        NRMSE per training test and their mean.
    n_params_, n_samples_, sse_ : int, int, float
        Fitted parameters, samples in the cost, weighted sum of squares (sum of squared NRMSE).
    aic_, bic_ : float
        ``n ln(sse/n) + 2 k`` and ``n ln(sse/n) + k ln n`` over the samples (they treat the
        correlated rig residuals as independent: compare models with them, not fits).
    condition_ : float
    """

    params_: DamperModel  # set by fit (any model; the LuGre fit's is a ModifiedLuGre)

    def __init__(self, model: str = "lugre", burn_in: float = 0.5, v_max: float = 5.0) -> None:
        self.model = model
        self.burn_in = burn_in
        self.v_max = v_max

    def _check(self, tests) -> list:
        from semiactive.models.dampers import DAMPER_MODELS

        if self.model not in DAMPER_MODELS:
            raise InputError(f"unknown damper model {self.model!r} (choose "
                             f"{', '.join(DAMPER_MODELS)})")  # fmt: skip
        tests = list(tests)
        if not tests:
            raise InputError("identification needs at least one test")
        check_nonnegative("burn_in", self.burn_in)
        volts = np.concatenate([t.voltage for t in tests])
        if np.ptp(volts) < 1e-9:
            raise IdentificationError(
                f"all tests are at one voltage ({volts[0]:g} V): the voltage terms cannot be "
                "separated; give tests at two or more currents"
            )
        return tests

    def fit(self, tests) -> DamperIdentifier:
        """Identify the model from one or many :class:`~semiactive.ident.rigdata.RigTest`."""
        tests = self._check(tests)
        masks = [fit_mask(t, self.burn_in) for t in tests]
        if self.model == "bouc-wen":
            self._fit_bouc_wen(tests, masks)
        elif self.model == "lugre":
            lug = LuGreIdentifier(burn_in=self.burn_in, v_max=self.v_max).fit(tests)
            self.params_, self.ci_, self.stderr_ = lug.params_, lug.ci_, lug.stderr_
            self.cov_ = lug.cov_
            self.condition_, self.at_bound_ = lug.condition_, lug.at_bound_
            self.n_params_ = len(PARAM_NAMES)
            self.sse_ = lug.cost_
        else:
            self._fit_spec(_model_specs()[self.model], tests, masks)
        self.n_samples_ = int(sum(int(m.sum()) for m in masks))
        self.nrmse_ = {}
        for test, m in zip(tests, masks, strict=True):
            self.nrmse_[test.name] = nrmse(self.predict(test)[m], test.force[m])
        self.mean_nrmse_ = float(np.mean(list(self.nrmse_.values())))
        n, k = self.n_samples_, self.n_params_
        self.aic_ = n * math.log(self.sse_ / n) + 2 * k
        self.bic_ = n * math.log(self.sse_ / n) + k * math.log(n)
        self.tests_ = [t.name for t in tests]
        self.params_ = replace(self.params_, envelope=rig_envelope(tests))
        return self

    @staticmethod
    def _weighted(spec, tests, masks, theta):
        blocks, ys = [], []
        for test, m in zip(tests, masks, strict=True):
            w = 1.0 / (np.ptp(test.force[m]) * math.sqrt(int(m.sum())))
            blocks.append(spec.columns(test, theta)[m] * w)
            ys.append(test.force[m] * w)
        return np.vstack(blocks), np.concatenate(ys)

    def _fit_spec(self, spec: ModelSpec, tests, masks) -> None:
        from scipy.optimize import least_squares

        logs = np.array(spec.log)
        lo = np.array([math.log(b[0]) if g else b[0] for b, g in zip(spec.bounds, logs,
                                                                     strict=True)])  # fmt: skip
        hi = np.array([math.log(b[1]) if g else b[1] for b, g in zip(spec.bounds, logs,
                                                                     strict=True)])  # fmt: skip

        def theta_of(u):
            return np.where(logs, np.exp(u), u)

        def residual(u):
            A, y = self._weighted(spec, tests, masks, theta_of(u))
            return A @ bounded_lstsq(A, y, spec.lower) - y

        best = None
        for start in spec.starts:
            u0 = np.clip(np.where(logs, np.log(start), start), lo, hi)
            res = least_squares(residual, u0, bounds=(lo, hi), x_scale=1.0, diff_step=1e-6,
                                xtol=1e-10, ftol=1e-12, gtol=1e-10, max_nfev=300)  # fmt: skip
            if best is None or res.cost < best.cost:
                best = res
        if best is None or not np.all(np.isfinite(best.x)):
            raise IdentificationError(f"the {spec.name} fit failed")
        theta = theta_of(best.x)
        A, y = self._weighted(spec, tests, masks, theta)
        c = bounded_lstsq(A, y, spec.lower)
        r = A @ c - y
        # Jacobian over all parameters: A for the linear ones, central differences for theta
        dtheta = _theta_derivatives(lambda t: self._weighted(spec, tests, masks, t)[0] @ c, theta)
        J = np.column_stack([A, *dtheta])
        self.cov_, self.condition_, self.effective_samples_, _ = gauss_newton_covariance(J, r)
        se = _errors(self.cov_)
        names = spec.linear + spec.nonlinear
        values = np.concatenate([c, theta])
        self.stderr_ = {k: float(s) for k, s in zip(names, se, strict=True)}
        self.ci_ = {k: (float(v - 1.96 * s), float(v + 1.96 * s))
                    for k, v, s in zip(names, values, se, strict=True)}  # fmt: skip
        self.params_ = spec.build(dict(zip(names, values.tolist(), strict=True)), self.v_max)
        self.at_bound_ = [k for k, v, b in zip(spec.linear, c, spec.lower, strict=True) if v <= b]
        self.n_params_ = len(names)
        self.sse_ = float(r @ r)

    def _fit_bouc_wen(self, tests, masks) -> None:
        """Spencer's model has no linear structure: bounded nonlinear least squares on all
        fitted parameters (in units of their starting values), from each of
        :data:`BOUC_WEN_STARTS`, with the exact Jacobian of the force
        (:func:`~semiactive.models.damper_kernels.bouc_wen_sensitivity`), the tests spread over
        numba's threads; ``A``, ``n`` and ``eta`` are held (see
        :class:`~semiactive.models.dampers.BoucWen`)."""
        from scipy.optimize import least_squares

        from semiactive.models.dampers import BoucWen

        names = BOUC_WEN_FITTED
        fit = _BoucWenResidual(tests, masks, self.v_max)

        best = None
        for start in BOUC_WEN_STARTS:
            x0 = np.array([start[k] for k in names], dtype=float)
            scale = np.where(x0 != 0.0, np.abs(x0), 1.0)
            lo = np.array([-np.inf if k == "f_offset" else 0.0 for k in names]) / scale
            res = least_squares(lambda u, sc=scale: fit.residual(u * sc), x0 / scale,
                                jac=lambda u, sc=scale: fit.jacobian(u * sc) * sc,
                                bounds=(lo, np.full(lo.shape, np.inf)), xtol=1e-8,
                                ftol=1e-10, max_nfev=200)  # fmt: skip
            if best is None or res.cost < best[0].cost:
                best = (res, scale)
        if best is None:
            raise IdentificationError("the bouc-wen fit has no starting point (BOUC_WEN_STARTS)")
        res, scale = best
        values = res.x * scale
        if not np.all(np.isfinite(values)):
            raise IdentificationError("the bouc-wen fit failed (non-finite parameters)")
        r = fit.residual(values)
        J = res.jac / scale  # d r / d value
        # a parameter driven to its bound 0 is reported as such, without an interval (its
        # column carries no information about a value it cannot go below)
        free = np.array([k == "f_offset" or v > 1e-6 * sc
                         for k, v, sc in zip(names, values, scale, strict=True)])  # fmt: skip
        self.cov_, self.condition_, self.effective_samples_, _ = gauss_newton_covariance(
            J[:, free], r
        )
        se = _errors(self.cov_)
        kept = [(k, v) for k, v, f in zip(names, values, free, strict=True) if f]
        self.stderr_ = {k: float(e) for (k, _), e in zip(kept, se, strict=True)}
        self.ci_ = {k: (float(v - 1.96 * e), float(v + 1.96 * e))
                    for (k, v), e in zip(kept, se, strict=True)}  # fmt: skip
        self.params_ = BoucWen(**dict(zip(names, values, strict=True)), v_max=self.v_max)
        self.at_bound_ = [k for k, f in zip(names, free, strict=True) if not f]
        self.n_params_ = len(names)
        self.sse_ = float(r @ r)
        self.nfev_ = int(res.nfev)

    def predict(self, test: RigTest) -> np.ndarray:
        """Model force [N] of a test from rest."""
        return self.params_.rig_force(test.x, test.x_dot, test.voltage, test.dt)

    def force_jacobian(self, test: RigTest) -> np.ndarray:
        """``d f / d theta`` [N per unit of each parameter] of the model force of a test, one
        column per parameter of :attr:`ci_` (the fitted parameters off their bounds), in that
        order: the model's own columns for the parameters it is linear in, the exact
        sensitivities for Bouc-Wen, central differences for the others."""
        values = self.params_.to_dict()
        if self.model == "bouc-wen":
            d = self.params_
            v = np.ascontiguousarray(np.broadcast_to(np.asarray(test.voltage, dtype=float),
                                                     test.x.shape))  # fmt: skip
            J = bouc_wen_sensitivity(np.ascontiguousarray(test.x, dtype=float),
                                     np.ascontiguousarray(test.x_dot, dtype=float), v, test.dt,
                                     d.kernel_params(), float(values["f_offset"]))[1]  # fmt: skip
            cols = {k: J[:, i] for i, k in enumerate(BOUC_WEN_SENSITIVITIES)}
        elif self.model == "lugre":
            a0, h = values["a0"], LOG_A0_STEP
            sig = np.array([values[k] for k in PARAM_NAMES[:5]])
            up, dn = (_regressors(test, a0 * math.exp(s)) @ sig for s in (h, -h))
            cols = dict(zip(PARAM_NAMES[:5], _regressors(test, a0).T, strict=True))
            cols["a0"] = (up - dn) / (2 * h) / a0
        else:
            spec = _model_specs()[self.model]
            theta = np.array([values[k] for k in spec.nonlinear])
            c = np.array([values[k] for k in spec.linear])
            cols = dict(zip(spec.linear, spec.columns(test, theta).T, strict=True))
            dtheta = _theta_derivatives(lambda t: spec.columns(test, t) @ c, theta)
            cols.update(zip(spec.nonlinear, dtheta, strict=True))
        return np.column_stack([cols[k] for k in self.ci_])

    def predict_interval(self, test: RigTest, level: float = 0.95):
        """The model force [N] of a test with its interval from the parameters' uncertainty:
        ``(f, lo, hi)``, ``f -+ z sqrt(diag(J C J^T))`` with ``J`` :meth:`force_jacobian`,
        ``C`` the parameters' covariance (:attr:`cov_`, residual correlation included) and
        ``z`` the normal quantile of ``level`` (the delta method: the interval of the model's
        force, not of a new measurement, whose model error it leaves out)."""
        from scipy.stats import norm

        if not 0.0 < level < 1.0:
            raise InputError(f"level must be in (0, 1), got {level!r}")
        f = self.predict(test)
        J = self.force_jacobian(test)
        var = np.einsum("ij,jk,ik->i", J, self.cov_, J)
        half = norm.ppf(0.5 + level / 2) * np.sqrt(np.clip(var, 0.0, None))
        return f, f - half, f + half


class _BoucWenResidual:
    """The weighted residual of Spencer's model over rig tests and its exact Jacobian by
    :data:`BOUC_WEN_FITTED`, the tests computed in parallel (the kernels release the GIL)."""

    def __init__(self, tests, masks, v_max: float) -> None:
        self.v_max = v_max
        self.runs = []
        for t, m in zip(tests, masks, strict=True):
            v = np.ascontiguousarray(np.broadcast_to(np.asarray(t.voltage, dtype=float),
                                                     t.x.shape))  # fmt: skip
            w = 1.0 / (np.ptp(t.force[m]) * math.sqrt(int(m.sum())))
            self.runs.append((np.ascontiguousarray(t.x, dtype=float),
                              np.ascontiguousarray(t.x_dot, dtype=float), v, t.dt, m,
                              t.force[m] * w, w))  # fmt: skip
        self.threads = numba.get_num_threads()
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def _map(self, fn):
        if self.threads == 1:
            return [fn(run) for run in self.runs]
        with ThreadPoolExecutor(self.threads) as pool:
            return list(pool.map(fn, self.runs))

    def _damper(self, values):
        from semiactive.models.dampers import BoucWen

        d = BoucWen(**dict(zip(BOUC_WEN_FITTED, values, strict=True)), v_max=self.v_max)
        return d.kernel_params(), float(d.f_offset)

    def residual(self, values) -> np.ndarray:
        """``(model - measured) w`` over every test's samples after its burn-in; its Jacobian
        is computed with it and kept for :meth:`jacobian` at the same values (SciPy asks for
        the Jacobian where it last asked for the residual)."""
        p, off = self._damper(values)

        def one(run):
            x, xd, v, dt, m, y, w = run
            f, J = bouc_wen_sensitivity(x, xd, v, dt, p, off)
            return f[m] * w - y, J[m] * w

        parts = self._map(one)
        self._last = (np.array(values, dtype=float), np.vstack([J for _, J in parts]))
        return np.concatenate([r for r, _ in parts])

    def jacobian(self, values) -> np.ndarray:
        """``d residual / d values`` (columns in the order of :data:`BOUC_WEN_FITTED`)."""
        if self._last is None or not np.array_equal(self._last[0], values):
            self.residual(values)
        assert self._last is not None
        return self._last[1]
