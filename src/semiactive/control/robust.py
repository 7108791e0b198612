"""H-infinity tools: a norm we compute ourselves and a *verified* synthesis (general, any plant).

The quarter-car design of the paper's baseline is in :mod:`semiactive.control.hinf`.

Why the synthesis is *verified*: python-control 0.10.2's :func:`control.hinfsyn` calls SLICOT
``SB10AD`` (starting from ``gamma = 1e100``) and returns SB10AD's gamma estimate as ``gam``;
this number can be far below the H-infinity norm that the returned controller really achieves
on the closed loop (for the default quarter-car plant here: reported 0.100, achieved 0.68).
:func:`hinf_synthesis` therefore recomputes the closed loop (lower LFT, :func:`lft_lower`) and
its norm (:func:`hinf_norm`, our own Hamiltonian iteration, not ``control.norm``/``AB13DD``),
and when the claim does not hold it bisects on gamma with the fixed-gamma routine ``SB10FD``,
keeping only controllers whose closed loop is stable and meets the gamma asked for.

Conventions (as :func:`control.hinfsyn`): the generalized plant ``P`` maps
``[w; u] -> [z; y]``; its *last* ``ncon`` inputs are the controls ``u`` and its *last* ``nmeas``
outputs are the measurements ``y``; the controller ``K`` maps ``y -> u`` (positive feedback,
``u = K y``)::

        | A  | B1  B2  |
    P = | C1 | D11 D12 |,        K = | Ak | Bk |
        | C2 | D21 D22 |             | Ck | Dk |

All systems are continuous time. ``control`` and ``slycot`` are imported inside the functions
that need them.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from semiactive.core.errors import InputError, check_positive

__all__ = [
    "HinfSynthesisError",
    "SlycotMissingError",
    "HinfResult",
    "hinf_norm",
    "lft_lower",
    "closed_loop_norm",
    "verify_gamma",
    "hinf_synthesis",
    "hinf_fixed_gamma",
]

_VERIFY_RTOL = 1e-6
"""Relative slack of the achieved-norm check ``||T_zw|| <= gamma (1 + _VERIFY_RTOL)``."""


class HinfSynthesisError(RuntimeError):
    """No controller could be synthesised whose closed loop is stable and meets its gamma."""


class SlycotMissingError(ImportError):
    """The optional dependency ``slycot`` (SLICOT wrappers) is not installed."""


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _require_slycot():
    try:
        import slycot
    except ImportError as exc:  # pragma: no cover - slycot is installed in the dev venv
        raise SlycotMissingError(
            "H-infinity synthesis needs the optional package 'slycot' (pip install slycot)"
        ) from exc
    return slycot


def _check_ss(name: str, sys: Any):
    """Raise :class:`InputError` unless ``sys`` is a continuous-time ``control.StateSpace``."""
    import control

    if not isinstance(sys, control.StateSpace):
        raise InputError(f"{name} must be a control.StateSpace, got {type(sys).__name__}")
    if not sys.isctime():  # dt == 0 (continuous) or None (unspecified) are accepted
        raise InputError(f"{name} must be continuous time (dt = 0), got dt = {sys.dt!r}")
    for mat_name in ("A", "B", "C", "D"):
        if not np.all(np.isfinite(np.asarray(getattr(sys, mat_name), dtype=float))):
            raise InputError(f"{name}.{mat_name} must be finite")
    return sys


def _check_count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InputError(f"{name} must be a positive int, got {value!r}")
    if value < 1:
        raise InputError(f"{name} must be >= 1, got {value!r}")
    return int(value)


def _check_partition(P: Any, nmeas: Any, ncon: Any) -> tuple[int, int]:
    _check_ss("P", P)
    nmeas = _check_count("nmeas", nmeas)
    ncon = _check_count("ncon", ncon)
    if ncon >= P.ninputs:
        raise InputError(
            f"ncon = {ncon} must be smaller than the plant's {P.ninputs} inputs "
            "(at least one exogenous input w is needed)"
        )
    if nmeas >= P.noutputs:
        raise InputError(
            f"nmeas = {nmeas} must be smaller than the plant's {P.noutputs} outputs "
            "(at least one performance output z is needed)"
        )
    return nmeas, ncon


def _check_synthesis_sizes(P: Any, nmeas: Any, ncon: Any) -> tuple[int, int]:
    """:func:`_check_partition` plus the size conditions of SLICOT SB10AD/SB10FD."""
    nmeas, ncon = _check_partition(P, nmeas, ncon)
    if ncon > P.noutputs - nmeas:
        raise InputError(
            f"ncon = {ncon} exceeds the {P.noutputs - nmeas} performance outputs: "
            "D12 cannot have full column rank"
        )
    if nmeas > P.ninputs - ncon:
        raise InputError(
            f"nmeas = {nmeas} exceeds the {P.ninputs - ncon} exogenous inputs: "
            "D21 cannot have full row rank"
        )
    if P.nstates < 1:
        raise InputError("P must have at least one state")
    return nmeas, ncon


def _ss(A, B, C, D):
    import control

    return control.StateSpace(
        np.asarray(A, float), np.asarray(B, float), np.asarray(C, float), np.asarray(D, float)
    )


def _sigma_max(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, omega) -> np.ndarray:
    """Largest singular value of ``G(j w) = C (j w I - A)^-1 B + D`` for each ``w`` in ``omega``."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    n = A.shape[0]
    if n == 0:
        return np.full(omega.shape, np.linalg.norm(D, 2) if D.size else 0.0)
    M = 1j * omega[:, None, None] * np.eye(n)[None, :, :] - A[None, :, :]
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (omega.size, *B.shape)))
    G = C[None, :, :] @ X + D[None, :, :]
    return np.linalg.svd(G, compute_uv=False)[:, 0]


