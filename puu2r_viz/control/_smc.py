"""Classical sliding mode control on the nominal model (the paper's SMC baseline)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from . import _defaults as D
from ._base import Array, Axis, Controller, Gains, Reference
from ._common import check_inputs, mv, nominal_terms, switch


@dataclass(frozen=True)
class SMCGains(Gains):
    """Per-axis SMC gains."""

    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("lam", "k", "boundary")

    lam: Axis = D.SMC_LAM
    """Surface slope Lambda in s = edot + Lambda e (1/s)."""
    k: Axis = D.SMC_K
    """Switching gain K (N, N, N, N m)."""
    boundary: Axis = 0.0
    """0: the classical discontinuous sign(s) (chatters, on purpose); > 0: sat(s / boundary),
    a boundary layer of that width (m/s, rad/s), the ablation."""


class SMC(Controller):
    """Classical SMC, s = edot + Lambda e:
    F = M^(Xddot_ref + Lambda edot) + C^(Xdot_ref + Lambda e) + G^ + K sign(s).

    C^ is evaluated at the measured state. On the exact model, with the reference velocity
    Xdot_r = Xdot_ref + Lambda e, this gives M sdot + C s = -K sign(s): s reaches 0 in
    finite time and then e decays as exp(-Lambda t). Stateless.
    """

    name: ClassVar[str] = "smc"
    label: ClassVar[str] = "SMC"
    gains_type: ClassVar[type[Gains]] = SMCGains

    def reset(self, X: Array, Xdot: Array) -> None:
        self._diag: dict[str, Array] = {}

    def step(self, t: float, X: Array, Xdot: Array, ref: Reference, dt: float) -> Array:
        check_inputs(self.batch, X, Xdot, ref)
        g = self._g
        e = ref.X - X
        edot = ref.Xdot - Xdot
        s = edot + g["lam"] * e
        M, C, G = nominal_terms(self.nominal, X, Xdot)
        u_sw = g["k"] * switch(s, g["boundary"])
        F = mv(M, ref.Xddot + g["lam"] * edot) + mv(C, ref.Xdot + g["lam"] * e) + G + u_sw
        self._diag = {"e": e, "s": s, "switching": u_sw}
        return F

    def diagnostics(self) -> dict[str, Array]:
        """'e', 's' (m/s, rad/s) and 'switching' = K sign(s) (N, N m)."""
        return dict(self._diag)
