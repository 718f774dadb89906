"""Test double for the 3-D view: ``MechanismPoints`` from the closed-form IK of MECHANISM.md.

Only for tests of the view (and until the model exports ``MechanismPoints``): the package's
kinematics live in ``puu2r_viz.model``; this stays a small, independent reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

try:
    from puu2r_viz.model import MechanismPoints  # type: ignore[attr-defined]
except ImportError:  # the model package does not export it yet

    @dataclass(frozen=True)
    class MechanismPoints:  # type: ignore[no-redef]
        """Stand-in with the fields of ``puu2r_viz.model.MechanismPoints`` (base frame, m)."""

        p: NDArray[np.float64]
        alpha: float
        R: NDArray[np.float64]
        B: NDArray[np.float64]
        A: NDArray[np.float64]
        q: NDArray[np.float64]
        n: NDArray[np.float64]
        a: NDArray[np.float64]
        b: NDArray[np.float64]


@dataclass(frozen=True)
class Geometry:
    W: float = 0.25
    L: float = 0.50
    e: float = 0.08
    r: float = 0.06
    s: float = 0.05


HOME = np.array([0.0, 0.0, -0.30, 0.0])
Q_HOME = np.array([-0.4416, 0.4820, 0.4416, -0.4820])

_U = np.array([[1.0, 0, 0], [0, 1.0, 0], [1.0, 0, 0], [0, 1.0, 0]])
_C = np.array([[0, 1.0, 0], [1.0, 0, 0], [0, -1.0, 0], [-1.0, 0, 0]])
_FIRST = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 1.0, 0], [1.0, 0, 0]])
_SIGMA = np.array([-1.0, 1.0, 1.0, -1.0])


def points_at(X: NDArray[np.float64], g: Geometry = Geometry()) -> MechanismPoints:
    """Joint points at pose X = (x, y, z, alpha) by the closed-form IK (sigma = -,+,+,-)."""
    p, alpha = np.asarray(X[:3], float), float(X[3])
    ey = np.array([-np.sin(alpha), np.cos(alpha), 0.0]) * g.e
    R = np.stack([p + ey, p - ey])
    off = np.array([[-g.r, g.s, 0], [g.r, g.s, 0], [g.r, -g.s, 0], [-g.r, -g.s, 0]])
    B = R[[0, 0, 1, 1]] + off
    c = _C * g.W
    d = B - c
    du = np.sum(d * _U, axis=1)
    disc = du**2 - np.sum(d * d, axis=1) + g.L**2
    if np.any(disc < 0):
        raise ValueError(f"pose {X} outside the workspace (discriminants {disc})")
    q = du + _SIGMA * np.sqrt(disc)
    A = c + q[:, None] * _U
    n = (B - A) / g.L
    b = np.cross(_FIRST, n)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    return MechanismPoints(p=p, alpha=alpha, R=R, B=B, A=A, q=q, n=n, a=_FIRST.copy(), b=b)