def _initial_grid(poles: np.ndarray, npts_per_decade: int = 30) -> np.ndarray:
    """Frequencies [rad/s] for the initial lower bound: a log grid around the poles + the poles."""
    mags = np.abs(poles)
    mags = mags[mags > 0]
    if mags.size == 0:
        lo, hi = 1e-3, 1e3
    else:
        lo, hi = mags.min() * 1e-2, mags.max() * 1e2
    ndec = max(1.0, math.log10(hi / lo))
    grid = np.logspace(math.log10(lo), math.log10(hi), int(ndec * npts_per_decade) + 1)
    special = np.concatenate([mags, np.abs(poles.imag)])
    return np.unique(np.concatenate([[0.0], grid, special[special > 0]]))


# --------------------------------------------------------------------------------------------
# H-infinity norm
# --------------------------------------------------------------------------------------------


def _hinf_norm_peak(sys, tol: float = 1e-8, *, max_iter: int = 100) -> tuple[float, float]:
    """:func:`hinf_norm` and a frequency [rad/s] where it is attained (``inf`` for ``D``)."""
    _check_ss("sys", sys)
    tol = check_positive("tol", tol)
    if tol >= 1.0:
        raise InputError(f"tol must be < 1, got {tol!r}")
    A = np.asarray(sys.A, float)
    B = np.asarray(sys.B, float)
    C = np.asarray(sys.C, float)
    D = np.asarray(sys.D, float)
    n = A.shape[0]
    sig_d = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if n == 0 or B.size == 0 or C.size == 0:
        return sig_d, math.inf
    poles = np.linalg.eigvals(A)
    if np.any(poles.real >= 0.0):
        return math.inf, math.nan

    # 1. lower bound from a frequency grid, omega = 0 and omega = infinity (the D term)
    omega = _initial_grid(poles)
    sig = _sigma_max(A, B, C, D, omega)
    i = int(np.argmax(sig))
    lb, w_peak = float(sig[i]), float(omega[i])
    if sig_d > lb:
        lb, w_peak = sig_d, math.inf
    if lb == 0.0:
        # a rational G with n states vanishing at more than 2 n frequencies is identically 0
        return 0.0, 0.0

    # 2. Boyd-Balakrishnan / Bruinsma-Steinbuch iteration
    eye_m = np.eye(B.shape[1])
    eye_p = np.eye(C.shape[0])
    for _ in range(max_iter):
        gamma = (1.0 + 2.0 * tol) * lb
        R = gamma**2 * eye_m - D.T @ D
        S = gamma**2 * eye_p - D @ D.T
        Ri = np.linalg.inv(R)
        Si = np.linalg.inv(S)
        F = A + B @ Ri @ D.T @ C
        H = np.block([[F, gamma * (B @ Ri @ B.T)], [-gamma * (C.T @ Si @ C), -F.T]])
        lam = np.linalg.eigvals(H)
        on_axis = np.abs(lam.real) < 1e-6 * np.maximum(1.0, np.abs(lam))
        w = np.unique(np.abs(lam[on_axis].imag))
        w = w[w > 0.0]
        if w.size == 0:
            break
        cand = np.concatenate([w, 0.5 * (w[:-1] + w[1:])]) if w.size > 1 else w
        sig = _sigma_max(A, B, C, D, cand)
        i = int(np.argmax(sig))
        if sig[i] <= gamma:
            # no candidate exceeds gamma: the "imaginary" eigenvalues were numerically spurious
            # (a true crossing always leaves an interval with sigma_max > gamma)
            if sig[i] > lb:
                lb, w_peak = float(sig[i]), float(cand[i])
            break
        lb, w_peak = float(sig[i]), float(cand[i])
    return lb, w_peak


