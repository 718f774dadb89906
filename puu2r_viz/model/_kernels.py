"""Numba kernels of the model: one state at a time, looped over flat batches.

This is the only implementation of the kinematics and dynamics; the public functions
in ``_kinematics`` and ``_dynamics`` validate, broadcast and reshape around it.
Numba is used because the simulator calls the model four times per 1 ms RK4 step:
numpy's per-call overhead on 4x4 arrays would cap a single run near real time.

Conventions (shared/MECHANISM.md): chains i = 0..3 are the paper's 1..4; bar of chain
i is 0 for chains 0, 1 and 1 for chains 2, 3; R1 = p + Rz(alpha)(0, e, 0), R2 = p - ....
Status codes per state (``_status``): ST_OK; ST_DISCRIMINANT + i negative discriminant on
chain i; ST_STROKE + i slider i beyond its stroke; ST_SINGULAR a singular mass matrix.
``detail`` carries the amount (sqrt(-D) or the overshoot, in m).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._layout import P_E, P_G, P_IZZ, P_L, P_M1, P_M2, P_M3, P_M4, P_QMAX, P_QMIN, P_R, P_S, P_W
from ._status import ST_DISCRIMINANT, ST_OK, ST_SINGULAR, ST_STROKE

N_ROWS = 38
"""Rows of the stacked body Jacobian (see ``body_rows``)."""

SIGMA = np.array([-1.0, 1.0, 1.0, -1.0])
BAR_OF_CHAIN = np.array([0, 0, 1, 1])
U_AXIS = np.array([0, 1, 0, 1])  # rail direction index: chain 0 +X, 1 +Y, 2 +X, 3 +Y
FIRST_U_AXIS = np.array([0, 1, 1, 0])  # U-joint first axis: X, Y, Y, X
OFF_SIGN = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])  # (x: r, y: s)
RAIL_ZERO = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]])  # * W
STROKE_NEG = np.array([True, False, False, True])


@njit(cache=True)
def broken(st):
    """True for a status that leaves no valid state (a broken chain or a singular M)."""
    return (st >= ST_DISCRIMINANT and st < ST_STROKE) or st == ST_SINGULAR


@njit(cache=True)
def broken_chain(st):
    """True for a negative discriminant on some chain."""
    return st >= ST_DISCRIMINANT and st < ST_STROKE


@njit(cache=True)
def _bar_offsets(P, alpha, R, dR, ddR):
    """R_bar - p of both bars and its first and second derivatives w.r.t. alpha: rows of
    R, dR, ddR (2, 3) (one sin and cos for all)."""
    e = P[P_E]
    sa = np.sin(alpha)
    ca = np.cos(alpha)
    for bar in range(2):
        sgn = 1.0 if bar == 0 else -1.0
        R[bar, 0] = -sgn * e * sa
        R[bar, 1] = sgn * e * ca
        R[bar, 2] = 0.0
        dR[bar, 0] = -sgn * e * ca
        dR[bar, 1] = -sgn * e * sa
        dR[bar, 2] = 0.0
        ddR[bar, 0] = sgn * e * sa
        ddR[bar, 1] = -sgn * e * ca
        ddR[bar, 2] = 0.0


@njit(cache=True)
def kin_one(P, X, q, J, H, Bpts, Apts, Rpts):
    """IK, Jacobian dq/dX (4x4), Hessian H[i, j, k] = d2 q_i / dX_j dX_k, points.

    Returns (status, detail). On status != 0 the outputs are partly filled.
    """
    W = P[P_W]
    L = P[P_L]
    R = np.empty((2, 3))
    dR = np.empty((2, 3))
    ddR = np.empty((2, 3))
    d = np.empty(3)
    gX = np.empty(4)
    DX = np.empty(4)
    _bar_offsets(P, X[3], R, dR, ddR)
    for bar in range(2):
        for k in range(3):
            Rpts[bar, k] = X[k] + R[bar, k]
    status = 0
    detail = 0.0
    for i in range(4):
        bar = BAR_OF_CHAIN[i]
        dr = dR[bar]
        ddr = ddR[bar]
        Bpts[i, 0] = Rpts[bar, 0] + OFF_SIGN[i, 0] * P[P_R]
        Bpts[i, 1] = Rpts[bar, 1] + OFF_SIGN[i, 1] * P[P_S]
        Bpts[i, 2] = Rpts[bar, 2]
        for k in range(3):
            d[k] = Bpts[i, k] - W * RAIL_ZERO[i, k]
        ua = U_AXIS[i]
        g = d[ua]
        dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        D = g * g - dd + L * L
        if not D > 0.0:  # also NaN, from overflow at absurd poses
            if status == ST_OK or status >= ST_STROKE:  # a broken chain outranks a stroke
                status = ST_DISCRIMINANT + i
                detail = np.sqrt(-D) if D <= 0.0 else np.inf
            q[i] = np.nan
            continue
        sq = np.sqrt(D)
        sg = SIGMA[i]
        qi = g + sg * sq
        q[i] = qi
        for k in range(3):
            Apts[i, k] = W * RAIL_ZERO[i, k]
        Apts[i, ua] += qi
        # g = u.d, d_X = [I3 | dr]; d_XX only (alpha, alpha) = ddr
        for k in range(3):
            gX[k] = 1.0 if k == ua else 0.0
        gX[3] = dr[ua]
        ddr_u = ddr[ua]
        for k in range(3):
            DX[k] = 2.0 * g * gX[k] - 2.0 * d[k]
        DX[3] = 2.0 * g * gX[3] - 2.0 * (d[0] * dr[0] + d[1] * dr[1] + d[2] * dr[2])
        for j in range(4):
            J[i, j] = gX[j] + sg * DX[j] / (2.0 * sq)
        # D_XX = 2 gX gX^T + 2 g g_XX - 2 d_X^T d_X - 2 (d . ddr) e_a e_a^T
        for j in range(4):
            for k in range(4):
                dxdx = 0.0
                if j < 3 and k < 3:
                    dxdx = 1.0 if j == k else 0.0
                elif j < 3:
                    dxdx = dr[j]
                elif k < 3:
                    dxdx = dr[k]
                else:
                    dxdx = dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]
                Dxx = 2.0 * gX[j] * gX[k] - 2.0 * dxdx
                gxx = 0.0
                if j == 3 and k == 3:
                    gxx = ddr_u
                    Dxx += 2.0 * g * ddr_u - 2.0 * (d[0] * ddr[0] + d[1] * ddr[1] + d[2] * ddr[2])
                H[i, j, k] = gxx + sg * (Dxx / (2.0 * sq) - DX[j] * DX[k] / (4.0 * D * sq))
        if status == 0:
            if STROKE_NEG[i]:
                lo = -P[P_QMAX]
                hi = -P[P_QMIN]
            else:
                lo = P[P_QMIN]
                hi = P[P_QMAX]
            if qi < lo:
                status = ST_STROKE + i
                detail = lo - qi
            elif qi > hi:
                status = ST_STROKE + i
                detail = qi - hi
    return status, detail


@njit(cache=True)
def rows_one(P, X, Xd, J, H, Bpts, Apts, A, Ad, w):
    """Stacked body Jacobian A (38x4), its time derivative Ad and row weights w (38).

    Rows: 0-2 platform COM (m1 + payload); 3 platform yaw rate (Izz); 4-6, 7-9 bar 1, 2
    COM velocity (m2); 10-13 slider i speed along its rail (m4); 14-25 arm i COM
    velocity (m3); 26-37 arm i angular velocity w = n x dn/dt (m3 L^2/12).
    """
    L = P[P_L]
    R = np.empty((2, 3))
    dR = np.empty((2, 3))
    ddR = np.empty((2, 3))
    _bar_offsets(P, X[3], R, dR, ddR)
    JB = np.empty((3, 4))
    JBd = np.empty((3, 4))
    Jd = np.empty(4)
    N = np.empty((3, 4))
    Nd = np.empty((3, 4))
    n = np.empty(3)
    nd = np.empty(3)
    for r_ in range(N_ROWS):
        for c in range(4):
            A[r_, c] = 0.0
            Ad[r_, c] = 0.0
    for k in range(3):
        A[k, k] = 1.0
        w[k] = P[P_M1]
    A[3, 3] = 1.0
    w[3] = P[P_IZZ]
    for bar in range(2):
        dr = dR[bar]
        ddr = ddR[bar]
        base = 4 + 3 * bar
        for k in range(3):
            A[base + k, k] = 1.0
            A[base + k, 3] = dr[k]
            Ad[base + k, 3] = ddr[k] * Xd[3]
            w[base + k] = P[P_M2]
    for i in range(4):
        bar = BAR_OF_CHAIN[i]
        ua = U_AXIS[i]
        dr = dR[bar]
        ddr = ddR[bar]
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += H[i, j, k] * Xd[k]
            Jd[j] = acc
        A[10 + i, :] = J[i, :]
        Ad[10 + i, :] = Jd
        w[10 + i] = P[P_M4]
        for k in range(3):
            for c in range(4):
                JB[k, c] = 0.0
                JBd[k, c] = 0.0
            JB[k, k] = 1.0
            JB[k, 3] = dr[k]
            JBd[k, 3] = ddr[k] * Xd[3]
        for k in range(3):
            n[k] = (Bpts[i, k] - Apts[i, k]) / L
            for c in range(4):
                ua_j = J[i, c] if k == ua else 0.0
                ua_jd = Jd[c] if k == ua else 0.0
                A[14 + 3 * i + k, c] = 0.5 * (JB[k, c] + ua_j)
                Ad[14 + 3 * i + k, c] = 0.5 * (JBd[k, c] + ua_jd)
                N[k, c] = (JB[k, c] - ua_j) / L
                Nd[k, c] = (JBd[k, c] - ua_jd) / L
            w[14 + 3 * i + k] = P[P_M3]
            w[26 + 3 * i + k] = P[P_M3] * L * L / 12.0
        for k in range(3):
            acc = 0.0
            for c in range(4):
                acc += N[k, c] * Xd[c]
            nd[k] = acc
        # J_w = [n]x N, d/dt J_w = [nd]x N + [n]x Nd
        base = 26 + 3 * i
        for c in range(4):
            A[base + 0, c] = n[1] * N[2, c] - n[2] * N[1, c]
            A[base + 1, c] = n[2] * N[0, c] - n[0] * N[2, c]
            A[base + 2, c] = n[0] * N[1, c] - n[1] * N[0, c]
            Ad[base + 0, c] = nd[1] * N[2, c] - nd[2] * N[1, c] + n[1] * Nd[2, c] - n[2] * Nd[1, c]
            Ad[base + 1, c] = nd[2] * N[0, c] - nd[0] * N[2, c] + n[2] * Nd[0, c] - n[0] * Nd[2, c]
            Ad[base + 2, c] = nd[0] * N[1, c] - nd[1] * N[0, c] + n[0] * Nd[1, c] - n[1] * Nd[0, c]


@njit(cache=True)
def weights_one(P, w):
    """The row weights w (38) of ``rows_one`` alone (they depend on the masses only)."""
    L = P[P_L]
    for k in range(3):
        w[k] = P[P_M1]
    w[3] = P[P_IZZ]
    for bar in range(2):
        for k in range(3):
            w[4 + 3 * bar + k] = P[P_M2]
    for i in range(4):
        w[10 + i] = P[P_M4]
        for k in range(3):
            w[14 + 3 * i + k] = P[P_M3]
            w[26 + 3 * i + k] = P[P_M3] * L * L / 12.0


@njit(cache=True)
def mcg_one(P, A, Ad, w, M, C, G):
    """M = A^T W A, C = A^T W Ad, G = g sum over vertical COM rows of w A (task space)."""
    for j in range(4):
        for k in range(4):
            m = 0.0
            c = 0.0
            for r_ in range(N_ROWS):
                m += w[r_] * A[r_, j] * A[r_, k]
                c += w[r_] * A[r_, j] * Ad[r_, k]
            M[j, k] = m
            C[j, k] = c
    g = P[P_G]
    for k in range(4):
        G[k] = g * (w[2] * A[2, k] + w[6] * A[6, k] + w[9] * A[9, k]
                    + w[16] * A[16, k] + w[19] * A[19, k] + w[22] * A[22, k] + w[25] * A[25, k])


@njit(cache=True)
def solve4(Ain, b, x):
    """Solve the 4x4 system Ain x = b (partial pivoting); returns False if singular."""
    a = Ain.copy()
    y = b.copy()
    for col in range(4):
        piv = col
        best = abs(a[col, col])
        for r_ in range(col + 1, 4):
            if abs(a[r_, col]) > best:
                best = abs(a[r_, col])
                piv = r_
        if not best > 1e-300:
            return False
        if piv != col:
            for c in range(4):
                t = a[col, c]
                a[col, c] = a[piv, c]
                a[piv, c] = t
            t = y[col]
            y[col] = y[piv]
            y[piv] = t
        for r_ in range(col + 1, 4):
            f = a[r_, col] / a[col, col]
            for c in range(col, 4):
                a[r_, c] -= f * a[col, c]
            y[r_] -= f * y[col]
    for r_ in range(3, -1, -1):
        acc = y[r_]
        for c in range(r_ + 1, 4):
            acc -= a[r_, c] * x[c]
        x[r_] = acc / a[r_, r_]
    return True


@njit(cache=True)
def kin_batch(P, X, q, J, H, Bp, Ap, Rp, status, detail):
    """``kin_one`` over a flat batch: X (N, 4) -> q (N, 4), J (N, 4, 4), H (N, 4, 4, 4)."""
    for n in range(X.shape[0]):
        st, de = kin_one(P, X[n], q[n], J[n], H[n], Bp[n], Ap[n], Rp[n])
        status[n] = st
        detail[n] = de


@njit(cache=True)
def dyn_batch(P, X, Xd, J, M, C, G, A, Ad, w, status, detail):
    """Kinematics and M (N,4,4), C (N,4,4), G (N,4), body rows A, Ad (N,38,4), w (38,)."""
    q = np.empty(4)
    H = np.empty((4, 4, 4))
    Bp = np.empty((4, 3))
    Ap = np.empty((4, 3))
    Rp = np.empty((2, 3))
    for n in range(X.shape[0]):
        st, de = kin_one(P, X[n], q, J[n], H, Bp, Ap, Rp)
        status[n] = st
        detail[n] = de
        if broken_chain(st):
            continue
        rows_one(P, X[n], Xd[n], J[n], H, Bp, Ap, A[n], Ad[n], w)
        mcg_one(P, A[n], Ad[n], w, M[n], C[n], G[n])


@njit(cache=True)
def scratch():
    """Work arrays for ``xdd_one``: J, H, q, B, A points, R points, rows, Ad, w, M, C, G, rhs."""
    return (np.empty((4, 4)), np.empty((4, 4, 4)), np.empty(4), np.empty((4, 3)),
            np.empty((4, 3)), np.empty((2, 3)), np.empty((N_ROWS, 4)), np.empty((N_ROWS, 4)),
            np.empty(N_ROWS), np.empty((4, 4)), np.empty((4, 4)), np.empty(4), np.empty(4))


@njit(cache=True)
def xdd_one(P, X, Xd, tau, Fd, visc, coul, out, ws):
    """Task acceleration (4) for actuator forces tau and disturbance Fd; returns the status.

    visc (N s/m) and coul (N) add rail friction -visc qdot - coul tanh(qdot / 1 mm/s) to
    each actuator force (the true plant's option; 0 for the paper's frictionless model).
    ws is the tuple of work arrays from ``scratch()``.
    """
    J, H, q, Bp, Ap, Rp = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5]
    st, de = kin_one(P, X, q, J, H, Bp, Ap, Rp)
    if broken_chain(st):
        return st
    if xdd_known(P, X, Xd, tau, Fd, visc, coul, out, ws, False) == ST_SINGULAR:
        return ST_SINGULAR
    return st


@njit(cache=True)
def xdd_known(P, X, Xd, tau, Fd, visc, coul, out, ws, rows_known):
    """``xdd_one`` when ws already holds the kinematics (J, H, points) of X: the compiled
    loop reuses those of the end of the previous step; with rows_known also the body rows
    A, Ad of (X, Xd) and P's weights w. Returns ST_OK or ST_SINGULAR."""
    J, H, q, Bp, Ap, Rp, A, Ad, w, M, C, G, rhs = ws
    if not rows_known:
        rows_one(P, X, Xd, J, H, Bp, Ap, A, Ad, w)
    mcg_one(P, A, Ad, w, M, C, G)
    for j in range(4):
        acc = Fd[j] - G[j]
        for k in range(4):
            acc -= C[j, k] * Xd[k]
        rhs[j] = acc
    for i in range(4):
        ti = tau[i]
        if visc != 0.0 or coul != 0.0:
            qd = 0.0
            for k in range(4):
                qd += J[i, k] * Xd[k]
            ti -= visc * qd + coul * np.tanh(qd / 1e-3)
        for j in range(4):
            rhs[j] += J[i, j] * ti
    if not solve4(M, rhs, out):
        return ST_SINGULAR
    return ST_OK


