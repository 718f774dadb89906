"""Numba helpers the control laws share: the nominal model at the measured state, the
computed-torque force, sig(x)^g, the fuzzy firing strengths, the disturbance observer.

Each family's own law lives in its module (``_pid``, ``_ctc``, ``_smc``, ``_aftsmco``,
``_sta``, ``_adrc``): a batch kernel ``*_step`` over the B scenarios (the Python path)
and a per-scenario law in the family contract (``_family``, the compiled loop). Gains come
packed as ``gk`` (n_fields, B, 4), in the order of the class's ``KERNEL_GAINS``; units are
SI throughout (m, rad, s, N, N m).

Model kernels return ``(bad, status, detail)``: bad is the first scenario whose measured
pose is outside the workspace (kernel status != 0), or -1; the state is then untouched.
numba's on-disk cache of a function is invalidated by a change of that function's own file
only: the compiled loop's name carries a hash of this file and the family's
(``Family.version``), so a change here recompiles it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model._kernels import cv_one, gravity_one, kin_lite, mass_one, solve4

N_SETS = 7
"""Fuzzy sets per axis."""

UNIT = np.linspace(-1.0, 1.0, N_SETS)
"""Fuzzy set centres for a unit range: a_j = range * UNIT[j]."""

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