def hinf_norm(sys, tol: float = 1e-8) -> float:
    """H-infinity norm of a continuous-time state-space system, computed here.

    .. math::

        \\|G\\|_\\infty = \\sup_{\\omega \\ge 0} \\bar\\sigma\\big(G(j\\omega)\\big),
        \\qquad G(s) = C (sI - A)^{-1} B + D,

    which is ``inf`` when ``A`` is not Hurwitz (any eigenvalue with ``Re >= 0``; no
    minimal-realisation check is made, so an unstable but hidden mode also gives ``inf``, which
    is the right answer for a closed loop).

    Algorithm (Boyd & Balakrishnan 1990; Bruinsma & Steinbuch 1990):

    1. lower bound ``lb`` = the largest of :math:`\\bar\\sigma(G(j\\omega))` on a log frequency
       grid (30 points per decade from 1/100 of the smallest to 100 times the largest pole
       modulus, plus every pole's modulus and imaginary part), at ``omega = 0``, and
       :math:`\\bar\\sigma(D)` (``omega = inf``);
    2. repeat: ``gamma = (1 + 2 tol) lb``; with :math:`R = \\gamma^2 I - D^T D`,
       :math:`S = \\gamma^2 I - D D^T` (invertible because ``gamma > sigma_max(D)``) and
       :math:`F = A + B R^{-1} D^T C`,

       .. math::

           H = \\begin{bmatrix} F & \\gamma B R^{-1} B^T \\\\
                 -\\gamma C^T S^{-1} C & -F^T \\end{bmatrix};

       ``j omega`` is an eigenvalue of ``H`` iff ``gamma`` is a singular value of
       ``G(j omega)`` (Boyd, Balakrishnan & Kabamba 1989: eliminate ``u, v`` from
       ``G(j omega) u = gamma v``, ``G(j omega)^H v = gamma u``). Note the factor ``gamma`` on
       both off-diagonal blocks: the form without it, ``[[F, B R^-1 B^T], [-C^T S^-1 C, -F^T]]``
       (as first specified for this module), makes the product of the off-diagonal blocks
       scale as ``gamma^-4`` instead of ``gamma^-2`` and is right only at ``gamma = 1`` (for
       ``1/(s + 2)`` its imaginary-axis test switches at ``gamma = 1/sqrt(2)``, not at the
       norm ``1/2``); the form used here is similar (by ``diag(I, gamma I)``) to
       ``[[F, B R^-1 B^T], [-gamma^2 C^T S^-1 C, -F^T]]``. Eigenvalues with
       ``|Re| < 1e-6 max(1, |lambda|)`` are taken as on the
       axis; if there are none, ``sigma_max < gamma`` everywhere and we stop. Otherwise
       ``sigma_max`` is evaluated at those frequencies and at the midpoints of consecutive ones
       (between two consecutive crossings ``sigma_max - gamma`` has one sign, so a true
       crossing leaves a midpoint with ``sigma_max > gamma``), and ``lb`` is raised to the
       largest value. Convergence is quadratic; at most 100 iterations.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system (``dt = 0`` or unspecified).
    tol : float, optional
        Relative accuracy, ``0 < tol < 1``: the result ``lb`` is a value of
        :math:`\\bar\\sigma` actually attained at some frequency and
        ``lb <= ||G||_inf <= (1 + 2 tol) lb``.

    Returns
    -------
    float
        The norm (in the units of output per unit input); ``inf`` if ``A`` is not Hurwitz.

    Raises
    ------
    InputError
        If ``sys`` is not a continuous-time StateSpace or ``tol`` is not in ``(0, 1)``.

    Examples
    --------
    >>> import control
    >>> round(hinf_norm(control.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]])), 10)
    0.5
    """
    return _hinf_norm_peak(sys, tol)[0]


