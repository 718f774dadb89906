"""Numba kernels of every control law: the only implementation of the laws' arithmetic.

One kernel per controller family (PID, CTC, SMC, the terminal sliding family) loops over
the batch of B scenarios, evaluates the nominal model in-kernel (``model._kernels``) and
writes the force and the diagnostics into ``out`` (n, B, 4), a block the Python class
allocates once per step (so nothing it hands out is ever overwritten later). Gains come
packed as ``gk`` (n_fields, B, 4), in the order of the class's ``KERNEL_GAINS``. The laws
are derived in the docstrings of ``_pid``, ``_ctc``, ``_smc``, ``_aftsmco``, ``_fuzzy``
and ``_observer``; units are SI throughout (m, rad, s, N, N m).

Model kernels return ``(bad, status, detail)``: bad is the first scenario whose measured
pose is outside the workspace (kernel status != 0), or -1; the state is then untouched.

All helpers live in this one file on purpose: numba's on-disk cache of a function is
invalidated by a change of that function's own file only.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model._kernels import cv_one, gravity_one, kin_lite, mass_one, solve4

N_SETS = 7
"""Fuzzy sets per axis."""

UNIT = np.linspace(-1.0, 1.0, N_SETS)
"""Fuzzy set centres for a unit range: a_j = range * UNIT[j]."""

FAM_PID, FAM_CTC, FAM_SMC, FAM_TERMINAL = 0, 1, 2, 3
"""Control-law families of the compiled loop (``sim._loop``): which ``*_law`` a step calls."""


# ---------------------------------------------------------------- shared helpers

@njit(cache=True, inline="always")
def model_scratch():
    """Work arrays of ``nominal_one``: the kinematics J, H (unused), q, B, A, R points."""
    return (np.empty((4, 4)), np.empty((4, 4, 4)), np.empty(4), np.empty((4, 3)),
            np.empty((4, 3)), np.empty((2, 3)))


@njit(cache=True)
def nominal_one(P, X, Xd, V, M, CV, G, ws):
    """Nominal M^ (4, 4), C^(X, Xd) V (4,) and G^ (4,) at one measured X, Xd (4,) (V is
    Xd for every law but SMC's); returns (status, detail). ws keeps the kinematics of X."""
    J, H, q, Bp, Ap, Rp = ws
    st, de = kin_lite(P, X, q, J, H, Bp, Ap, Rp)
    if st != 0:
        return st, de
    nominal_known(P, X, Xd, V, M, CV, G, ws)
    return 0, 0.0


@njit(cache=True)
def nominal_known(P, X, Xd, V, M, CV, G, ws):
    """``nominal_one`` when ws already holds the kinematics of X (the compiled loop's)."""
    mass_one(P, X, ws[0], ws[3], ws[4], M)
    cv_one(P, X, Xd, V, ws[2], ws[0], ws[3], ws[4], CV)
    gravity_one(P, ws[0], G)


@njit(cache=True)
def _nominal(P, X, Xd, V, M, CV, G):
    """Nominal M^ (B, 4, 4), C^ V (B, 4), G^ (B, 4) at the measured X, Xd and V (B, 4).

    Returns (bad, status, detail) as described in the module docstring.
    """
    ws = model_scratch()
    for b in range(X.shape[0]):
        st, de = nominal_one(P, X[b], Xd[b], V[b], M[b], CV[b], G[b], ws)
        if st != 0:
            return b, st, de
    return -1, 0, 0.0


@njit(cache=True)
def _sig(x, g):
    """sig(x)^g = |x|^g sign(x); continuous and 0 at x = 0 for g > 0 (NaN stays NaN)."""
    return abs(x) ** g * np.sign(x)


@njit(cache=True)
def _force(M, a, CV, G, F):
    """F = M a + C v + G (4,) with CV = C v, the computed-torque form of the model-based
    laws."""
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc += M[i, j] * a[j]
        F[i] = acc + CV[i] + G[i]


# ---------------------------------------------------------------- PID, CTC, SMC
# Each law exists once, for one scenario b (``*_law``); the batch kernels loop over it and
# the simulator's compiled loop (``sim._loop``) calls it inside its step.

@njit(cache=True)
def pid_law(gk, b, X, Xd, rX, rXd, dt, integral, F, E, integral_out):
    """PID for scenario b: gk (3, B, 4) kp, ki, kd; rows (4,); integral_out may be integral."""
    for i in range(4):
        e = rX[i] - X[i]
        integ = integral[i] + gk[1, b, i] * e * dt
        F[i] = gk[0, b, i] * e + integ + gk[2, b, i] * (rXd[i] - Xd[i])
        E[i] = e
        integral_out[i] = integ


@njit(cache=True)
def pid_step(gk, X, Xd, rX, rXd, dt, integral, out):
    """PID. gk (3, B, 4): kp, ki, kd. integral (B, 4) the state before the step (N, N m).

    out (3, B, 4): F, e, the integral after the step (F uses the latter: forward Euler).
    """
    for b in range(X.shape[0]):
        pid_law(gk, b, X[b], Xd[b], rX[b], rXd[b], dt, integral[b], out[0, b], out[1, b],
                out[2, b])


@njit(cache=True)
def ctc_law(gk, b, M, CV, G, X, Xd, rX, rXd, rXdd, a, F, E):
    """Computed torque for scenario b on its nominal M, C Xd (CV), G; a (4,) work."""
    for i in range(4):
        e = rX[i] - X[i]
        a[i] = rXdd[i] + gk[1, b, i] * (rXd[i] - Xd[i]) + gk[0, b, i] * e
        E[i] = e
    _force(M, a, CV, G, F)


@njit(cache=True)
def ctc_step(P, gk, X, Xd, rX, rXd, rXdd, out):
    """Computed torque. gk (2, B, 4): kp, kd. out (2, B, 4): F, e."""
    B = X.shape[0]
    M, CV, G = np.empty((B, 4, 4)), np.empty((B, 4)), np.empty((B, 4))
    res = _nominal(P, X, Xd, Xd, M, CV, G)
    if res[0] >= 0:
        return res
    a = np.empty(4)
    for b in range(B):
        ctc_law(gk, b, M[b], CV[b], G[b], X[b], Xd[b], rX[b], rXd[b], rXdd[b], a, out[0, b],
                out[1, b])
    return res


@njit(cache=True)
def smc_v(gk, b, X, rX, rXd, v):
    """v = rXd + lam e (4,), the velocity SMC's C^ multiplies (for ``smc_law``'s CV)."""
    for i in range(4):
        v[i] = rXd[i] + gk[0, b, i] * (rX[i] - X[i])


@njit(cache=True)
def smc_law(gk, b, M, CV, G, X, Xd, rX, rXd, rXdd, a, F, E, S, SW):
    """Classical SMC for scenario b on its nominal M, CV = C^(X, Xd) v with v of
    ``smc_v``, G; a (4,) work."""
    for i in range(4):
        lam, k, width = gk[0, b, i], gk[1, b, i], gk[2, b, i]
        e = rX[i] - X[i]
        ed = rXd[i] - Xd[i]
        s = ed + lam * e
        sw = min(max(s / width, -1.0), 1.0) if width > 0.0 else np.sign(s)
        a[i] = rXdd[i] + lam * ed
        E[i] = e
        S[i] = s
        SW[i] = k * sw
    _force(M, a, CV, G, F)
    for i in range(4):
        F[i] += SW[i]


@njit(cache=True)
def smc_step(P, gk, X, Xd, rX, rXd, rXdd, out):
    """Classical SMC. gk (3, B, 4): lam, k, boundary. out (4, B, 4): F, e, s, switching."""
    B = X.shape[0]
    M, CV, G, V = np.empty((B, 4, 4)), np.empty((B, 4)), np.empty((B, 4)), np.empty((B, 4))
    for b in range(B):
        smc_v(gk, b, X[b], rX[b], rXd[b], V[b])
    res = _nominal(P, X, Xd, V, M, CV, G)
    if res[0] >= 0:
        return res
    a = np.empty(4)
    for b in range(B):
        smc_law(gk, b, M[b], CV[b], G[b], X[b], Xd[b], rX[b], rXd[b], rXdd[b], a,
                out[0, b], out[1, b], out[2, b], out[3, b])
    return res


# ---------------------------------------------------------------- fuzzy gain

@njit(cache=True)
def _firing_one(s, r, xi):
    """Normalised firing strengths xi (N_SETS,) of s for centres r UNIT, width the spacing.

    A softmax of the logits -((s - a_j) / sigma)^2, shifted by their maximum: no 0/0.
    """
    sigma = r * (UNIT[1] - UNIT[0])
    top = -np.inf
    for j in range(N_SETS):
        d = (s - r * UNIT[j]) / sigma
        xi[j] = -d * d
        top = max(top, xi[j])
    total = 0.0
    for j in range(N_SETS):
        xi[j] = np.exp(xi[j] - top)
        total += xi[j]
    for j in range(N_SETS):
        xi[j] /= total


@njit(cache=True)
def _output_one(theta, xi):
    """u_f = theta^T xi for one axis (N_SETS,)."""
    u = 0.0
    for j in range(N_SETS):
        u += theta[j] * xi[j]
    return u


@njit(cache=True)
def fuzzy_firing(s, r, xi):
    """``_firing_one`` over flat arrays: s, r (n,) -> xi (n, N_SETS)."""
    for n in range(s.shape[0]):
        _firing_one(s[n], r[n], xi[n])


@njit(cache=True)
def fuzzy_output(theta, xi, u):
    """``_output_one`` over flat arrays: theta, xi (n, N_SETS) -> u (n,)."""
    for n in range(u.shape[0]):
        u[n] = _output_one(theta[n], xi[n])


# ---------------------------------------------------------------- disturbance observer

@njit(cache=True)
def observer_estimate_one(z, c, Xd, dhat):
    """dhat = z + c Xdot for one scenario: z (4,), c (4, 4), Xd (4,) -> dhat (4,)."""
    for i in range(4):
        acc = z[i]
        for j in range(4):
            acc += c[i, j] * Xd[j]
        dhat[i] = acc


@njit(cache=True)
def observer_estimate(z, c, Xd, dhat):
    """dhat = z + c Xdot: z (B, 4), c (B, 4, 4), Xd (B, 4) -> dhat (B, 4) (N, N m)."""
    for b in range(z.shape[0]):
        observer_estimate_one(z[b], c[b], Xd[b], dhat[b])


@njit(cache=True)
def _observer_prepare_one(M, CXd_G, dhat, M_p, r_p):
    """Keep M^ (4, 4) and r = C^ Xdot + G^ - dhat (4,) for the update with the applied F."""
    for i in range(4):
        r_p[i] = CXd_G[i] - dhat[i]
        for j in range(4):
            M_p[i, j] = M[i, j]


@njit(cache=True)
def observer_prepare(M, CXd_G, dhat, M_p, r_p):
    """``_observer_prepare_one`` over the batch: M (B, 4, 4), CXd_G, dhat (B, 4)."""
    for b in range(M.shape[0]):
        _observer_prepare_one(M[b], CXd_G[b], dhat[b], M_p[b], r_p[b])


@njit(cache=True)
def observer_update_one(z, c, M_p, r_p, F, dt, v, y):
    """``observer_update`` for one scenario: z (4,) in place; v, y (4,) work."""
    for i in range(4):
        v[i] = r_p[i] - F[i]
    if not solve4(M_p, v, y):
        y[:] = np.nan
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc += c[i, j] * y[j]
        z[i] += dt * acc


@njit(cache=True)
def observer_update(z, c, M_p, r_p, F, dt):
    """z += dt L (r - F) with L = c M^-1, i.e. dt c y where M y = r - F; z (B, 4) in place.

    A singular M^ (never inside the workspace) makes that scenario's z NaN, so its next
    force is non-finite and the simulator stops it.
    """
    v = np.empty(4)
    y = np.empty(4)
    for b in range(z.shape[0]):
        observer_update_one(z[b], c[b], M_p[b], r_p[b], F[b], dt, v, y)


# ---------------------------------------------------------------- terminal sliding family

@njit(cache=True)
def terminal_law(gk, b, M, CV, G, X, Xd, rX, rXd, rXdd, dt, use_observer, use_fuzzy, theta,
                 z, c, M_p, r_p, Xd_last, xi, a, CXd_G, F, E, S, F_sw, U, D):
    """TSM, TSMO, AFTSMCO for scenario b on its nominal M, CV = C Xd, G (see
    ``terminal_step``).

    Rows (4,) and this scenario's state: theta (4, N_SETS), z (4,), c, M_p (4, 4), r_p,
    Xd_last (4,); xi (N_SETS,), a, CXd_G (4,) work.
    """
    if use_observer:
        observer_estimate_one(z, c, Xd, D)
    else:
        D[:] = 0.0
    for i in range(4):
        k1, g1, k2, g2, ks = gk[0, b, i], gk[1, b, i], gk[2, b, i], gk[3, b, i], gk[4, b, i]
        e = rX[i] - X[i]
        ed = rXd[i] - Xd[i]
        s = e + k1 * _sig(e, g1) + k2 * _sig(ed, g2)
        if use_fuzzy:
            _firing_one(s, gk[7, b, i], xi)
            u = _output_one(theta[i], xi)
            step = gk[9, b, i] * s * dt  # thetadot = gamma s xi, projected on |theta| <= max
            bound = gk[8, b, i]
            for j in range(N_SETS):
                theta[i, j] = min(max(theta[i, j] + step * xi[j], -bound), bound)
        else:
            phi = gk[6, b, i]
            u = gk[5, b, i] * (np.tanh(s / phi) if phi > 0.0 else np.sign(s))
        # equivalent control, nonsingular form: every exponent here is positive
        gain_e = 1.0 + k1 * g1 * abs(e) ** (g1 - 1.0)
        a[i] = rXdd[i] + gain_e * _sig(ed, 2.0 - g2) / (k2 * g2) + ks * s
        E[i] = e
        S[i] = s
        U[i] = u
        Xd_last[i] = Xd[i]
    for i in range(4):
        sw = 0.0
        acc = 0.0
        cxg = G[i] + CV[i]
        for j in range(4):
            sw += M[i, j] * U[j]
            acc += M[i, j] * a[j]
        CXd_G[i] = cxg
        F_sw[i] = sw
        F[i] = acc + sw + cxg - D[i]
    if use_observer:
        _observer_prepare_one(M, CXd_G, D, M_p, r_p)


@njit(cache=True)
def terminal_step(P, gk, X, Xd, rX, rXd, rXdd, dt, use_observer, use_fuzzy, theta,
                  z, c, M_p, r_p, Xd_last, out):
    """TSM, TSMO, AFTSMCO (see ``_aftsmco``): F = M^ (Xddot_eq + ks s + u_f) + C^ Xdot + G^ - dhat.

    gk (10, B, 4): k1, g1, k2, g2, ks, k_switch, phi, fuzzy_range, theta_max, gamma.
    use_fuzzy: u_f from the fuzzy consequents theta (B, 4, N_SETS), adapted in place;
    else u_f = k_switch sign(s) (tanh(s / phi) for phi > 0). use_observer: dhat from the
    observer state z (B, 4), c (B, 4, 4), and this step's M^, r kept in M_p, r_p for
    ``observer_update``; else dhat = 0 (the observer arrays are not read).
    Xd_last (B, 4) receives Xd. out (6, B, 4): F, e, s, switching = M^ u_f, u_f, dhat.
    """
    B = X.shape[0]
    M, CV, G = np.empty((B, 4, 4)), np.empty((B, 4)), np.empty((B, 4))
    res = _nominal(P, X, Xd, Xd, M, CV, G)
    if res[0] >= 0:
        return res
    xi = np.empty(N_SETS)
    a = np.empty(4)
    CXd_G = np.empty(4)
    no_theta = np.zeros((4, N_SETS))
    no_vec = np.zeros(4)
    no_mat = np.zeros((4, 4))
    for b in range(B):
        th = theta[b] if use_fuzzy else no_theta
        if use_observer:
            terminal_law(gk, b, M[b], CV[b], G[b], X[b], Xd[b], rX[b], rXd[b], rXdd[b], dt,
                         use_observer, use_fuzzy, th, z[b], c[b], M_p[b], r_p[b],
                         Xd_last[b], xi, a, CXd_G, out[0, b], out[1, b], out[2, b], out[3, b],
                         out[4, b], out[5, b])
        else:
            terminal_law(gk, b, M[b], CV[b], G[b], X[b], Xd[b], rX[b], rXd[b], rXdd[b], dt,
                         use_observer, use_fuzzy, th, no_vec, no_mat, no_mat, no_vec,
                         Xd_last[b], xi, a, CXd_G, out[0, b], out[1, b], out[2, b], out[3, b],
                         out[4, b], out[5, b])
    return res
