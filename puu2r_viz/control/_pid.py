"""PID in task space: F = Kp e + Ki int(e) + Kd edot, e = X_ref - X."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _defaults as D
from . import _kernels as K
from ._base import Array, Axis, Controller, Gains, LoopSpec, Reference
from ._common import as_inputs, nominal_terms


@dataclass(frozen=True)
class PIDGains(Gains):
    """Per-axis PID gains (x, y, z, alpha)."""

    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("kp", "ki", "kd")

    kp: Axis = D.PID_KP
    """Proportional gain (N/m, N/m, N/m, N m/rad)."""
    ki: Axis = D.PID_KI
    """Integral gain (N/(m s), ..., N m/(rad s))."""
    kd: Axis = D.PID_KD
    """Derivative gain (N s/m, ..., N m s/rad)."""
    preload_gravity: bool = True
    """Start the integral term at the nominal gravity force G^(X0) of the start pose, as a
    robot that was holding its pose before the run would; False starts it at 0."""


class PID(Controller):
    """Task-space PID; no model except the optional gravity preload of the integrator.

    The integral is stored as the force it contributes, ``integral`` = int(Ki e) dt (B, 4),
    so that changing Ki mid-run (``set_gains``) does not make the force jump (bumpless).
    For constant Ki it is exactly Ki int(e). Forward-Euler integration at the control period.
    """

    name: ClassVar[str] = "pid"
    label: ClassVar[str] = "PID"
    gains_type: ClassVar[type[Gains]] = PIDGains
    KERNEL_GAINS: ClassVar[tuple[str, ...]] = ("kp", "ki", "kd")

    def reset(self, X: Array, Xdot: Array) -> None:
        X = np.asarray(X, dtype=float).reshape(self.batch, 4)
        preload = self._g["preload_gravity"][:, None] > 0.5
        G0 = nominal_terms(self.nominal, X, np.zeros_like(X))[2]
        self.integral: Array = np.where(preload, G0, 0.0)
        """Integral term int(Ki e) dt (B, 4) (N, N, N, N m)."""
        self._diag: dict[str, Array] = {}

    def step(self, t: float, X: Array, Xdot: Array, ref: Reference, dt: float) -> Array:
        X, Xdot, rX, rXd, _ = as_inputs(self.batch, X, Xdot, ref)
        out = np.empty((3, self.batch, 4))
        K.pid_step(self._gk, X, Xdot, rX, rXd, dt, self.integral, out)
        F, e, self.integral = out
        self._diag = {"e": e, "integral": self.integral}
        return F

    def diagnostics(self) -> dict[str, Array]:
        return dict(self._diag)

    def loop_spec(self) -> LoopSpec | None:
        self.integral = np.ascontiguousarray(self.integral, dtype=float)
        return self._loop_arrays(K.FAM_PID, PID, integral=self.integral)
