"""The closed loop compiled: a chunk of control steps of every scenario in one numba call.

Per scenario and step (the order of ``Simulator``'s Python path, which it equals):
measurement noise, the control law of a built-in controller (``control._kernels``'s
``*_law``, on the nominal model at the measured state), the plant (``_plant.plant_one``:
J^-T F, saturation, RK4 with the disturbance, stop checks), the observer update with the
applied force, the history row, the disturbance noise filter. Python runs between chunks
only: it samples the reference and the deterministic disturbance of the chunk (one
vectorised call each), draws each scenario's random numbers from its own generator and
turns new stops into reasons. Scenarios are independent within a chunk, so the loop runs
scenario by scenario (over both cores with ``prange`` for large batches); a scenario that
stops early has its remaining rows of the chunk filled with its frozen state.

History rows go into the simulator's ring buffer ``hist`` (N_FIELDS, B, capacity, 4) in the
order of ``HISTORY_FIELDS`` (each scenario's steps contiguous: a batch writes streams, not
scattered lines).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..control._kernels import (
    FAM_CTC,
    FAM_PID,
    FAM_SMC,
    N_SETS,
    ctc_law,
    model_scratch,
    nominal_known,
    nominal_one,
    observer_update_one,
    pid_law,
    smc_law,
    smc_v,
    terminal_law,
)
from ..model._kernels import copy1, kin_lite
from ..model._layout import P_M1
from ..model._status import ST_MEASURED_OUTSIDE, ST_OK
from ._plant import PARALLEL_FROM as PARALLEL_FROM
from ._plant import plant_one, plant_scratch

H_REF, H_X, H_XDOT, H_ERR, H_Q, H_TAU, H_F, H_FD, H_DHAT, H_SW = range(10)
"""Rows of ``hist``, in the order of ``HISTORY_FIELDS``."""


@njit(cache=True)
def _scenario(b, K, share, fam, use_obs, use_fuzzy, Pn, P, visc, coul, limit, max_pos,
              max_ang, dt, h, gk, integral, theta, z, c, M_p, r_p, Xd_last, rX, rXd, rXdd, Fd_det,
              dscale, noise_pos, noise_vel, meas_rn, dnoise, dnstd, da, dist_rn,
              X, Xd, q, tau, Fapp, sat, status, detail, hist, hsat, pos0, cap, pay):
    """Steps 0..K-1 of scenario b while it runs; returns the steps taken (the stopping one
    included). share: the measured pose is the true one and the nominal model has the
    plant's geometry, so the kinematics of X (computed once at the end of each step) serve
    the controller, J^-T F and the first RK4 stage alike. pay: (K,) payload picked by the
    reference at each step (kg, added to the plant's platform mass) or (0,): none."""
    S = Fd_det.shape[1]
    meas_noisy = meas_rn.shape[0] > 0
    dist_noisy = dist_rn.shape[0] > 0
    ws = model_scratch()
    ps = plant_scratch()
    M, CV, G, V = np.empty((4, 4)), np.empty(4), np.empty(4), np.empty(4)
    Xm, Xdm = np.empty(4), np.empty(4)
    Fc, E, Sv, SW, U, D = (np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4),
                           np.empty(4))
    a, v, y, CXd_G = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    xi = np.empty(N_SETS)
    Fdb = np.empty((S, 3, 4))
    Xo, Xdo, qn, err = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    sq = math.sqrt(1.0 - da * da)
    kin = ps[2][0]  # the plant's model scratch: after each step, the kinematics of X
    known = -1
    Pb = P[b].copy()  # the plant's vector; a payload schedule changes its platform mass
    m1 = Pb[P_M1]
    for j in range(K):
        if status[b] != ST_OK:
            return j
        if known < 0:
            known, _ = kin_lite(Pb, X[b], kin[2], kin[0], kin[1], kin[3], kin[4], kin[5])
        for k in range(4):
            if meas_noisy:
                Xm[k] = X[b, k] + noise_pos[b, k] * meas_rn[b, j, 0, k]
                Xdm[k] = Xd[b, k] + noise_vel[b, k] * meas_rn[b, j, 1, k]
            else:
                Xm[k] = X[b, k]
                Xdm[k] = Xd[b, k]
        for s in range(S):
            for r in range(3):
                for k in range(4):
                    if dist_noisy:
                        Fdb[s, r, k] = (Fd_det[j, s, r, k] + dnoise[b, k] * dnstd[k]) * dscale[b]
                    else:
                        Fdb[s, r, k] = Fd_det[j, s, r, k] * dscale[b]
        SW[:] = 0.0
        D[:] = 0.0
        ok = True
        if fam == FAM_PID:
            pid_law(gk, b, Xm, Xdm, rX[j], rXd[j], dt, integral[b], Fc, E, integral[b])
        else:
            if fam == FAM_SMC:
                smc_v(gk, b, Xm, rX[j], rXd[j], V)
            else:
                copy1(V, Xdm)
            if share:
                st, de = known, 0.0
                if st == ST_OK:
                    nominal_known(Pn, Xm, Xdm, V, M, CV, G, kin)
            else:
                st, de = nominal_one(Pn, Xm, Xdm, V, M, CV, G, ws)
            if st != ST_OK:
                status[b] = ST_MEASURED_OUTSIDE
                detail[b] = de
                ok = False
            elif fam == FAM_CTC:
                ctc_law(gk, b, M, CV, G, Xm, Xdm, rX[j], rXd[j], rXdd[j], a, Fc, E)
            elif fam == FAM_SMC:
                smc_law(gk, b, M, CV, G, Xm, Xdm, rX[j], rXd[j], rXdd[j], a, Fc, E, Sv, SW)
            else:
                terminal_law(gk, b, M, CV, G, Xm, Xdm, rX[j], rXd[j], rXdd[j], dt, use_obs,
                             use_fuzzy, theta[b], z[b], c[b], M_p[b], r_p[b], Xd_last[b], xi, a,
                             CXd_G, Fc, E, Sv, SW, U, D)
        tau[b, :] = 0.0
        Fapp[b, :] = 0.0
        sat[b, :] = False
        if pay.shape[0] > 0:
            Pb[P_M1] = m1 + pay[j]
        plant_one(Pb, Xm, Fc, X[b], Xd[b], Fdb, visc[b], coul[b], h, limit[b], rX[j],
                  max_pos, max_ang, tau[b], Fapp[b], qn, Xo, Xdo, err, sat[b], status, detail,
                  b, ps, known, not meas_noisy)
        known = ST_OK
        if ok and use_obs:
            observer_update_one(z[b], c[b], M_p[b], r_p[b], Fapp[b], dt, v, y)
        row = (pos0 + j) % cap
        for k in range(4):
            hist[H_REF, b, row, k] = rX[j, k]
            hist[H_X, b, row, k] = X[b, k]
            hist[H_XDOT, b, row, k] = Xd[b, k]
            hist[H_ERR, b, row, k] = err[k]
            hist[H_Q, b, row, k] = q[b, k]
            hist[H_TAU, b, row, k] = tau[b, k]
            hist[H_F, b, row, k] = Fapp[b, k]
            hist[H_FD, b, row, k] = Fdb[0, 0, k]
            d_, s_ = D[k], SW[k]
            if status[b] != ST_OK and not (np.isfinite(d_) and np.isfinite(s_)):
                d_, s_ = 0.0, 0.0  # a controller that blew up: the history stays finite
            hist[H_DHAT, b, row, k] = d_
            hist[H_SW, b, row, k] = s_
            hsat[b, row, k] = sat[b, k]
            X[b, k] = Xo[k]
            Xd[b, k] = Xdo[k]
            q[b, k] = qn[k]
            if dist_noisy:
                dnoise[b, k] = da * dnoise[b, k] + sq * dist_rn[b, j, k]
    return K


