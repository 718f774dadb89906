"""Computed torque: F = M^ (Xddot_ref + Kd edot + Kp e) + C^ Xdot + G^."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from . import _defaults as D
from ._base import Array, Axis, Controller, Gains, Reference
from ._common import check_inputs, mv, nominal_terms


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

    def reset(self, X: Array, Xdot: Array) -> None:
        self._diag: dict[str, Array] = {}

    def step(self, t: float, X: Array, Xdot: Array, ref: Reference, dt: float) -> Array:
        check_inputs(self.batch, X, Xdot, ref)
        g = self._g
        e = ref.X - X
        edot = ref.Xdot - Xdot
        M, C, G = nominal_terms(self.nominal, X, Xdot)
        F = mv(M, ref.Xddot + g["kd"] * edot + g["kp"] * e) + mv(C, Xdot) + G
        self._diag = {"e": e}
        return F

    def diagnostics(self) -> dict[str, Array]:
        return dict(self._diag)
