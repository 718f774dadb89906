"""Shared by the cycle tests: a plan's forces recomputed by the model's inverse dynamics."""

from __future__ import annotations

import dataclasses

import numpy as np

from puu2r_viz.model import MechanismParams, inverse_dynamics, joint_velocity


def sampled_forces(plan, dt: float = 1e-3,  # noqa: ANN001
                   params: MechanismParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(tau, qdot) (n, 4) along one cycle of ``plan`` sampled at dt, by the model's inverse
    dynamics of ``params`` (default the nominal mechanism) at the mass carried at each
    sample (no friction)."""
    P = params or MechanismParams()
    t = np.arange(0.0, plan.cycle_time, dt)
    X, Xd, Xdd = plan.sample(t)
    m = plan.carried(t)
    tau = np.empty_like(X)
    for mass in np.unique(m):
        k = m == mass
        tau[k] = inverse_dynamics(dataclasses.replace(P, payload=float(mass)), X[k], Xd[k], Xdd[k])
    return tau, joint_velocity(P, X, Xd)
