"""Tracking metrics of a run: the paper's cost Jc (Table 4), per-axis RMS, max, chattering."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Metrics:
    """Metrics of one scenario (SI cost; mm and mrad for people).

    Attributes:
        cost: Jc = sqrt(mean(ex^2 + ey^2 + ez^2 + ealpha^2)) over the whole run (m, rad mixed).
        cost_after_1s: the same from t = 1 s on (the steady tracking).
        rms_x_mm, rms_y_mm, rms_z_mm, rms_alpha_mrad: per-axis RMS over the whole run.
        max_pos_error_mm: max over time of the position error norm |(ex, ey, ez)|.
        max_pos_error_after_1s_mm: the same from t = 1 s on.
        chattering_N: mean over steps and actuators of |tau(k) - tau(k-1)| (N per step).
    """

    cost: float
    cost_after_1s: float
    rms_x_mm: float
    rms_y_mm: float
    rms_z_mm: float
    rms_alpha_mrad: float
    max_pos_error_mm: float
    max_pos_error_after_1s_mm: float
    chattering_N: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _cost(e: Array) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=-1)))) if len(e) else float("nan")


def metrics(t: Array, error: Array, tau: Array, settle: float = 1.0) -> Metrics:
    """Metrics of one scenario from its time (n,), error (n, 4) and actuator forces (n, 4)."""
    late = t >= settle - 1e-9
    pos = np.linalg.norm(error[:, :3], axis=-1)
    rms = np.sqrt(np.mean(error**2, axis=0))
    chat = float(np.mean(np.abs(np.diff(tau, axis=0)))) if len(tau) > 1 else 0.0
    return Metrics(
        cost=_cost(error), cost_after_1s=_cost(error[late]),
        rms_x_mm=float(rms[0] * 1e3), rms_y_mm=float(rms[1] * 1e3), rms_z_mm=float(rms[2] * 1e3),
        rms_alpha_mrad=float(rms[3] * 1e3),
        max_pos_error_mm=float(pos.max() * 1e3) if len(pos) else float("nan"),
        max_pos_error_after_1s_mm=float(pos[late].max() * 1e3) if late.any() else float("nan"),
        chattering_N=chat)


def result_metrics(result, scenario: int = 0, settle: float = 1.0) -> Metrics:
    """Metrics of one scenario of a RunResult."""
    return metrics(result.t, result["error"][:, scenario], result["tau"][:, scenario], settle)