@njit(cache=True)
def _frozen_rows(b, j0, n, rX, Fd_det, dscale, dnoise, dnstd, da, dist_rn, X, Xd, q, hist, hsat,
                 pos0, cap):
    """Rows j0..n-1 of a stopped scenario b: its frozen state, no force."""
    dist_noisy = dist_rn.shape[0] > 0
    sq = math.sqrt(1.0 - da * da)
    for j in range(j0, n):
        row = (pos0 + j) % cap
        for k in range(4):
            hist[H_REF, b, row, k] = rX[j, k]
            hist[H_X, b, row, k] = X[b, k]
            hist[H_XDOT, b, row, k] = Xd[b, k]
            hist[H_ERR, b, row, k] = rX[j, k] - X[b, k]
            hist[H_Q, b, row, k] = q[b, k]
            hist[H_TAU, b, row, k] = 0.0
            hist[H_F, b, row, k] = 0.0
            hist[H_FD, b, row, k] = (Fd_det[j, 0, 0, k] + (dnoise[b, k] * dnstd[k]
                                                           if dist_noisy else 0.0)) * dscale[b]
            hist[H_DHAT, b, row, k] = 0.0
            hist[H_SW, b, row, k] = 0.0
            hsat[b, row, k] = False
            if dist_noisy:
                dnoise[b, k] = da * dnoise[b, k] + sq * dist_rn[b, j, k]


