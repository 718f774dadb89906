"""Adaptive fuzzy switching gain: Gaussian memberships on s, normalised, adaptive consequents.

Per axis, N_SETS fuzzy sets with centres a_j spread evenly over [-range, +range] and a
common width sigma = the spacing of the centres:
    mu_j(s) = exp(-((s - a_j) / sigma)^2),   xi_j(s) = mu_j / sum_k mu_k,
    u_f = theta^T xi(s),   thetadot = gamma s xi(s), then projected onto |theta_j| <= theta_max.
The normalised firing strengths are a softmax of -((s - a_j)/sigma)^2, computed stably
(no 0/0 far outside the range, where xi -> the outermost set). With theta_j = theta0 a_j/range,
u_f is odd, smooth and increasing in s (the logits are linear in s up to a common term),
about theta0 s / range near 0 and saturating at +-theta0 beyond the range: a smooth sign.

The arithmetic is in ``_kernels`` (``_firing_one``, ``_output_one``; the adaptation inside
``terminal_step``); the functions here apply it to arrays of any shape.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K
from ._base import Array
from ._kernels import N_SETS as N_SETS


def firing(s: Array, fuzzy_range: Array) -> Array:
    """Normalised firing strengths xi(s) (..., N_SETS) of s (...); each row sums to 1."""
    s = np.asarray(s, dtype=float)
    r = np.broadcast_to(np.asarray(fuzzy_range, dtype=float), s.shape)
    xi = np.empty(s.shape + (N_SETS,))
    K.fuzzy_firing(np.ascontiguousarray(s).reshape(-1), np.ascontiguousarray(r).reshape(-1),
                   xi.reshape(-1, N_SETS))
    return xi


def initial_theta(theta0: Array) -> Array:
    """Consequents theta (..., N_SETS) proportional to the centres: u_f odd in s."""
    return np.asarray(theta0, dtype=float)[..., None] * K.UNIT


def output(theta: Array, xi: Array) -> Array:
    """u_f = theta^T xi (...) for theta, xi (..., N_SETS) (broadcast against each other)."""
    shape = np.broadcast_shapes(np.shape(theta), np.shape(xi))
    flat = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), shape))
            .reshape(-1, N_SETS) for a in (theta, xi)]
    u = np.empty(shape[:-1])
    K.fuzzy_output(flat[0], flat[1], u.reshape(-1))
    return u