@njit(cache=True)
def forward_dynamics_batch(P, X, Xd, tau, Fd, visc, coul, Xdd, status):
    """Xdd (N, 4) from actuator forces tau (N, 4) and disturbance Fd (N, 4)."""
    ws = scratch()
    for n in range(X.shape[0]):
        st = xdd_one(P, X[n], Xd[n], tau[n], Fd[n], visc, coul, Xdd[n], ws)
        status[n] = st
        if broken(st):
            for k in range(4):
                Xdd[n, k] = np.nan


@njit(cache=True)
def rk4_scratch():
    """Work arrays for ``rk4_one``: the model's (``scratch()``) and RK4's stages."""
    return scratch(), (np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4),
                       np.empty(4))


@njit(cache=True)
def rk4_one(P, X, Xd, tau, Fd, visc, coul, h, X_out, Xd_out, ws, ks):
    """One classical RK4 step of length h (s) for one scenario, zero-order-hold tau (4,).

    Fd (3, 4) holds the disturbance at t, t + h/2 and t + h. Returns the first non-zero
    kinematic status met in the four stages (a stroke overshoot does not stop the
    integration; a ``broken`` status does and leaves X_out unset). ws, ks: the work
    arrays of ``rk4_scratch()``.
    """
    return rk4_from(P, X, Xd, tau, Fd, visc, coul, h, X_out, Xd_out, ws, ks, -1, False)


