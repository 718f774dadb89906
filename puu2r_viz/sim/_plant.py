"""The plant step, jitted: task force -> saturated actuator forces -> RK4 -> new state.

One numba call per control period for the whole batch, so that a 1 kHz loop is not
bound by Python overhead (see README "Speed").
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..model._kernels import kin_one, rk4_batch, solve4

# Plant status codes beyond the kinematic ones (1-4 discriminant, 5-8 stroke, 99 singular).
ST_NONFINITE_FORCE = 100
ST_DIVERGED = 101


@njit(cache=True)
def _plant_one(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
               X_out, Xd_out, err, sat, status, detail):
    """One scenario of ``plant_step`` (1-D slices of the batch arrays; Fd is (S, 3, 4))."""
    J = np.empty((4, 4))
    H = np.empty((4, 4, 4))
    qq = np.empty(4)
    Bp = np.empty((4, 3))
    Ap = np.empty((4, 3))
    Rp = np.empty((2, 3))
    JT = np.empty((4, 4))
    t_cmd = np.empty(4)
    one = np.zeros(1, dtype=np.int64)
    X_out[:] = X
    Xd_out[:] = Xd
    pos_err = 0.0
    for k in range(4):
        err[k] = Xr[k] - X[k]
        if k < 3:
            pos_err = max(pos_err, abs(err[k]))
    if status[0] == 0 and (pos_err > max_pos or abs(err[3]) > max_ang):
        status[0] = ST_DIVERGED
        detail[0] = pos_err
    if status[0] == 0:
        st, de = kin_one(P, Xm, qq, J, H, Bp, Ap, Rp)
        if st >= 1 and st <= 4:
            status[0] = st
            detail[0] = de
        else:
            for i in range(4):
                for j in range(4):
                    JT[i, j] = J[j, i]
            ok = True
            for k in range(4):
                if not np.isfinite(F[k]):
                    ok = False
            if ok:
                ok = solve4(JT, F, t_cmd)  # tau = J^-T F
            if ok:
                for i in range(4):
                    if not np.isfinite(t_cmd[i]):
                        ok = False
            if not ok:
                status[0] = ST_NONFINITE_FORCE
            else:
                for i in range(4):
                    tau[i] = min(max(t_cmd[i], -limit), limit)
                    sat[i] = abs(t_cmd[i]) >= limit
                for j in range(4):
                    acc = 0.0
                    for i in range(4):
                        acc += J[i, j] * tau[i]
                    F_app[j] = acc
    if status[0] == 0:
        Xa = X.reshape(1, 4).copy()
        Xda = Xd.reshape(1, 4).copy()
        Xo = np.empty((1, 4))
        Xdo = np.empty((1, 4))
        tau2 = tau.reshape(1, 4)
        for s in range(Fd.shape[0]):
            one[0] = 0
            rk4_batch(P, Xa, Xda, tau2, Fd[s].reshape(3, 1, 4), visc, coul, h, Xo, Xdo, one)
            if one[0] != 0 and (one[0] <= 4 or one[0] == 99):
                status[0] = one[0]
                break
            Xa[:] = Xo
            Xda[:] = Xdo
        if status[0] == 0:
            st, de = kin_one(P, Xa[0], qq, J, H, Bp, Ap, Rp)
            if st != 0:
                status[0] = st
                detail[0] = de
            else:
                X_out[:] = Xa[0]
                Xd_out[:] = Xda[0]
    # q of the state kept (the new one, or the last valid one for a stopped scenario)
    kin_one(P, X_out, qq, J, H, Bp, Ap, Rp)
    q[:] = qq


@njit(cache=True)
def _plant_serial(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                  q, X_out, Xd_out, err, sat, status, detail):
    for n in range(X.shape[0]):
        fd = np.ascontiguousarray(Fd[:, :, n])
        _plant_one(P[n], Xm[n], F[n], X[n], Xd[n], fd, visc[n], coul[n], h, limit[n], Xr[n],
                   max_pos, max_ang, tau[n], F_app[n], q[n],
                   X_out[n], Xd_out[n], err[n], sat[n], status[n:n + 1], detail[n:n + 1])


@njit(cache=True, parallel=True)
def _plant_parallel(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                    q, X_out, Xd_out, err, sat, status, detail):
    for n in prange(X.shape[0]):
        fd = np.ascontiguousarray(Fd[:, :, n])
        _plant_one(P[n], Xm[n], F[n], X[n], Xd[n], fd, visc[n], coul[n], h, limit[n], Xr[n],
                   max_pos, max_ang, tau[n], F_app[n], q[n],
                   X_out[n], Xd_out[n], err[n], sat[n], status[n:n + 1], detail[n:n + 1])


PARALLEL_FROM = 16
"""Batches at least this large step on all cores (numba prange); smaller ones serially."""


def plant_step(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
               X_out, Xd_out, err, sat, status, detail) -> None:
    """Advance a flat batch of B scenarios by one control period.

    Args:
        P: (B, 13) true plant parameter vector per scenario. Xm: (B, 4) measured poses (for J).
        F: (B, 4) commanded task force. X, Xd: (B, 4) true state.
        Fd: (S, 3, B, 4) disturbance at t, t + h/2 and t + h of each of S substeps (or
            (S, 3, 1, 4), the same for every scenario).
        visc, coul: (B,) rail friction (N s/m, N). h: substep (s). limit: (B,) force limits (N).
        Xr: (B, 4) reference at t; a scenario whose error Xr - X exceeds max_pos (m, on any
            of x, y, z) or max_ang (rad) has diverged: status ST_DIVERGED, not integrated.
    Outputs (B, ...): tau saturated actuator forces, F_app = J^T tau applied task force,
        q slider positions at the state kept, X_out, Xd_out, err = Xr - X (at t), sat
        (bool, the command reached the limit), status (0 ok), detail (m).
    Scenarios with status != 0 on entry are skipped; one that fails in this step keeps its
    last valid state (frozen) and gets the failing status.
    """
    B = X.shape[0]
    if Fd.shape[2] != B:
        Fd = np.ascontiguousarray(np.broadcast_to(Fd, (Fd.shape[0], 3, B, 4)))
    kernel = _plant_parallel if B >= PARALLEL_FROM else _plant_serial
    kernel(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q, X_out,
           Xd_out, err, sat, status, detail)
