"""Nonlinear disturbance observer (Chen-style) on the nominal task-space model.

    dhat = z + c Xdot,   zdot = -L z + L (C^ Xdot + G^ - F - c Xdot),   L = c M^-1(X),
with the constant matrix c = diag(lambda_o) M^(X_home). Differentiating dhat along the
nominal model M Xddot = F + F_d - C Xdot - G gives d(dhat)/dt = L (F_d - dhat): the
estimate error of a constant F_d decays like exp(-L t), L ~ diag(lambda_o) near home.
A scalar c would make the light alpha axis (~0.02 kg m^2 against ~3.4 kg) ~170 times
faster than x, y, z, far too fast for a 1 ms step; the matrix c gives every axis ~lambda_o.
z is integrated by forward Euler over each control period with the force actually applied:
    z += dt L (C^ Xdot + G^ - F - dhat), evaluated as dt c y with M^ y = C^ Xdot + G^ - F - dhat.
The arithmetic is in ``_kernels`` (``observer_*``; AFTSMCO's step estimates and prepares
in-kernel with the same helpers); this class holds the state.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K
from ._base import Array


class DisturbanceObserver:
    """Batched observer state and update; ``M_home`` (B, 4, 4), ``lam`` (B, 4) (1/s)."""

    def __init__(self, M_home: Array, lam: Array, Xdot: Array):
        self.M_home = np.asarray(M_home, dtype=float)
        B = self.M_home.shape[0]
        self.c: Array = np.ascontiguousarray(np.asarray(lam, dtype=float)[:, :, None] * self.M_home)
        """c = diag(lambda_o) M^(X_home) (B, 4, 4) (N s/m, ...)."""
        self.z: Array = np.zeros((B, 4))
        self.z = -self.estimate(Xdot)
        """Observer state z (B, 4) (N, N, N, N m); dhat = 0 at the start."""
        self.M_pending: Array = np.zeros((B, 4, 4))
        """M^ of the last prepared step (B, 4, 4), for ``update``."""
        self.r_pending: Array = np.zeros((B, 4))
        """C^ Xdot + G^ - dhat of the last prepared step (B, 4) (N, N m), for ``update``."""
        self._dt: float | None = None

    def estimate(self, Xdot: Array) -> Array:
        """dhat = z + c Xdot (B, 4)."""
        dhat = np.empty_like(self.z)
        K.observer_estimate(self.z, self.c, np.ascontiguousarray(Xdot, dtype=float), dhat)
        return dhat

    def prepare(self, M: Array, CXd_G: Array, dhat: Array, dt: float) -> None:
        """Keep this step's M^, C^ Xdot + G^ and dhat for ``update`` (with the applied F)."""
        K.observer_prepare(*(np.ascontiguousarray(a, dtype=float) for a in (M, CXd_G, dhat)),
                           self.M_pending, self.r_pending)
        self.mark_prepared(dt)

    def mark_prepared(self, dt: float) -> None:
        """``M_pending``, ``r_pending`` were filled (in-kernel) for a step of dt (s)."""
        self._dt = dt

    @property
    def pending(self) -> bool:
        return self._dt is not None

    def update(self, F: Array) -> None:
        """z += dt L (C^ Xdot + G^ - F - dhat): Euler step of zdot with the applied force F."""
        if self._dt is None:
            return
        K.observer_update(self.z, self.c, self.M_pending, self.r_pending,
                          np.ascontiguousarray(F, dtype=float), self._dt)
        self._dt = None

    def set_lambda(self, lam: Array, Xdot: Array) -> None:
        """New gain with dhat at velocity Xdot unchanged: z absorbs the change of c."""
        dhat = self.estimate(Xdot)
        self.c = np.ascontiguousarray(np.asarray(lam, dtype=float)[:, :, None] * self.M_home)
        self.z = np.zeros_like(dhat)
        self.z = dhat - self.estimate(Xdot)