@njit(cache=True)
def run_chunk(K, share, fam, use_obs, use_fuzzy, Pn, P, visc, coul, limit, max_pos,
              max_ang, dt, h, gk, integral, theta, z, c, M_p, r_p, Xd_last, rX, rXd, rXdd,
              Fd_det, dscale, noise_pos, noise_vel, meas_rn, dnoise, dnstd, da, dist_rn, X, Xd, q,
              tau, Fapp, sat, status, detail, hist, hsat, pos0, cap, steps, pay):
    """Up to K control steps of every scenario; returns the steps taken (< K when every
    scenario stopped). Arrays are the simulator's and the controller's state, in place.

    Args:
        K: steps in this chunk (``run_chunk_parallel``: the same over numba's threads).
        share: no measurement noise and the nominal geometry is the plants' (the
            kinematics of each state are then computed once per step, see ``_scenario``).
        fam, use_obs, use_fuzzy: the controller family (``control._kernels.FAM_*``) and,
            for the terminal family, its observer and fuzzy flags.
        Pn: (13,) nominal parameter vector; P (B, 13) the true plants'.
        visc, coul, limit: (B,) friction (N s/m, N) and force limits (N).
        max_pos, max_ang: divergence limits (m, rad). dt: control period; h: RK4 step (s).
        gk, integral, theta, z, c, M_p, r_p, Xd_last: the controller's packed gains and
            state (``Controller.loop_spec``).
        rX, rXd, rXdd: (K, 4) reference of each step. Fd_det: (K, S, 3, 4) the
            deterministic disturbance at the RK4 stage times of each step; dscale (B,)
            each scenario's factor on its whole F_d (``PlantConfig.disturbance_scale``).
        noise_pos, noise_vel: (B, 4) measurement noise std; meas_rn (B, K, 2, 4) the
            standard normal draws (or (0, K, 2, 4) without measurement noise).
        dnoise: (B, 4) disturbance noise filter state; dnstd (4,) its std (N, N m); da the
            filter pole; dist_rn (B, K, 4) the draws (or (0, K, 4) without that noise).
        X, Xd, q, tau, Fapp: (B, 4) state, slider positions, last actuator / task forces;
            sat (B, 4) bool; status (B,) int64; detail (B,).
        hist: (10, B, cap, 4) ring buffer, hsat (B, cap, 4); row pos0 is this chunk's first.
        steps: (B,) int64 output, the steps each scenario took while running (its stopping
            step included).
        pay: (K,) payload (kg) the reference carries at each step, added to every plant's
            platform mass (a pick-and-place cycle), or (0,) for none.
    """
    args = (K, share, fam, use_obs, use_fuzzy, Pn, P, visc, coul, limit, max_pos, max_ang, dt,
            h, gk, integral, theta, z, c, M_p, r_p, Xd_last, rX, rXd, rXdd, Fd_det, dscale,
            noise_pos, noise_vel, meas_rn, dnoise, dnstd, da, dist_rn, X, Xd, q, tau, Fapp, sat,
            status, detail, hist, hsat, pos0, cap, pay)
    for b in range(X.shape[0]):
        steps[b] = _scenario(b, *args)
    return _finish(K, rX, Fd_det, dscale, dnoise, dnstd, da, dist_rn, X, Xd, q, status, hist, hsat,
                   pos0, cap, steps)


@njit(cache=True, parallel=True)
def run_chunk_parallel(K, share, fam, use_obs, use_fuzzy, Pn, P, visc, coul, limit, max_pos,
              max_ang, dt, h, gk, integral, theta, z, c, M_p, r_p, Xd_last, rX, rXd, rXdd,
              Fd_det, dscale, noise_pos, noise_vel, meas_rn, dnoise, dnstd, da, dist_rn, X, Xd, q,
              tau, Fapp, sat, status, detail, hist, hsat, pos0, cap, steps, pay):
    """``run_chunk`` with the scenarios spread over numba's threads (a separate entry point,
    so that a single run never loads the threading layer)."""
    args = (K, share, fam, use_obs, use_fuzzy, Pn, P, visc, coul, limit, max_pos, max_ang, dt,
            h, gk, integral, theta, z, c, M_p, r_p, Xd_last, rX, rXd, rXdd, Fd_det, dscale,
            noise_pos, noise_vel, meas_rn, dnoise, dnstd, da, dist_rn, X, Xd, q, tau, Fapp, sat,
            status, detail, hist, hsat, pos0, cap, pay)
    for b in prange(X.shape[0]):
        steps[b] = _scenario(b, *args)
    return _finish(K, rX, Fd_det, dscale, dnoise, dnstd, da, dist_rn, X, Xd, q, status, hist, hsat,
                   pos0, cap, steps)


@njit(cache=True)
def _finish(K, rX, Fd_det, dscale, dnoise, dnstd, da, dist_rn, X, Xd, q, status, hist, hsat, pos0,
            cap, steps):
    """The steps of the chunk (K unless every scenario stopped); frozen rows of the
    scenarios that stopped before it ends."""
    n = steps[0]  # not a literal 0: numba would compile _frozen_rows for it as well
    for b in range(X.shape[0]):
        n = max(n, K if status[b] == ST_OK else steps[b])
    for b in range(X.shape[0]):
        if steps[b] < n:
            _frozen_rows(b, steps[b], n, rX, Fd_det, dscale, dnoise, dnstd, da, dist_rn, X, Xd, q,
                         hist, hsat, pos0, cap)
    return n
