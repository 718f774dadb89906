"""Helpers for the controller tests: a small independent closed loop and the references.

The plant is integrated here with a fixed-step RK4 on pv.forward_dynamics (zero-order hold
of the control force over each period), not with the project's simulator.
"""

from __future__ import annotations

import numpy as np

import puu2r_viz as pv
from puu2r_viz.control import Controller, Reference


def circle_reference(t: float, batch: int = 1, w: float = np.pi, R: float = 0.05,
                     h: float = 0.01, A: float = 0.2, z0: float = -0.30) -> Reference:
    """Experiment 1's circle (MECHANISM.md) at time t, repeated over the batch."""
    s, c = np.sin(w * t), np.cos(w * t)
    X = np.array([R * s, R * c, z0 + h * s, A * s])
    Xd = w * np.array([R * c, -R * s, h * c, A * c])
    Xdd = -w**2 * np.array([R * s, R * c, h * s, A * s])
    return Reference(*(np.tile(a, (batch, 1)) for a in (X, Xd, Xdd)))


def hold_reference(X: np.ndarray) -> Reference:
    """Constant set point X (B, 4)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    return Reference(X, np.zeros_like(X), np.zeros_like(X))


def rk4_step(params: pv.MechanismParams, X, Xd, tau, F_d, dt):
    """One RK4 step of the true plant with actuator forces tau held over dt."""
    def f(x, v):
        return v, pv.forward_dynamics(params, x, v, tau, F_d)
    k1x, k1v = f(X, Xd)
    k2x, k2v = f(X + 0.5 * dt * k1x, Xd + 0.5 * dt * k1v)
    k3x, k3v = f(X + 0.5 * dt * k2x, Xd + 0.5 * dt * k2v)
    k4x, k4v = f(X + dt * k3x, Xd + dt * k3v)
    return (X + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x),
            Xd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def closed_loop(ctrl: Controller, plant: pv.MechanismParams, reference, X0, T: float,
                dt: float = 1e-3, F_d=None, saturate: bool = True, Xdot0=None):
    """Run ctrl on the plant from X0 (at rest, or Xdot0) for T s; returns t (N,), X (N, B, 4),
    e, F (applied), diagnostics (list of dicts).

    ``reference(t)`` returns a Reference (B, 4); F_d(t) a (B, 4) disturbance or None.
    Each period: F = step(...), tau = J^-T F, saturated at the force limit, the applied
    F = J^T tau reported back with applied(), then the plant integrated by RK4.
    """
    X = np.array(X0, dtype=float)
    B = X.shape[0]
    Xd = np.zeros_like(X) if Xdot0 is None else np.array(Xdot0, dtype=float)
    ctrl.reset(X, Xd)
    n = int(round(T / dt))
    ts, Xs, es, Fs, diags = [], [], [], [], []
    for k in range(n):
        t = k * dt
        ref = reference(t)
        F = ctrl.step(t, X, Xd, ref, dt)
        tau = pv.actuator_forces(plant, X, F)
        if saturate:
            tau = np.clip(tau, -plant.force_limit, plant.force_limit)
        F_app = pv.task_force(plant, X, tau)
        ctrl.applied(F_app)
        ts.append(t)
        Xs.append(X.copy())
        es.append(ref.X - X)
        Fs.append(F_app)
        diags.append(ctrl.diagnostics())
        Fd = np.zeros((B, 4)) if F_d is None else F_d(t)
        X, Xd = rk4_step(plant, X, Xd, tau, Fd, dt)
    return np.array(ts), np.array(Xs), np.array(es), np.array(Fs), diags
