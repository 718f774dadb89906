"""Helpers shared by the controllers: nominal model terms, signed powers, shape checks."""

from __future__ import annotations

import numpy as np

from ..model import MechanismParams, dynamics_terms
from ._base import Array, Reference


def nominal_terms(nominal: MechanismParams, X: Array, Xdot: Array) -> tuple[Array, Array, Array]:
    """M^ (B, 4, 4), C^ (B, 4, 4), G^ (B, 4) of the NOMINAL model at the measured state."""
    M, C, G, _ = dynamics_terms(nominal, X, Xdot)
    return M, C, G


def mv(A: Array, x: Array) -> Array:
    """Batched matrix-vector product: (B, n, n) @ (B, n) -> (B, n)."""
    return np.einsum("bij,bj->bi", A, x)


def sig(x: Array, g: Array) -> Array:
    """sig(x)^g = |x|^g sign(x), elementwise; g > 0 so it is continuous and 0 at x = 0."""
    return np.abs(x) ** g * np.sign(x)


def sat(x: Array) -> Array:
    """Saturation: x clipped to [-1, 1]."""
    return np.clip(x, -1.0, 1.0)


def check_inputs(batch: int, X: Array, Xdot: Array, ref: Reference) -> None:
    """Raise ValueError unless X, Xdot and the reference arrays are all (batch, 4)."""
    for name, a in (("X", X), ("Xdot", Xdot), ("ref.X", ref.X), ("ref.Xdot", ref.Xdot),
                    ("ref.Xddot", ref.Xddot)):
        if np.shape(a) != (batch, 4):
            raise ValueError(f"{name}: expected shape ({batch}, 4), got {np.shape(a)}")


def switch(s: Array, width: Array) -> Array:
    """sign(s) where width == 0, else sat(s / width) (boundary layer), elementwise."""
    smooth = width > 0
    return np.where(smooth, sat(s / np.where(smooth, width, 1.0)), np.sign(s))


def switch_tanh(s: Array, width: Array) -> Array:
    """sign(s) where width == 0, else tanh(s / width), elementwise."""
    smooth = width > 0
    return np.where(smooth, np.tanh(s / np.where(smooth, width, 1.0)), np.sign(s))
