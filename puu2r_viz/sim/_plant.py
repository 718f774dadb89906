"""The plant step, jitted: task force -> saturated actuator forces -> RK4 -> new state.

One numba call per control period for the whole batch, so that a 1 kHz loop is not
bound by Python overhead (see README "Speed").
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from ..model._kernels import kin_one, rk4_one, rk4_scratch, solve4

# Plant status codes beyond the kinematic ones (1-4 discriminant, 5-8 stroke, 99 singular).
ST_NONFINITE_FORCE = 100
ST_DIVERGED = 101


@njit(cache=True)
def _plant_range(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
                 X_out, Xd_out, err, sat, status, detail, n0, n1):
    """``plant_step`` for scenarios n0 <= n < n1, with one set of work arrays."""
    J = np.empty((4, 4))
    H = np.empty((4, 4, 4))
    qq = np.empty(4)
    Bp = np.empty((4, 3))
    Ap = np.empty((4, 3))
    Rp = np.empty((2, 3))
    JT = np.empty((4, 4))
    t_cmd = np.empty(4)
    Xa = np.empty(4)
    Xda = np.empty(4)
    Xo = np.empty(4)
    Xdo = np.empty(4)
    ws, ks = rk4_scratch()
    for n in range(n0, n1):
        X_out[n] = X[n]
        Xd_out[n] = Xd[n]
        pos_err = 0.0
        for k in range(4):
            err[n, k] = Xr[n, k] - X[n, k]
            if k < 3:
                pos_err = max(pos_err, abs(err[n, k]))
        if status[n] == 0 and (pos_err > max_pos or abs(err[n, 3]) > max_ang):
            status[n] = ST_DIVERGED
            detail[n] = pos_err
        if status[n] == 0:
            st, de = kin_one(P[n], Xm[n], qq, J, H, Bp, Ap, Rp)
            if st >= 1 and st <= 4:
                status[n] = st
                detail[n] = de
            else:
                for i in range(4):
                    for j in range(4):
                        JT[i, j] = J[j, i]
                ok = True
                for k in range(4):
                    if not np.isfinite(F[n, k]):
                        ok = False
                if ok:
                    ok = solve4(JT, F[n], t_cmd)  # tau = J^-T F
                if ok:
                    for i in range(4):
                        if not np.isfinite(t_cmd[i]):
                            ok = False
                if not ok:
                    status[n] = ST_NONFINITE_FORCE
                else:
                    for i in range(4):
                        tau[n, i] = min(max(t_cmd[i], -limit[n]), limit[n])
                        sat[n, i] = abs(t_cmd[i]) >= limit[n]
                    for j in range(4):
                        acc = 0.0
                        for i in range(4):
                            acc += J[i, j] * tau[n, i]
                        F_app[n, j] = acc
        if status[n] == 0:
            Xa[:] = X[n]
            Xda[:] = Xd[n]
            for s in range(Fd.shape[0]):
                st = rk4_one(P[n], Xa, Xda, tau[n], Fd[s, :, n], visc[n], coul[n], h, Xo, Xdo,
                             ws, ks)
                if st != 0 and (st <= 4 or st == 99):
                    status[n] = st
                    break
                Xa[:] = Xo
                Xda[:] = Xdo
            if status[n] == 0:
                st, de = kin_one(P[n], Xa, qq, J, H, Bp, Ap, Rp)
                if st != 0:
                    status[n] = st
                    detail[n] = de
                else:
                    X_out[n] = Xa
                    Xd_out[n] = Xda
        # q of the state kept (the new one, or the last valid one for a stopped scenario)
        kin_one(P[n], X_out[n], qq, J, H, Bp, Ap, Rp)
        q[n] = qq


@njit(cache=True)
def _plant_serial(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                  q, X_out, Xd_out, err, sat, status, detail):
    _plant_range(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
                 X_out, Xd_out, err, sat, status, detail, 0, X.shape[0])


@njit(cache=True, parallel=True)
def _plant_parallel(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                    q, X_out, Xd_out, err, sat, status, detail, chunks):
    B = X.shape[0]
    size = (B + chunks - 1) // chunks
    for c in prange(chunks):
        _plant_range(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                     q, X_out, Xd_out, err, sat, status, detail, c * size, min(B, (c + 1) * size))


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
    args = (P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q, X_out,
            Xd_out, err, sat, status, detail)
    if B >= PARALLEL_FROM:
        _plant_parallel(*args, numba.get_num_threads())
    else:
        _plant_serial(*args)
