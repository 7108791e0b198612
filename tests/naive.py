"""Slow, obvious NumPy/SciPy twins of the compiled kernels (STUMPY style).

They share no code with :mod:`semiactive` beyond parameter containers, so a test comparing a
kernel with its twin checks the kernel against an independent implementation.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def lugre_force(p, z, xd, v):
    """Equation (2), written out term by term from the paper."""
    sa, s0, s1, s2, sb, a0 = p
    zdot = xd - a0 * abs(xd) * z  # (3)
    return sa * z + s0 * z * v + s1 * zdot + s2 * xd + sb * xd * v


def lugre_response(p, t, x_dot_fn, v_fn, z0=0.0):
    """Integrate (3) with solve_ivp (tight tolerances) and evaluate (2) at the times ``t``."""
    a0 = p[5]
    sol = solve_ivp(
        lambda tt, z: [x_dot_fn(tt) - a0 * abs(x_dot_fn(tt)) * z[0]],
        (t[0], t[-1]), [z0], t_eval=t, rtol=1e-10, atol=1e-14, max_step=(t[1] - t[0]),
    )  # fmt: skip
    z = sol.y[0]
    f = np.array([lugre_force(p, zi, x_dot_fn(ti), v_fn(ti)) for ti, zi in zip(t, z, strict=True)])
    return f, z


def quarter_car_lugre(car, p, road_fn, v, t_end, t_eval, rtol=1e-9, atol=1e-12):
    """The whole plant (1)-(3) as one ODE in (x1, x2, x1', x2', z), solved by solve_ivp."""
    m1, m2, c, k1, k2 = car

    def rhs(t, y):
        x1, x2, v1, v2, z = y
        xd = v2 - v1
        f = lugre_force(p, z, xd, v)
        d = road_fn(t)
        a1 = (c * (v2 - v1) + k2 * (x2 - x1) + k1 * (d - x1) + f) / m1
        a2 = (c * (v1 - v2) + k2 * (x1 - x2) - f) / m2
        return [v1, v2, a1, a2, xd - p[5] * abs(xd) * z]

    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(5), t_eval=t_eval, rtol=rtol, atol=atol,
                    method="DOP853", max_step=1e-3)  # fmt: skip
    return sol.y


def split_scheme(matrices, forces, updates, states, road, volts, dt, n):
    """The engine's scheme written the obvious NumPy way, for any vehicle and dampers.

    Strang splitting: every damper state half a step (``updates[j](s, x, xd, v, h) -> s``),
    RK4 of ``M q'' = -C q' - K q - H f - L d`` with the states frozen (``forces[j](s, x, xd, v)``),
    the second half step. ``road(t) -> d`` (vector), ``volts`` the held voltages or a function
    ``volts(k)`` of the step giving those of step ``k`` (a schedule). Returns the coordinates
    ``q`` at every step, shape ``(n + 1, n_dof)``.
    """
    schedule = volts if callable(volts) else (lambda k: volts)
    M, C, K, H, L = matrices
    nq = M.shape[0]
    q, u = np.zeros(nq), np.zeros(nq)
    s = [np.array(st, dtype=float) for st in states]
    out = [q.copy()]

    def accel(q, u, t):
        x, xd = H.T @ q, H.T @ u
        f = np.array([forces[j](s[j], x[j], xd[j], volts[j]) for j in range(len(forces))])
        return np.linalg.solve(M, -C @ u - K @ q - H @ f - L @ road(t))

    for k in range(n):
        t = k * dt
        volts = schedule(k)  # (what accel reads too)
        x, xd = H.T @ q, H.T @ u
        s = [updates[j](s[j], x[j], xd[j], volts[j], dt / 2) for j in range(len(s))]
        k1q, k1u = u, accel(q, u, t)
        k2q, k2u = u + dt / 2 * k1u, accel(q + dt / 2 * k1q, u + dt / 2 * k1u, t + dt / 2)
        k3q, k3u = u + dt / 2 * k2u, accel(q + dt / 2 * k2q, u + dt / 2 * k2u, t + dt / 2)
        k4q, k4u = u + dt * k3u, accel(q + dt * k3q, u + dt * k3u, t + dt)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        u = u + dt / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
        x, xd = H.T @ q, H.T @ u
        s = [updates[j](s[j], x[j], xd[j], volts[j], dt / 2) for j in range(len(s))]
        out.append(q.copy())
    return np.array(out)


def lugre_update(p, s, x, xd, v, h):
    """Exact step of (3) with ``x'`` held: ``z -> sign(x')/a0 + (z - sign(x')/a0) e^{-a0|x'|h}``."""
    a0 = p[5]
    if xd == 0:
        return s
    zs = np.sign(xd) / a0
    return np.array([zs + (s[0] - zs) * np.exp(-a0 * abs(xd) * h)])


def ou_grid(seed, rate, variance, dt, n):
    """``n`` grid values of an Ornstein-Uhlenbeck process started at zero, in one piece:
    ``z[0] = 0``, ``z[k+1] = exp(-rate dt) z[k] + sqrt(variance (1 - exp(-2 rate dt))) e[k]``,
    ``e = default_rng(seed).standard_normal(n - 1)`` (the definition the random roads stream)."""
    from scipy.signal import lfilter

    phi = np.exp(-rate * dt)
    sigma = np.sqrt(variance * -np.expm1(-2.0 * rate * dt))
    z = np.zeros(n)
    if n > 1:
        z[1:] = lfilter([sigma], [1.0, -phi], np.random.default_rng(seed).standard_normal(n - 1))
    return z


def adaptive_law(meas, est, z_hat, zeta, gains, objective, a0, v_max=None, layer=False):
    """The adaptive law (10)-(13), (22), (24) written plainly in matrix form from the paper's
    section 3 (the compiled ``semiactive.control.adaptive.adaptive_law``'s
    twin): ``r = e' + alpha e``, ``H v beta = K r + H chi + Y phi^ + H (-th11 zeta1 + th13 |x'|
    zeta3)`` solved in the least-squares sense (objective "both") or on the body row
    (objective "body"), then the adaptation laws with the applied ``v``. ``layer``: the
    voltage penalty of ``adaptive-smooth``, ``argmin_v (beta v - num)^2 + delta^2 v^2`` with
    ``delta = gains.beta_layer`` and no guard.

    ``meas`` = dict with x1, x2, x1d, x2d, d; ``est`` = the 10 estimates; returns (v_cmd, v,
    beta, H^T r, estimate rates (10,), filter inputs (3,))."""
    x1, x2, x1d, x2d, d = (meas[k] for k in ("x1", "x2", "x1d", "x2d", "d"))
    H = np.array([-1.0, 1.0])
    alpha = np.diag(gains.alpha)
    K = np.diag(gains.K)
    e, ed = np.array([x1, x2]), np.array([x1d, x2d])
    r = ed + alpha @ e  # (5)
    Y = np.array(
        [
            [gains.alpha[0] * x1d, 0.0, x2d - x1d, d - x1, x2 - x1],
            [0.0, gains.alpha[1] * x2d, x1d - x2d, 0.0, x1 - x2],
        ]
    )  # fmt: skip  (7)
    phi, th1, th2 = est[:5], est[5:8], est[8:]
    xd = x2d - x1d
    chi = -th1[0] * z_hat + th1[2] * abs(xd) * z_hat - th2[0] * xd  # (10)
    beta = th1[1] * z_hat + th2[1] * xd + th1[1] * zeta[1]  # (13)
    if abs(beta) < gains.beta_min and not layer:
        beta = np.copysign(gains.beta_min, beta)
    rhs = K @ r + H * chi + Y @ phi + H * (-th1[0] * zeta[0] + th1[2] * abs(xd) * zeta[2])
    if objective == "body" and layer:  # penalised body row: argmin (H[1] beta v - rhs[1])^2 + ...
        b = H[1] * beta
        v_cmd = b * rhs[1] / (b * b + gains.beta_layer**2)
        htr = r[1]
        dphi = np.diag(gains.gamma_phi) @ (Y[1] * r[1])
        dphi[[0, 3]] = 0.0
    elif objective == "body":  # the body row: H[1] v beta = rhs[1]
        v_cmd = rhs[1] / (H[1] * beta)
        htr = r[1]
        dphi = np.diag(gains.gamma_phi) @ (Y[1] * r[1])
        dphi[[0, 3]] = 0.0  # (the body row has no m1, k1)
    else:  # least squares: argmin_v ||H v beta - rhs||
        v_cmd = (H @ rhs) / ((H @ H) * beta)
        htr = H @ r
        dphi = np.diag(gains.gamma_phi) @ (Y.T @ r)  # (22)
    v = v_cmd if v_max is None else min(max(v_cmd, 0.0), v_max)
    g1, g2, g3 = gains.gamma_1
    rho2 = np.array([xd, v * xd])
    dth2 = -np.diag(gains.gamma_2) @ rho2 * htr
    dth1 = np.array([-g1 * (z_hat + zeta[0]) * htr, -g2 * v * (z_hat + zeta[1]) * htr,
                     g3 * abs(xd) * (z_hat + zeta[2]) * htr])  # fmt: skip
    inputs = np.array([-htr, -v * htr, abs(xd) * htr])  # (24)
    return v_cmd, v, beta, htr, np.concatenate([dphi, dth1, dth2]), inputs


# -- the damper model zoo: plain NumPy rig simulations --------------------------------
def zoo_rig_force(d, x, xd, v, dt, substeps=64):
    """The rig force of any model of ``semiactive.models.dampers.DAMPER_MODELS`` (not LuGre),
    written
    plainly from its equations: per sample interval the velocity is held at its mid value and
    the stroke moves with it. LuGre-type states by ``z' = x' - a0 |x'| z`` integrated with many
    plain RK4 substeps (not the exact exponential of the kernels); Bouc-Wen the same with
    ``substeps`` fixed substeps of RK4."""
    name = type(d).__name__
    n = x.size
    f = np.empty(n)
    if name == "TanhDamper":
        h = np.tanh(d.beta * xd + d.delta * np.sign(x))
        return (
            (d.c_a + d.c_b * v) * xd
            + (d.k_a + d.k_b * v) * x
            + (d.alpha_a + d.alpha_b * v) * h
            + d.f_offset
        )
    if name in ("LuGreStiffness", "Dahl"):
        a0 = d.a0 if name == "LuGreStiffness" else d.rho
        z = 0.0
        for k in range(n):
            if name == "LuGreStiffness":
                zd = xd[k] - a0 * abs(xd[k]) * z
                f[k] = (
                    (d.sigma_a + d.sigma_0 * v[k]) * z
                    + d.sigma_1 * zd
                    + (d.sigma_2 + d.sigma_b * v[k]) * xd[k]
                    + d.k_acc * x[k]
                    + d.f_offset
                )
            else:
                f[k] = (
                    (d.k_a + d.k_b * v[k]) * x[k]
                    + (d.c_a + d.c_b * v[k]) * xd[k]
                    + (d.F_a + d.F_b * v[k]) * a0 * z
                    + d.f_offset
                )
            if k + 1 < n:
                u = 0.5 * (xd[k] + xd[k + 1])
                h = dt / substeps
                for _ in range(substeps):
                    k1 = u - a0 * abs(u) * z
                    k2 = u - a0 * abs(u) * (z + 0.5 * h * k1)
                    k3 = u - a0 * abs(u) * (z + 0.5 * h * k2)
                    k4 = u - a0 * abs(u) * (z + h * k3)
                    z += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return f
    if name == "BoucWen":

        def rates(xx, u, y, z, volt):
            alpha = d.alpha_a + d.alpha_b * volt
            c0 = d.c0_a + d.c0_b * volt
            c1 = d.c1_a + d.c1_b * volt
            yd = (alpha * z + c0 * u + d.k0 * (xx - y)) / (c0 + c1)
            w = u - yd
            zd = -d.gamma * abs(w) * z * abs(z) ** (d.n - 1) - d.beta * w * abs(z) ** d.n + d.A * w
            return yd, zd, c1

        y, z = x[0], 0.0
        for k in range(n):
            yd, _, c1 = rates(x[k], xd[k], y, z, v[k])
            f[k] = c1 * yd + d.k1 * x[k] + d.f_offset
            if k + 1 < n:
                u = 0.5 * (xd[k] + xd[k + 1])
                h = dt / substeps
                for i in range(substeps):
                    xx = x[k] + u * i * h
                    a = rates(xx, u, y, z, v[k])
                    b = rates(xx + 0.5 * h * u, u, y + 0.5 * h * a[0], z + 0.5 * h * a[1], v[k])
                    c = rates(xx + 0.5 * h * u, u, y + 0.5 * h * b[0], z + 0.5 * h * b[1], v[k])
                    e = rates(xx + h * u, u, y + h * c[0], z + h * c[1], v[k])
                    y += h / 6 * (a[0] + 2 * b[0] + 2 * c[0] + e[0])
                    z += h / 6 * (a[1] + 2 * b[1] + 2 * c[1] + e[1])
        return f
    raise ValueError(name)
