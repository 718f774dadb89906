"""Computed torque: F = M^ (Xddot_ref + Kd edot + Kp e) + C^ Xdot + G^."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _defaults as D
from . import _kernels as K
from ._base import Array, Axis, Controller, Gains, LoopSpec, Reference
from ._common import as_inputs, raise_if_outside


@dataclass(frozen=True)
class CTCGains(Gains):
    """Per-axis gains of the error dynamics e'' + Kd e' + Kp e = 0 (acceleration level)."""

    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("kp", "kd")

    kp: Axis = D.CTC_KP
    """Stiffness of the error dynamics (1/s^2); wn^2."""
    kd: Axis = D.CTC_KD
    """Damping of the error dynamics (1/s); 2 zeta wn."""


class CTC(Controller):
    """Computed-torque control on the nominal model; stateless.

    On the exact model it linearises the loop to e'' + Kd e' + Kp e = 0 per axis, so its
    gains are accelerations (the nominal M^ does the per-axis inertia scaling).
    """

    name: ClassVar[str] = "ctc"
    label: ClassVar[str] = "Computed torque"
    gains_type: ClassVar[type[Gains]] = CTCGains
    KERNEL_GAINS: ClassVar[tuple[str, ...]] = ("kp", "kd")

    def reset(self, X: Array, Xdot: Array) -> None:
        self._diag: dict[str, Array] = {}

    def step(self, t: float, X: Array, Xdot: Array, ref: Reference, dt: float) -> Array:
        X, Xdot, rX, rXd, rXdd = as_inputs(self.batch, X, Xdot, ref)
        out = np.empty((2, self.batch, 4))
        raise_if_outside(self.nominal, X,
                         K.ctc_step(self.nominal.vector, self._gk, X, Xdot, rX, rXd, rXdd, out))
        F, e = out
        self._diag = {"e": e}
        return F

    def diagnostics(self) -> dict[str, Array]:
        return dict(self._diag)

    def loop_spec(self) -> LoopSpec | None:
        return self._loop_arrays(K.FAM_CTC, CTC)
