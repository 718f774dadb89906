"""Tracking metrics of a run, one definition of each figure (MECHANISM.md "Cost").

Two ways to the same numbers: ``metrics`` over a whole history at once (tables, ``run``,
``reproduce``) and ``RunningMetrics``, an accumulator fed chunk by chunk (the app, whose
history is a ring buffer shorter than the run). Both go through ``_figures``, so the app
and the exported tables agree for the same run.

Figures (error e = X - X_d per step, (n, 4) in m, m, m, rad; forces tau (n, 4) in N):

- ``cost`` Jc = sqrt(mean_k(ex^2 + ey^2 + ez^2 + ealpha^2)) over the whole run (SI, m and
  rad mixed: 1 mrad counts as 1 mm); ``cost_after_1s``: the same over t >= 1 s.
- ``rms_x_mm`` ... ``rms_alpha_mrad``: per-axis RMS (mm, mm, mm, mrad).
- ``max_x_mm`` ... ``max_alpha_mrad``: per-axis max |e| (mm, mm, mm, mrad).
- ``max_pos_error_mm``: max over time of the position-error norm |(ex, ey, ez)| (mm);
  ``max_pos_error_after_1s_mm``: the same over t >= 1 s.
- ``chattering_N``: chattering index, mean over steps and actuators of |tau(k) - tau(k-1)|
  (N per step).

A figure over no samples is NaN (chattering over fewer than two steps is 0).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

SETTLE_TIME = 1.0
"""Start of the steady part of a run (s): the "after 1 s" figures cover t >= this."""
_T_EPS = 1e-9  # recorded times are k dt in floating point: 1.0 may read 0.9999999999999


@dataclass(frozen=True)
class Metrics:
    """Metrics of one scenario (SI cost; mm and mrad for people); see the module doc."""

    cost: float
    cost_after_1s: float
    rms_x_mm: float
    rms_y_mm: float
    rms_z_mm: float
    rms_alpha_mrad: float
    max_pos_error_mm: float
    max_pos_error_after_1s_mm: float
    chattering_N: float
    max_x_mm: float = math.nan
    max_y_mm: float = math.nan
    max_z_mm: float = math.nan
    max_alpha_mrad: float = math.nan

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class _Sums:
    """Sufficient statistics of a history: what both paths reduce the samples to."""

    n: int
    sum_sq: Array  # (4,) per-axis sum of e^2
    n_after: int
    sum_sq_after: float  # sum over t >= settle of |e|^2
    max_abs: Array  # (4,) per-axis max |e|
    max_pos: float
    max_pos_after: float
    n_chatter: int  # number of actuator-step differences (steps - 1) * 4
    chatter_sum: float


def _figures(s: _Sums) -> Metrics:
    nan = math.nan
    rms = np.sqrt(s.sum_sq / s.n) if s.n else np.full(4, nan)
    mx = s.max_abs if s.n else np.full(4, nan)
    return Metrics(
        cost=math.sqrt(float(s.sum_sq.sum()) / s.n) if s.n else nan,
        cost_after_1s=math.sqrt(s.sum_sq_after / s.n_after) if s.n_after else nan,
        rms_x_mm=float(rms[0] * 1e3), rms_y_mm=float(rms[1] * 1e3),
        rms_z_mm=float(rms[2] * 1e3), rms_alpha_mrad=float(rms[3] * 1e3),
        max_pos_error_mm=s.max_pos * 1e3 if s.n else nan,
        max_pos_error_after_1s_mm=s.max_pos_after * 1e3 if s.n_after else nan,
        chattering_N=s.chatter_sum / s.n_chatter if s.n_chatter else 0.0,
        max_x_mm=float(mx[0] * 1e3), max_y_mm=float(mx[1] * 1e3),
        max_z_mm=float(mx[2] * 1e3), max_alpha_mrad=float(mx[3] * 1e3))


def _chunk(t: Array, error: Array, tau: Array, settle: float,
           last_tau: Array | None = None) -> _Sums:
    """The sums of one chunk; ``last_tau`` (4,): the force of the step before it."""
    late = t >= settle - _T_EPS
    sq = error**2
    pos = np.sqrt(np.sum(sq[:, :3], axis=1))
    taus = tau if last_tau is None else np.concatenate([last_tau[None], tau])
    d = np.abs(np.diff(taus, axis=0))
    n = len(t)
    return _Sums(
        n=n, sum_sq=sq.sum(axis=0) if n else np.zeros(4), n_after=int(late.sum()),
        sum_sq_after=float(sq[late].sum()),
        max_abs=np.abs(error).max(axis=0) if n else np.zeros(4),
        max_pos=float(pos.max()) if n else 0.0,
        max_pos_after=float(pos[late].max()) if late.any() else 0.0,
        n_chatter=d.size, chatter_sum=float(d.sum()))


def metrics(t: Array, error: Array, tau: Array, settle: float = SETTLE_TIME) -> Metrics:
    """Metrics of one scenario from its times t (n,) (s), error (n, 4) (m, rad) and
    actuator forces tau (n, 4) (N)."""
    return _figures(_chunk(np.asarray(t), np.asarray(error), np.asarray(tau), settle))


def result_metrics(result: Any, scenario: int = 0, settle: float = SETTLE_TIME) -> Metrics:
    """Metrics of one scenario of a ``sim.RunResult``."""
    return metrics(result.t, result["error"][:, scenario], result["tau"][:, scenario], settle)


@dataclass
class RunningMetrics:
    """The same figures as ``metrics``, accumulated chunk by chunk since a reset (not
    limited by a ring buffer): ``update`` with consecutive chunks, read ``result()``."""

    settle_time: float = SETTLE_TIME
    sums: _Sums = field(default_factory=lambda: _chunk(
        np.zeros(0), np.zeros((0, 4)), np.zeros((0, 4)), SETTLE_TIME))
    last_tau: Array | None = None

    @property
    def n(self) -> int:
        """Steps added so far."""
        return self.sums.n

    def update(self, t: Array, error: Array, tau: Array) -> None:
        """Add steps at times t (n,) (s) with errors (n, 4) (m, rad) and forces (n, 4) (N)."""
        if len(t) == 0:
            return
        c, s = _chunk(t, error, tau, self.settle_time, self.last_tau), self.sums
        self.sums = _Sums(
            n=s.n + c.n, sum_sq=s.sum_sq + c.sum_sq, n_after=s.n_after + c.n_after,
            sum_sq_after=s.sum_sq_after + c.sum_sq_after,
            max_abs=np.maximum(s.max_abs, c.max_abs), max_pos=max(s.max_pos, c.max_pos),
            max_pos_after=max(s.max_pos_after, c.max_pos_after),
            n_chatter=s.n_chatter + c.n_chatter, chatter_sum=s.chatter_sum + c.chatter_sum)
        self.last_tau = np.array(tau[-1], dtype=float)

    def result(self) -> Metrics:
        return _figures(self.sums)

    def figures(self) -> dict[str, Any]:
        """JSON-ready figures for the app (None where a figure has no samples yet): jc,
        jc_after_1s (SI), max_error_mm (per-axis max: x, y, z mm; alpha mrad),
        max_pos_error_mm, chattering (N per step), steps."""
        m = self.result()

        def num(v: float) -> float | None:
            return None if math.isnan(v) else float(v)

        return {
            "jc": num(m.cost), "jc_after_1s": num(m.cost_after_1s),
            "max_error_mm": [num(v) for v in (m.max_x_mm, m.max_y_mm, m.max_z_mm,
                                              m.max_alpha_mrad)],
            "max_pos_error_mm": num(m.max_pos_error_mm),
            "chattering": m.chattering_N, "steps": self.n,
        }


__all__ = ["SETTLE_TIME", "Metrics", "RunningMetrics", "metrics", "result_metrics"]
