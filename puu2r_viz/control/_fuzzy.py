"""Adaptive fuzzy switching gain: Gaussian memberships on s, normalised, adaptive consequents.

Per axis, N_SETS fuzzy sets with centres a_j spread evenly over [-range, +range] and a
common width sigma = the spacing of the centres:
    mu_j(s) = exp(-((s - a_j) / sigma)^2),   xi_j(s) = mu_j / sum_k mu_k,
    u_f = theta^T xi(s),   thetadot = gamma s xi(s), then projected onto |theta_j| <= theta_max.
The normalised firing strengths are a softmax of -((s - a_j)/sigma)^2, computed stably
(no 0/0 far outside the range, where xi -> the outermost set). With theta_j = theta0 a_j/range,
u_f is odd, smooth and increasing in s (the logits are linear in s up to a common term),
about theta0 s / range near 0 and saturating at +-theta0 beyond the range: a smooth sign.
"""

from __future__ import annotations

import numpy as np

from ._base import Array

N_SETS = 7
"""Fuzzy sets per axis."""

_UNIT = np.linspace(-1.0, 1.0, N_SETS)


def centres(fuzzy_range: Array) -> tuple[Array, Array]:
    """Centres a (..., N_SETS) over [-range, range] and the width sigma (..., 1)."""
    r = np.asarray(fuzzy_range, dtype=float)[..., None]
    return r * _UNIT, r * (_UNIT[1] - _UNIT[0])


def firing(s: Array, fuzzy_range: Array) -> Array:
    """Normalised firing strengths xi(s) (..., N_SETS); each row sums to 1."""
    a, sigma = centres(fuzzy_range)
    logits = -(((np.asarray(s, dtype=float)[..., None] - a) / sigma) ** 2)
    logits -= logits.max(axis=-1, keepdims=True)
    w = np.exp(logits)
    return w / w.sum(axis=-1, keepdims=True)


def initial_theta(theta0: Array) -> Array:
    """Consequents theta (..., N_SETS) proportional to the centres: u_f odd in s."""
    return np.asarray(theta0, dtype=float)[..., None] * _UNIT


def output(theta: Array, xi: Array) -> Array:
    """u_f = theta^T xi (...)."""
    return np.einsum("...j,...j->...", theta, xi)


def adapt(theta: Array, s: Array, xi: Array, gamma: Array, theta_max: Array, dt: float) -> Array:
    """One Euler step of thetadot = gamma s xi(s), projected onto |theta_j| <= theta_max."""
    bound = np.asarray(theta_max, dtype=float)[..., None]
    step = (np.asarray(gamma, dtype=float) * np.asarray(s, dtype=float))[..., None] * xi * dt
    return np.clip(theta + step, -bound, bound)
