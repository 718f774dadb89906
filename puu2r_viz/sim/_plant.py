"""The plant step, jitted: task force -> saturated actuator forces -> RK4 -> new state.

One numba call per control period for the whole batch, so that a 1 kHz loop is not
bound by Python overhead (see README "Speed").
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from ..model._kernels import (
    broken,
    broken_chain,
    copy1,
    kin_lite,
    rk4_from,
    rk4_scratch,
    solve4,
)
from ..model._status import ST_DIVERGED, ST_NONFINITE_FORCE, ST_OK
from ._sensing import HWI_DELAY, HWI_LAG, actuate_one, delayed_one


@njit(cache=True, inline="always")
def plant_scratch():
    """Work arrays of ``plant_one``: kinematics (J, H, q, points), J^T, tau command, RK4
    state (Xa, Xda, Xo, Xdo), RK4's own (``rk4_scratch``) and the hardware actuators'
    (the force arriving, the force of an RK4 step)."""
    return ((np.empty((4, 4)), np.empty((4, 4, 4)), np.empty(4), np.empty((4, 3)),
             np.empty((4, 3)), np.empty((2, 3)), np.empty((4, 4)), np.empty(4)),
            (np.empty(4), np.empty(4), np.empty(4), np.empty(4)), rk4_scratch(),
            (np.empty(4), np.empty(4)))


@njit(cache=True)
def plant_one(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
              X_out, Xd_out, err, sat, status, detail, n, ps, known, measured_is_true, hw, hwi,
              hs):
    """One control period of scenario n (``plant_step``'s body); rows (4,) except Fd
    (S, 3, 4) and status, detail (B,) (entry n read and written); ps from ``plant_scratch``.
    hw, hwi, hs: the scenario's hardware options and state (``_sensing``): with a delay or
    a current loop, the saturated command enters the delay line and the actuators make
    what arrives through their lag; tau is then the force of the first RK4 step, F_app
    stays the command's J^T tau (what the controller knows it asked for).

    tau, F_app, sat must be zero on entry (they stay so for a scenario that does not act).
    known >= 0: the model scratch of ps (``ps[2][0]``) holds the kinematics of X, of that
    status (the end of the previous step left them there); -1: it does not. With
    measured_is_true (Xm is X, no noise) they also give J at Xm. On return the scratch holds the
    kinematics of X_out, of status 0 unless the scenario stopped.
    """
    (J, H, qq, Bp, Ap, Rp, JT, t_cmd), (Xa, Xda, Xo, Xdo), (ws, ks), (t_in, t_step) = ps
    if known >= 0 and measured_is_true:
        J = ws[0]
    copy1(X_out, X)
    copy1(Xd_out, Xd)
    pos_err = 0.0
    for k in range(4):
        err[k] = Xr[k] - X[k]
        if k < 3:
            pos_err = max(pos_err, abs(err[k]))
    if status[n] == ST_OK and (pos_err > max_pos or abs(err[3]) > max_ang):
        status[n] = ST_DIVERGED
        detail[n] = pos_err
    if status[n] == ST_OK:
        if known >= 0 and measured_is_true:
            st, de = known, 0.0
        else:
            st, de = kin_lite(P, Xm, qq, J, H, Bp, Ap, Rp)
        if broken_chain(st):
            status[n] = st
            detail[n] = de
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
                status[n] = ST_NONFINITE_FORCE
            else:
                for i in range(4):
                    tau[i] = min(max(t_cmd[i], -limit), limit)
                    sat[i] = abs(t_cmd[i]) >= limit
                for j in range(4):
                    acc = 0.0
                    for i in range(4):
                        acc += J[i, j] * tau[i]
                    F_app[j] = acc
    if status[n] == ST_OK:
        actuators = hwi[HWI_DELAY] > 0 or hwi[HWI_LAG] != 0
        if actuators:
            delayed_one(hwi, hs, tau, t_in)
        copy1(Xa, X)
        copy1(Xda, Xd)
        for s in range(Fd.shape[0]):
            if actuators:
                if hwi[HWI_LAG] != 0:
                    actuate_one(hw, hs, t_in, t_step)
                else:
                    copy1(t_step, t_in)
                if s == 0:
                    copy1(tau, t_step)
                st = rk4_from(P, Xa, Xda, t_step, Fd[s], visc, coul, h, Xo, Xdo, ws, ks,
                              known if s == 0 else -1)
            else:
                st = rk4_from(P, Xa, Xda, tau, Fd[s], visc, coul, h, Xo, Xdo, ws, ks,
                              known if s == 0 else -1)
            if broken(st):
                status[n] = st
                break
            copy1(Xa, Xo)
            copy1(Xda, Xdo)
        if status[n] == ST_OK:
            st, de = kin_lite(P, Xa, ws[2], ws[0], ws[1], ws[3], ws[4], ws[5])
            if st != ST_OK:
                status[n] = st
                detail[n] = de
            else:
                copy1(X_out, Xa)
                copy1(Xd_out, Xda)
                copy1(q, ws[2])
                return
    # q of the state kept (the last valid one for a stopped scenario)
    kin_lite(P, X_out, ws[2], ws[0], ws[1], ws[3], ws[4], ws[5])
    copy1(q, ws[2])


@njit(cache=True)
def _plant_range(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
                 X_out, Xd_out, err, sat, status, detail, hw, hwi, hs, n0, n1):
    """``plant_step`` for scenarios n0 <= n < n1, with one set of work arrays."""
    ps = plant_scratch()
    Fn = np.empty((Fd.shape[0], 3, 4))
    for n in range(n0, n1):
        Fn[:] = Fd[:, :, n]
        plant_one(P[n], Xm[n], F[n], X[n], Xd[n], Fn, visc[n], coul[n], h, limit[n], Xr[n],
                  max_pos, max_ang, tau[n], F_app[n], q[n], X_out[n], Xd_out[n], err[n], sat[n],
                  status, detail, n, ps, -1, False, hw[n], hwi[n], hs[n])


@njit(cache=True)
def _plant_serial(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                  q, X_out, Xd_out, err, sat, status, detail, hw, hwi, hs):
    _plant_range(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
                 X_out, Xd_out, err, sat, status, detail, hw, hwi, hs, 0, X.shape[0])


@njit(cache=True, parallel=True)
def _plant_parallel(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                    q, X_out, Xd_out, err, sat, status, detail, hw, hwi, hs, chunks):
    B = X.shape[0]
    size = (B + chunks - 1) // chunks
    for c in prange(chunks):
        _plant_range(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app,
                     q, X_out, Xd_out, err, sat, status, detail, hw, hwi, hs, c * size,
                     min(B, (c + 1) * size))


PARALLEL_FROM = 16
"""Batches at least this large step on all cores (numba prange); smaller ones serially."""


def plant_step(P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q,
               X_out, Xd_out, err, sat, status, detail, hw, hwi, hs) -> None:
    """Advance a flat batch of B scenarios by one control period.

    Args:
        P: (B, N_PARAMS) true plant parameter vector per scenario (``model._layout``).
        Xm: (B, 4) measured poses (for J).
        F: (B, 4) commanded task force. X, Xd: (B, 4) true state.
        Fd: (S, 3, B, 4) disturbance at t, t + h/2 and t + h of each of S substeps (or
            (S, 3, 1, 4), the same for every scenario).
        visc, coul: (B,) rail friction (N s/m, N). h: substep (s). limit: (B,) force limits (N).
        Xr: (B, 4) reference at t; a scenario whose error Xr - X exceeds max_pos (m, on any
            of x, y, z) or max_ang (rad) has diverged: status ST_DIVERGED, not integrated.
    Outputs (B, ...): tau saturated actuator forces, F_app = J^T tau applied task force,
        q slider positions at the state kept, X_out, Xd_out, err = Xr - X (at t), sat
        (bool, the command reached the limit), status (0 ok), detail (m).
    hw (B, 7), hwi (B, 4), hs (B, N_STATE): the hardware options and state (``_sensing``).
    Scenarios with status != 0 on entry are skipped; one that fails in this step keeps its
    last valid state (frozen) and gets the failing status.
    """
    B = X.shape[0]
    if Fd.shape[2] != B:
        Fd = np.ascontiguousarray(np.broadcast_to(Fd, (Fd.shape[0], 3, B, 4)))
    args = (P, Xm, F, X, Xd, Fd, visc, coul, h, limit, Xr, max_pos, max_ang, tau, F_app, q, X_out,
            Xd_out, err, sat, status, detail, hw, hwi, hs)
    if B >= PARALLEL_FROM:
        _plant_parallel(*args, numba.get_num_threads())
    else:
        _plant_serial(*args)
