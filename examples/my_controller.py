"""A controller of your own: PD plus gravity compensation on the nominal model, in numpy.

    F = Kp e + Kd edot + G^(X),    e = X_ref - X,

Run it (no change to the package):
    python -m puu2r_viz run --controller examples/my_controller.py:PDGravity --out out/pdg
    python app.py --controller examples/my_controller.py:PDGravity
or name it in a TOML config: [run] controller = "examples/my_controller.py:PDGravity" and
its gains in [gains.pd_gravity].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from puu2r_viz.control import Axis, Controller, Gains, Reference
from puu2r_viz.model import gravity_vector


@dataclass(frozen=True)
class PDGravityGains(Gains):
    """Per-axis gains (x, y, z, alpha); the app makes a slider for each."""

    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("kp", "kd")

    kp: Axis = (9000.0, 9000.0, 9000.0, 50.0)
    """Stiffness (N/m, N/m, N/m, N m/rad)."""
    kd: Axis = (300.0, 300.0, 300.0, 1.5)
    """Damping (N s/m, ..., N m s/rad)."""


class PDGravity(Controller):
    """PD with the nominal gravity force: no integrator, no model of the payload."""

    name: ClassVar[str] = "pd_gravity"
    label: ClassVar[str] = "PD + gravity (example)"
    gains_type: ClassVar[type[Gains]] = PDGravityGains

    def reset(self, X: np.ndarray, Xdot: np.ndarray) -> None:
        self._e = np.zeros((self.batch, 4))

    def step(self, t: float, X: np.ndarray, Xdot: np.ndarray, ref: Reference,
             dt: float) -> np.ndarray:
        g = self._g  # the gains stacked per scenario: field -> (B, 4)
        self._e = ref.X - X
        G = gravity_vector(self.nominal, X)  # (B, 4): the nominal model at the measured pose
        return g["kp"] * self._e + g["kd"] * (ref.Xdot - Xdot) + G

    def diagnostics(self) -> dict[str, np.ndarray]:
        return {"e": self._e}
