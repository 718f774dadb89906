"""What a real controller reads and what a real actuator makes, compiled (issue 19).

The pieces of a hardware-like plant, each a small kernel on one scenario's rows (4,):

- ``quantize_one``: an encoder of resolution ``res`` (m per count) reports the nearest
  count, so the reading is within half a count of the true slider position;
- ``fk_one``: the pose from the slider positions by Newton on IK(X) = q (as
  ``model.forward_kinematics``), warm-started at the last measured pose, the step halved
  while an iterate leaves the workspace; a Newton that does not converge is a status for
  the loop to stop on, never a NaN;
- ``estimator_one``: a velocity from the quantised positions, either a backward
  difference through a first-order low-pass of cutoff f_c, or the critically damped
  alpha-beta filter (Kalata 1984, "The tracking index", IEEE T-AES 20(2); the critically
  damped gains from Brookner 1998, "Tracking and Kalman filtering made easy", ch. 1), in
  joint space; the loop maps the estimate to task space with J at the measured pose;
- ``lag_one``: a current loop of bandwidth w_c as a first-order lag of the force, exact
  for a command held over the step.

The discrete forms, with a = 1 - exp(-2 pi f_c dt) and p = exp(-w_o dt):

    difference:  v_k = v_{k-1} + a ((z_k - z_{k-1}) / dt - v_{k-1})
    alpha-beta:  x- = x + dt v;  r = z - x-;  x = x- + alpha r;  v = v + (beta / dt) r,
                 alpha = 1 - p^2, beta = (1 - p)^2  (both poles at z = p)
    lag:         tau_k+1 = tau_c + (tau_k - tau_c) exp(-w_c h)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model._kernels import kin_lite, solve4_inplace
from ..model._status import ST_FK_FAILED, ST_OK, ST_STROKE, ST_STROKE_LAST

EST_IDEAL, EST_DIFFERENCE, EST_ALPHA_BETA = 0, 1, 2
"""Velocity estimators: the true velocity, the filtered difference, the alpha-beta filter."""
ESTIMATORS = {"ideal": EST_IDEAL, "difference": EST_DIFFERENCE, "alpha_beta": EST_ALPHA_BETA}
"""Estimator names (``PlantConfig.velocity_estimator``) -> kernel codes."""


def estimator_coefficients(kind: int, bandwidth_hz: float, dt: float) -> tuple[float, float]:
    """The kernel's two coefficients of estimator ``kind`` at ``bandwidth_hz`` (its cutoff,
    or the alpha-beta filter's pole frequency) and control period ``dt`` (s)."""
    if kind == EST_DIFFERENCE:
        return 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz * dt), 0.0
    if kind == EST_ALPHA_BETA:
        p = math.exp(-2.0 * math.pi * bandwidth_hz * dt)
        return 1.0 - p * p, (1.0 - p) ** 2
    return 0.0, 0.0


@njit(cache=True)
def quantize_one(q, res, out):
    """Encoder readings (4,) of slider positions q (m): the nearest multiple of res (m per
    count; 0 reads q itself)."""
    for i in range(4):
        out[i] = q[i] if res[i] <= 0.0 else np.round(q[i] / res[i]) * res[i]


@njit(cache=True, inline="always")
def fk_scratch():
    """Work arrays of ``fk_one``: q, J, H (unused), B, A, R points, residual, step, trial."""
    return (np.empty(4), np.empty((4, 4)), np.empty((4, 4, 4)), np.empty((4, 3)),
            np.empty((4, 3)), np.empty((2, 3)), np.empty(4), np.empty(4), np.empty(4))


@njit(cache=True, inline="always")
def _reachable(st):
    return st == ST_OK or ST_STROKE <= st <= ST_STROKE_LAST


@njit(cache=True, inline="always")
def _residual(P, X, q_target, fs):
    """max |IK(X) - q_target| (inf where X is outside the workspace); fs[6] the residual."""
    q, J, H, Bp, Ap, Rp, res = fs[0], fs[1], fs[2], fs[3], fs[4], fs[5], fs[6]
    st, _ = kin_lite(P, X, q, J, H, Bp, Ap, Rp)
    if not _reachable(st):
        return np.inf
    worst = 0.0
    for i in range(4):
        res[i] = q[i] - q_target[i]
        worst = max(worst, abs(res[i]))
    return worst