# --------------------------------------------------------------------------------------------
# closed loop
# --------------------------------------------------------------------------------------------


def lft_lower(P, K, nmeas: int, ncon: int):
    """Lower linear fractional transformation :math:`F_l(P, K)` (the closed loop ``w -> z``).

    With ``u = K y`` (positive feedback), ``y = C2 x + D21 w + D22 u`` and
    ``u = Ck xk + Dk y``, the algebraic loop is solved with

    .. math::

        \\begin{bmatrix} u \\\\ y \\end{bmatrix} = M^{-1}\\left(
        \\begin{bmatrix} 0 & C_k \\\\ C_2 & 0 \\end{bmatrix}
        \\begin{bmatrix} x \\\\ x_k \\end{bmatrix} +
        \\begin{bmatrix} 0 \\\\ D_{21} \\end{bmatrix} w \\right), \\qquad
        M = \\begin{bmatrix} I & -D_k \\\\ -D_{22} & I \\end{bmatrix},

    and substituted into ``x' = A x + B1 w + B2 u``, ``xk' = Ak xk + Bk y``,
    ``z = C1 x + D11 w + D12 u``. Closed-loop states are ``[x; xk]``.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, inputs ``[w; u]``, outputs ``[z; y]``.
    K : control.StateSpace
        Controller with ``nmeas`` inputs and ``ncon`` outputs.
    nmeas, ncon : int
        Number of measurements ``y`` (last outputs of ``P``) and controls ``u`` (last inputs).

    Returns
    -------
    control.StateSpace
        ``w -> z``.

    Raises
    ------
    InputError
        Bad arguments, or the loop is not well posed (``I - Dk D22`` singular).
    """
    nmeas, ncon = _check_partition(P, nmeas, ncon)
    _check_ss("K", K)
    if K.ninputs != nmeas or K.noutputs != ncon:
        raise InputError(
            f"K must have {nmeas} inputs and {ncon} outputs, "
            f"got {K.ninputs} inputs and {K.noutputs} outputs"
        )
    A, B, C, D = (np.asarray(m, float) for m in (P.A, P.B, P.C, P.D))
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    n, nk = A.shape[0], Ak.shape[0]
    m1, p1 = B.shape[1] - ncon, C.shape[0] - nmeas
    B1, B2 = B[:, :m1], B[:, m1:]
    C1, C2 = C[:p1, :], C[p1:, :]
    D11, D12 = D[:p1, :m1], D[:p1, m1:]
    D21, D22 = D[p1:, :m1], D[p1:, m1:]

    M = np.block([[np.eye(ncon), -Dk], [-D22, np.eye(nmeas)]])
    if np.linalg.cond(M) > 1e12:
        raise InputError("the feedback loop is not well posed: I - Dk D22 is singular")
    Minv = np.linalg.inv(M)
    Nx = Minv @ np.block([[np.zeros((ncon, n)), Ck], [C2, np.zeros((nmeas, nk))]])
    Nw = Minv @ np.vstack([np.zeros((ncon, m1)), D21])
    Bu = np.block([[B2, np.zeros((n, nmeas))], [np.zeros((nk, ncon)), Bk]])
    Acl = np.block([[A, np.zeros((n, nk))], [np.zeros((nk, n)), Ak]]) + Bu @ Nx
    Bcl = np.vstack([B1, np.zeros((nk, m1))]) + Bu @ Nw
    Dz = np.hstack([D12, np.zeros((p1, nmeas))])
    Ccl = np.hstack([C1, np.zeros((p1, nk))]) + Dz @ Nx
    Dcl = D11 + Dz @ Nw
    return _ss(Acl, Bcl, Ccl, Dcl)


