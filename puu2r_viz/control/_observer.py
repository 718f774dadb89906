"""Nonlinear disturbance observer (Chen-style) on the nominal task-space model.

    dhat = z + c Xdot,   zdot = -L z + L (C^ Xdot + G^ - F - c Xdot),   L = c M^-1(X),
with the constant matrix c = diag(lambda_o) M^(X_home). Differentiating dhat along the
nominal model M Xddot = F + F_d - C Xdot - G gives d(dhat)/dt = L (F_d - dhat): the
estimate error of a constant F_d decays like exp(-L t), L ~ diag(lambda_o) near home.
A scalar c would make the light alpha axis (~0.02 kg m^2 against ~3.4 kg) ~170 times
faster than x, y, z, far too fast for a 1 ms step; the matrix c gives every axis ~lambda_o.
z is integrated by forward Euler over each control period with the force actually applied.
"""

from __future__ import annotations

import numpy as np

from ._base import Array
from ._common import mv


class DisturbanceObserver:
    """Batched observer state and update; ``M_home`` (B, 4, 4), ``lam`` (B, 4) (1/s)."""

    def __init__(self, M_home: Array, lam: Array, Xdot: Array):
        self.M_home = np.asarray(M_home, dtype=float)
        self.c = np.asarray(lam, dtype=float)[:, :, None] * self.M_home
        self.z: Array = -mv(self.c, Xdot)
        """Observer state z (B, 4) (N, N, N, N m); dhat = 0 at the start."""
        self._pending: tuple[Array, Array, Array, float] | None = None

    def estimate(self, Xdot: Array) -> Array:
        """dhat = z + c Xdot (B, 4)."""
        return self.z + mv(self.c, Xdot)

    def prepare(self, M: Array, CXd_G: Array, dhat: Array, dt: float) -> None:
        """Keep this step's L = c M^-1, C^ Xdot + G^ and dhat for ``update`` (applied F)."""
        L = np.linalg.solve(np.swapaxes(M, -1, -2), np.swapaxes(self.c, -1, -2))
        self._pending = (np.swapaxes(L, -1, -2), CXd_G, dhat, dt)

    @property
    def pending(self) -> bool:
        return self._pending is not None

    def update(self, F: Array) -> None:
        """z += dt L (C^ Xdot + G^ - F - dhat): Euler step of zdot with the applied force F."""
        if self._pending is None:
            return
        L, CXd_G, dhat, dt = self._pending
        self.z = self.z + dt * mv(L, CXd_G - F - dhat)
        self._pending = None

    def set_lambda(self, lam: Array, Xdot: Array) -> None:
        """New gain with dhat at velocity Xdot unchanged: z absorbs the change of c."""
        c_new = np.asarray(lam, dtype=float)[:, :, None] * self.M_home
        self.z = self.z + mv(self.c - c_new, Xdot)
        self.c = c_new