@njit(cache=True)
def fk_one(P, q_target, X, tol, max_iter, fs):
    """Pose X (4,) with IK(X) = q_target, by Newton from X (in place: warm start at the
    last pose). Returns (status, iterations): ST_OK once max |IK(X) - q| < tol, else
    ST_FK_FAILED with X left at the last iterate that was inside the workspace."""
    J, step, trial = fs[1], fs[7], fs[8]
    worst = _residual(P, X, q_target, fs)
    if not np.isfinite(worst):
        return ST_FK_FAILED, 0
    for it in range(max_iter):
        if worst < tol:
            return ST_OK, it
        if not solve4_inplace(J, fs[6], step):
            return ST_FK_FAILED, it
        lam = 1.0
        for _halve in range(30):
            for k in range(4):
                trial[k] = X[k] - lam * step[k]
            new = _residual(P, trial, q_target, fs)
            if new < worst:
                break
            lam *= 0.5
        if not new < worst:
            _residual(P, X, q_target, fs)  # leave the scratch at X
            return ST_FK_FAILED, it
        for k in range(4):
            X[k] = trial[k]
        worst = new
    return (ST_OK if worst < tol else ST_FK_FAILED), max_iter


@njit(cache=True)
def estimator_one(kind, z, state, c1, c2, dt, v_out):
    """One step of velocity estimator ``kind`` (``EST_*``) on the reading z (4,).

    state (8,): the estimator's memory, (last reading, filtered velocity) for the
    difference, (position, velocity) estimates for the alpha-beta filter; both start as
    (the first reading, 0). c1, c2: ``estimator_coefficients``. v_out (4,): the velocity.
    """
    for i in range(4):
        if kind == EST_DIFFERENCE:
            raw = (z[i] - state[i]) / dt
            state[4 + i] += c1 * (raw - state[4 + i])
            state[i] = z[i]
        else:
            pred = state[i] + dt * state[4 + i]
            r = z[i] - pred
            state[i] = pred + c1 * r
            state[4 + i] += c2 / dt * r
        v_out[i] = state[4 + i]


@njit(cache=True)
def lag_one(tau, tau_cmd, decay):
    """The force (4,) a current loop makes after a step holding ``tau_cmd``, from tau, in
    place; decay = exp(-w_c h) (0: the force follows the command at once)."""
    for i in range(4):
        tau[i] = tau_cmd[i] + (tau[i] - tau_cmd[i]) * decay


MAX_DELAY_STEPS = 20
"""The longest control delay a plant may have (periods)."""

HW_RES, HW_C1, HW_C2, HW_DECAY = 0, 4, 5, 6
"""Columns of the (B, 7) float options: resolutions (4), the estimator's coefficients,
the current loop's decay per RK4 step."""
HWI_ENCODERS, HWI_KIND, HWI_DELAY, HWI_LAG = 0, 1, 2, 3
"""Columns of the (B, 4) int options: encoders on, estimator kind, delay, lag on."""
S_XM, S_EST, S_TAU, S_POS, S_LINE = 0, 4, 12, 16, 17
"""Columns of the (B, N_STATE) state: the last measured pose, the estimator's memory (8),
the force the actuators make, the delay line's position and its entries (4 each)."""
N_STATE = S_LINE + 4 * MAX_DELAY_STEPS


def hardware_options(plants, dt: float, h: float):  # noqa: ANN001, ANN201
    """The loop's (B, 7) float and (B, 4) int options of PlantConfigs ``plants`` at control
    period dt and RK4 step h (s)."""
    hw = np.zeros((len(plants), 7))
    hwi = np.zeros((len(plants), 4), dtype=np.int64)
    for b, p in enumerate(plants):
        kind = ESTIMATORS[p.velocity_estimator]
        hw[b, HW_RES:HW_RES + 4] = p.encoder_resolution
        hw[b, HW_C1:HW_C2 + 1] = estimator_coefficients(kind, p.velocity_bandwidth, dt)
        hw[b, HW_DECAY] = math.exp(-2.0 * math.pi * p.actuator_bandwidth * h) \
            if p.actuator_bandwidth > 0 else 0.0
        hwi[b] = (p.encoders, kind, p.delay_steps, p.actuator_bandwidth > 0)
    return hw, hwi