def closed_loop_norm(P, K, nmeas: int, ncon: int) -> float:
    """Achieved closed-loop H-infinity norm :math:`\\|F_l(P, K)\\|_\\infty` (``inf`` if unstable).

    Parameters
    ----------
    P, K : control.StateSpace
        Generalized plant and controller (see :func:`lft_lower`).
    nmeas, ncon : int
        Numbers of measurements and controls.

    Returns
    -------
    float
        The norm computed by :func:`hinf_norm` on :func:`lft_lower`; ``inf`` when the closed
        loop has an eigenvalue with ``Re >= 0``.
    """
    return hinf_norm(lft_lower(P, K, nmeas, ncon))


def verify_gamma(P, K, gamma: float, nmeas: int, ncon: int, *, rtol: float = _VERIFY_RTOL) -> bool:
    """True iff ``K`` stabilises ``P`` and achieves ``||F_l(P, K)||_inf <= gamma (1 + rtol)``.

    Parameters
    ----------
    P, K : control.StateSpace
        Generalized plant and controller (see :func:`lft_lower`).
    gamma : float
        Claimed bound on the closed-loop norm, > 0.
    nmeas, ncon : int
        Numbers of measurements and controls.
    rtol : float, optional
        Relative slack for rounding, >= 0 (default ``1e-6``).
    """
    gamma = check_positive("gamma", gamma)
    if not (isinstance(rtol, int | float) and math.isfinite(rtol) and rtol >= 0.0):
        raise InputError(f"rtol must be a finite number >= 0, got {rtol!r}")
    achieved = closed_loop_norm(P, K, nmeas, ncon)
    return bool(math.isfinite(achieved) and achieved <= gamma * (1.0 + rtol))


# --------------------------------------------------------------------------------------------
# synthesis
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HinfResult:
    """Outcome of :func:`hinf_synthesis`.

    Attributes
    ----------
    controller : control.StateSpace
        Continuous controller ``K``: inputs the ``nmeas`` measurements, outputs the ``ncon``
        controls (``u = K y``).
    gamma : float
        *Verified* achieved closed-loop norm :math:`\\|F_l(P, K)\\|_\\infty` (by
        :func:`hinf_norm` on :func:`lft_lower`), finite.
    reported_gamma : float
        The ``gam`` that :func:`control.hinfsyn` reported (``nan`` if it failed).
    closed_loop : control.StateSpace
        :func:`lft_lower` ``(P, controller)``, ``w -> z``.
    method : str
        ``"hinfsyn"`` (hinfsyn's controller met its claim) or ``"sb10fd-bisection"``.
    iterations : int
        Number of fixed-gamma ``SB10FD`` syntheses tried (0 for ``"hinfsyn"``).
    hinfsyn_gamma : float
        Achieved norm of hinfsyn's own controller (``inf`` if its loop is unstable, ``nan`` if
        hinfsyn failed).
    """

    controller: Any
    gamma: float
    reported_gamma: float
    closed_loop: Any
    method: str
    iterations: int
    hinfsyn_gamma: float = math.nan


def _sb10fd_try(P, nmeas: int, ncon: int, gamma: float):
    """Fixed-gamma SB10FD; returns ``(K, CL, achieved)`` if accepted, else ``None``."""
    slycot = _require_slycot()
    from slycot.exceptions import SlycotError

    A, B, C, D = (np.asarray(m, float) for m in (P.A, P.B, P.C, P.D))
    n, m = B.shape
    p = C.shape[0]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            Ak, Bk, Ck, Dk, _rcond = slycot.sb10fd(n, m, p, ncon, nmeas, gamma, A, B, C, D)
    except (SlycotError, ValueError, np.linalg.LinAlgError):
        return None
    if not all(np.all(np.isfinite(x)) for x in (Ak, Bk, Ck, Dk)):
        return None
    K = _ss(Ak, Bk, Ck, Dk)
    try:
        CL = lft_lower(P, K, nmeas, ncon)
    except InputError:
        return None
    achieved = hinf_norm(CL)
    if math.isfinite(achieved) and achieved <= gamma * (1.0 + _VERIFY_RTOL):
        return K, CL, achieved
    return None


