"""Classical sliding mode control on the nominal model (the paper's SMC baseline)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _defaults as D
from . import _kernels as K
from ._base import Array, Axis, Controller, Gains, LoopSpec, Reference
from ._common import as_inputs, raise_if_outside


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
    KERNEL_GAINS: ClassVar[tuple[str, ...]] = ("lam", "k", "boundary")

    def reset(self, X: Array, Xdot: Array) -> None:
        self._diag: dict[str, Array] = {}

    def step(self, t: float, X: Array, Xdot: Array, ref: Reference, dt: float) -> Array:
        X, Xdot, rX, rXd, rXdd = as_inputs(self.batch, X, Xdot, ref)
        out = np.empty((4, self.batch, 4))
        raise_if_outside(self.nominal, X,
                         K.smc_step(self.nominal.vector, self._gk, X, Xdot, rX, rXd, rXdd, out))
        F, e, s, u_sw = out
        self._diag = {"e": e, "s": s, "switching": u_sw}
        return F

    def diagnostics(self) -> dict[str, Array]:
        """'e', 's' (m/s, rad/s) and 'switching' = K sign(s) (N, N m)."""
        return dict(self._diag)

    def loop_spec(self) -> LoopSpec | None:
        return self._loop_arrays(K.FAM_SMC, SMC)