def hardware_state(P, hw, hwi, X0, q0):  # noqa: ANN001, ANN201
    """The (B, N_STATE) state at rest at X0 (B, 4), sliders q0 (B, 4): the first
    measured pose is the forward kinematics of the first readings (the homing), the
    estimators start at those readings with zero velocity, no force in the line."""
    st = np.zeros((len(hw), N_STATE))
    fs, z = fk_scratch(), np.empty(4)
    for b in range(len(hw)):
        st[b, S_XM:S_XM + 4] = X0[b]
        if hwi[b, HWI_ENCODERS]:
            quantize_one(q0[b], hw[b, HW_RES:HW_RES + 4], z)
            fk_one(P[b], z, st[b, S_XM:S_XM + 4], FK_TOL, FK_ITER, fs)
            st[b, S_EST:S_EST + 4] = z
    return st


FK_TOL, FK_ITER = 1e-12, 20
"""Newton's tolerance (m, on the slider positions) and iteration limit of the measured pose."""


@njit(cache=True)
def measure_one(P, hw, hwi, hs, q, X, Xd, dt, Xm, Xdm, fs, qd):
    """What the controller reads of scenario state X, Xd with sliders q (rows (4,)):
    Xm, Xdm. hw, hwi, hs: the scenario's options and state rows. Returns (status,
    detail): ST_FK_FAILED (detail: the residual, m) when the readings have no pose."""
    if hwi[HWI_ENCODERS] == 0:
        for k in range(4):
            Xm[k] = X[k]
            Xdm[k] = Xd[k]
        return ST_OK, 0.0
    z = fs[7]  # the step buffer is free until fk_one starts
    quantize_one(q, hw[HW_RES:HW_RES + 4], qd)
    for k in range(4):
        Xm[k] = hs[S_XM + k]
    st, _ = fk_one(P, qd, Xm, FK_TOL, FK_ITER, fs)
    if st != ST_OK:
        return st, _residual(P, Xm, qd, fs)
    for k in range(4):
        hs[S_XM + k] = Xm[k]
    if hwi[HWI_KIND] == EST_IDEAL:
        for k in range(4):
            Xdm[k] = Xd[k]
        return ST_OK, 0.0
    estimator_one(hwi[HWI_KIND], qd, hs[S_EST:S_EST + 8], hw[HW_C1], hw[HW_C2], dt, z)
    # qdot = J Xdot, J at Xm (fk_one's last residual left it in fs[1])
    if not solve4_inplace(fs[1], z, Xdm):
        return ST_FK_FAILED, 0.0
    return ST_OK, 0.0


@njit(cache=True)
def actuate_one(hw, hs, tau_cmd, tau):
    """The force (4,) the actuators make over the next RK4 step while the command
    tau_cmd (4,) reaches them: the current loop's lag (``lag_one``) from the force they
    made before (kept in hs). tau is written."""
    for k in range(4):
        tau[k] = hs[S_TAU + k]
    lag_one(tau, tau_cmd, hw[HW_DECAY])
    for k in range(4):
        hs[S_TAU + k] = tau[k]


@njit(cache=True)
def delayed_one(hwi, hs, tau_cmd, out):
    """The command (4,) that reaches the actuators this period: the one given
    ``delay_steps`` periods ago (zero before the first arrives); tau_cmd enters the line."""
    D = hwi[HWI_DELAY]
    if D == 0:
        for k in range(4):
            out[k] = tau_cmd[k]
        return
    pos = int(hs[S_POS])
    base = S_LINE + 4 * pos
    for k in range(4):
        out[k] = hs[base + k]
        hs[base + k] = tau_cmd[k]
    hs[S_POS] = (pos + 1) % D


@njit(cache=True)
def measure_batch(P, hw, hwi, hs, q, X, Xd, dt, Xm, Xdm, status, detail):
    """``measure_one`` over a batch (B, ...) of live scenarios (the Python path's
    measurement); a scenario whose readings have no pose gets ST_FK_FAILED."""
    fs, qd = fk_scratch(), np.empty(4)
    for b in range(X.shape[0]):
        if status[b] != ST_OK:
            for k in range(4):
                Xm[b, k] = X[b, k]
                Xdm[b, k] = Xd[b, k]
            continue
        st, de = measure_one(P[b], hw[b], hwi[b], hs[b], q[b], X[b], Xd[b], dt, Xm[b], Xdm[b],
                             fs, qd)
        if st != ST_OK:
            status[b] = st
            detail[b] = de