def hinf_synthesis(
    P,
    nmeas: int,
    ncon: int,
    *,
    gamma_tol: float = 1e-3,
    max_bisections: int = 60,
    _force_bisection: bool = False,
) -> HinfResult:
    """(Sub)optimal H-infinity controller whose achieved closed-loop norm is verified.

    Minimises (approximately) :math:`\\gamma = \\|F_l(P, K)\\|_\\infty` over stabilising ``K``.

    1. :func:`control.hinfsyn` (SLICOT ``SB10AD``) gives ``K0`` and a reported ``gamma_r``.
       The closed loop is rebuilt with :func:`lft_lower` and its norm ``g0`` computed with
       :func:`hinf_norm`. If the loop is stable and ``g0 <= gamma_r (1 + gamma_tol)``, ``K0`` is
       returned (``method = "hinfsyn"``).
    2. Otherwise (python-control 0.10.2's ``gamma_r`` can be far below ``g0``) bisect on gamma
       with the fixed-gamma central controller of SLICOT ``SB10FD``. A trial gamma is
       *accepted* only if ``SB10FD`` succeeds, the closed loop is stable and its achieved norm
       is ``<= gamma (1 + 1e-6)``. The upper end starts at ``g0`` (or 1 if hinfsyn failed or
       was unstable) and is doubled until accepted (at most 60 times); ``gamma_r`` is then
       tried: if rejected it is the lower end, if accepted the upper end (lower end 0).
       Bisection (which assumes that acceptance is monotone in gamma, as it is in exact
       arithmetic above the optimum) stops when ``hi - lo <= gamma_tol hi`` or after
       ``max_bisections`` trials; the accepted controller with the smallest achieved norm is
       returned (``method = "sb10fd-bisection"``).

    The private keyword ``_force_bisection=True`` (for tests) skips the acceptance of step 1.

    Parameters
    ----------
    P : control.StateSpace
        Continuous-time generalized plant, inputs ``[w; u]``, outputs ``[z; y]``; must satisfy
        the usual assumptions (``(A, B2)`` stabilisable, ``(C2, A)`` detectable, ``D12`` full
        column rank, ``D21`` full row rank, no invariant zeros on the imaginary axis).
    nmeas : int
        Number of measurements = the last ``nmeas`` outputs of ``P`` (controller inputs).
    ncon : int
        Number of controls = the last ``ncon`` inputs of ``P`` (controller outputs).
    gamma_tol : float, keyword-only
        Relative tolerance on gamma, ``0 < gamma_tol < 1`` (default ``1e-3``).
    max_bisections : int, keyword-only
        Maximal number of bisection trials, >= 0 (default 60).

    Returns
    -------
    HinfResult
        ``.gamma`` is the verified achieved norm.

    Raises
    ------
    InputError
        Bad arguments (``P`` not a continuous StateSpace, counts not positive ints or too large).
    SlycotMissingError
        ``slycot`` is not installed.
    HinfSynthesisError
        Neither hinfsyn nor any ``SB10FD`` trial gave an accepted controller.
    """
    nmeas, ncon = _check_synthesis_sizes(P, nmeas, ncon)
    gamma_tol = check_positive("gamma_tol", gamma_tol)
    if gamma_tol >= 1.0:
        raise InputError(f"gamma_tol must be < 1, got {gamma_tol!r}")
    if isinstance(max_bisections, bool) or not isinstance(max_bisections, int | np.integer):
        raise InputError(f"max_bisections must be an int >= 0, got {max_bisections!r}")
    if max_bisections < 0:
        raise InputError(f"max_bisections must be >= 0, got {max_bisections!r}")
    _require_slycot()

    K0, CL0, reported, g0 = _hinfsyn_verified(P, nmeas, ncon)
    if (
        not _force_bisection
        and K0 is not None
        and math.isfinite(g0)
        and math.isfinite(reported)
        and g0 <= reported * (1.0 + gamma_tol)
    ):
        return HinfResult(K0, g0, reported, CL0, "hinfsyn", 0, g0)
    return _sb10fd_bisection(P, nmeas, ncon, g0, reported, gamma_tol, max_bisections)