@njit(cache=True)
def rk4_from(P, X, Xd, tau, Fd, visc, coul, h, X_out, Xd_out, ws, ks, known, rows_known):
    """``rk4_one``; known >= 0 says ws already holds the kinematics of X, of that status
    (the first stage then skips them; rows_known: the body rows too), -1 that it does
    not."""
    k1, k2, k3, k4, Xs, Vs = ks
    if known >= 0:
        worst = xdd_known(P, X, Xd, tau, Fd[0], visc, coul, k1, ws, rows_known)
        if worst == ST_OK:
            worst = known
    else:
        worst = xdd_one(P, X, Xd, tau, Fd[0], visc, coul, k1, ws)
    if broken(worst):
        return worst
    for k in range(4):
        Xs[k] = X[k] + 0.5 * h * Xd[k]
        Vs[k] = Xd[k] + 0.5 * h * k1[k]
    st = xdd_one(P, Xs, Vs, tau, Fd[1], visc, coul, k2, ws)
    if broken(st):
        return st
    worst = worst if worst != 0 else st
    for k in range(4):
        Xs[k] = X[k] + 0.5 * h * (Xd[k] + 0.5 * h * k1[k])
        Vs[k] = Xd[k] + 0.5 * h * k2[k]
    st = xdd_one(P, Xs, Vs, tau, Fd[1], visc, coul, k3, ws)
    if broken(st):
        return st
    worst = worst if worst != 0 else st
    for k in range(4):
        Xs[k] = X[k] + h * (Xd[k] + 0.5 * h * k2[k])
        Vs[k] = Xd[k] + h * k3[k]
    st = xdd_one(P, Xs, Vs, tau, Fd[2], visc, coul, k4, ws)
    if broken(st):
        return st
    worst = worst if worst != 0 else st
    # second-order system: x' = v, v' = a(x, v)
    for k in range(4):
        X_out[k] = X[k] + h * (Xd[k] + h / 6.0 * (k1[k] + k2[k] + k3[k]))
        Xd_out[k] = Xd[k] + h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
    return worst