def _hinfsyn_verified(P, nmeas: int, ncon: int) -> tuple[Any, Any, float, float]:
    """Step 1 of :func:`hinf_synthesis`: ``(K0, closed loop, reported gamma, achieved norm)``
    of :func:`control.hinfsyn` (``None, None, nan, nan`` where it fails)."""
    import control

    reported = math.nan
    g0 = math.nan
    K0 = CL0 = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            K0, _cl, reported, _rc = control.hinfsyn(P, nmeas, ncon)
        reported = float(reported)
        CL0 = lft_lower(P, K0, nmeas, ncon)
        g0 = hinf_norm(CL0)
    except ImportError as exc:  # control.exception.ControlSlycot
        raise SlycotMissingError(str(exc)) from exc
    except (RuntimeError, ArithmeticError, ValueError, TypeError, np.linalg.LinAlgError):
        # SLICOT's errors (SlycotError: RuntimeError with ArithmeticError or ValueError),
        # python-control's ControlArgument (a TypeError) and linear-algebra failures of the
        # closed loop fall through to the bisection, which finds the controller anew
        K0 = CL0 = None
    return K0, CL0, reported, g0


def _sb10fd_bisection(P, nmeas: int, ncon: int, g0: float, reported: float, gamma_tol: float,
                      max_bisections: int) -> HinfResult:  # fmt: skip
    """Step 2 of :func:`hinf_synthesis`: the fixed-gamma bisection with SB10FD, from the
    achieved norm ``g0`` and the reported gamma of step 1 (either may be nan)."""
    trials = 0
    best: tuple[Any, Any, float] | None = None

    def attempt(gamma: float) -> bool:
        nonlocal trials, best
        trials += 1
        out = _sb10fd_try(P, nmeas, ncon, gamma)
        if out is None:
            return False
        if best is None or out[2] < best[2]:
            best = out
        return True

    hi = g0 if math.isfinite(g0) and g0 > 0 else 1.0
    for _ in range(61):
        if attempt(hi):
            break
        hi *= 2.0
    else:
        raise HinfSynthesisError(
            f"SB10FD found no stabilising controller meeting its gamma up to gamma = {hi:g}"
        )
    lo = 0.0
    if math.isfinite(reported) and 0.0 < reported < hi:
        if attempt(reported):
            hi = reported
        else:
            lo = reported
    n_bis = 0
    while hi - lo > gamma_tol * hi and n_bis < max_bisections:
        mid = 0.5 * (lo + hi)
        n_bis += 1
        if attempt(mid):
            hi = mid
        else:
            lo = mid
    if best is None:  # pragma: no cover - hi was accepted above
        raise HinfSynthesisError("no accepted controller")
    K, CL, achieved = best
    return HinfResult(K, achieved, reported, CL, "sb10fd-bisection", trials, g0)


def hinf_fixed_gamma(P, nmeas: int, ncon: int, gamma: float) -> HinfResult:
    """Verified central (sub-optimal) H-infinity controller for a given gamma (SLICOT SB10FD).

    For ``gamma`` above the optimum, SB10FD returns the Glover-Doyle central controller; it
    is accepted only if the closed loop :func:`lft_lower` ``(P, K)`` is stable and its norm
    (:func:`hinf_norm`) is ``<= gamma (1 + 1e-6)``. As ``gamma`` grows the central controller
    tends to the H2 (LQG) optimal one, so asking for a ``gamma`` somewhat above the optimum
    trades worst-case for average (RMS) performance and gives a better-conditioned controller
    (the near-optimal central controller has very fast poles).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant (see :func:`hinf_synthesis`).
    nmeas, ncon : int
        Numbers of measurements (last outputs) and controls (last inputs).
    gamma : float
        Requested bound on the closed-loop norm, > 0.

    Returns
    -------
    HinfResult
        ``method = "sb10fd"``, ``reported_gamma = gamma`` (asked), ``iterations = 1``,
        ``.gamma`` the verified achieved norm.

    Raises
    ------
    InputError
        Bad arguments.
    SlycotMissingError
        ``slycot`` is not installed.
    HinfSynthesisError
        SB10FD failed (gamma too small) or its controller did not meet ``gamma``.
    """
    nmeas, ncon = _check_synthesis_sizes(P, nmeas, ncon)
    gamma = check_positive("gamma", gamma)
    out = _sb10fd_try(P, nmeas, ncon, gamma)
    if out is None:
        raise HinfSynthesisError(
            f"no stabilising SB10FD controller with closed-loop norm <= gamma = {gamma:g}"
        )
    K, CL, achieved = out
    return HinfResult(K, achieved, gamma, CL, "sb10fd", 1, math.nan)
