"""External disturbances on the platform: F_d = (Fx, Fy, Fz in N, Mz in N m).

A ``DisturbanceConfig`` (frozen) says what acts; a ``Disturbance`` (state: the noise
filter, queued impulses, a seeded generator) evaluates it over a batch of scenarios.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..validated import Axis, Validated

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DisturbanceConfig(Validated):
    """What disturbs the platform; per-axis values are (x, y, z, alpha).

    Attributes:
        amplitude: sinusoid amplitudes (N, N, N, N m).
        frequency: sinusoid frequencies (Hz).
        phase: sinusoid phases (rad): F = amplitude sin(2 pi f t + phase).
        step: a constant force switched on at ``step_time`` (N, N m).
        step_time: when the step starts (s).
        noise_std: std of band-limited noise (N, N m), first-order low-pass white noise.
        noise_cutoff: the noise filter's cut-off (Hz).
    """

    amplitude: Axis = (0.0, 0.0, 0.0, 0.0)
    frequency: Axis = (1.0, 1.0, 1.0, 1.0)
    phase: Axis = (0.0, 0.0, 0.0, 0.0)
    step: Axis = (0.0, 0.0, 0.0, 0.0)
    step_time: float = 0.0
    noise_std: Axis = (0.0, 0.0, 0.0, 0.0)
    noise_cutoff: float = 20.0

    NONNEGATIVE = ("amplitude", "frequency", "noise_std", "step_time")
    POSITIVE = ("noise_cutoff",)

    def scaled(self, factor: float) -> DisturbanceConfig:
        """The same disturbance with amplitudes, step and noise scaled by ``factor``."""
        f = float(factor)
        return replace(self, amplitude=tuple(f * a for a in self.amplitude),
                       step=tuple(f * a for a in self.step),
                       noise_std=tuple(f * a for a in self.noise_std))


def paper_disturbance() -> DisturbanceConfig:
    """MECHANISM.md's F_d = (5 sin 2 pi t, 5 cos 2 pi t, 5 sin 2 pi t N, 0.2 sin 2 pi t N m)."""
    return DisturbanceConfig(amplitude=(5.0, 5.0, 5.0, 0.2), frequency=(1.0, 1.0, 1.0, 1.0),
                             phase=(0.0, math.pi / 2, 0.0, 0.0))


class Disturbance:
    """Evaluates a DisturbanceConfig for B scenarios; seeded, reproducible.

    Noise is held constant over a control period (call ``advance`` once per period).
    """

    def __init__(self, config: DisturbanceConfig | None = None, batch: int = 1, seed: int = 0,
                 dt: float = 1e-3):
        self.batch = batch
        self.dt = dt
        self.seed = seed
        self.config = config or DisturbanceConfig()
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: noise state zero, impulses cleared, generator reseeded."""
        self._rng = np.random.default_rng(self.seed)
        self._noise = np.zeros((self.batch, 4))
        self._impulses: list[tuple[float, float, Array]] = []
        self._set_arrays()

    def set_config(self, config: DisturbanceConfig) -> None:
        """Replace the configuration whole (the noise state is kept)."""
        self.config = config
        self._set_arrays()

    def _set_arrays(self) -> None:
        c = self.config
        self._amp = np.asarray(c.amplitude)
        self._w = 2 * np.pi * np.asarray(c.frequency)
        self._ph = np.asarray(c.phase)
        self._step = np.asarray(c.step)
        self._nstd = np.asarray(c.noise_std)
        self._noisy = bool(np.any(self._nstd > 0))
        # exact discretisation of a first-order low-pass driven by white noise, unit variance
        self._a = math.exp(-2 * math.pi * c.noise_cutoff * self.dt)

    @property
    def noisy(self) -> bool:
        """True when band-limited noise is on (its value depends on ``advance`` calls)."""
        return self._noisy

    def add_impulse(self, t0: float, impulse: Array, width: float = 0.02) -> None:
        """Queue a rectangular pulse carrying ``impulse`` (4,) (N s, N m s) from t0 for width s."""
        imp = np.asarray(impulse, dtype=float)
        if (imp.shape != (4,) or not np.all(np.isfinite(imp)) or not width > 0
                or not np.all(np.isfinite(imp / width))):
            raise ValueError("impulse: expected 4 finite numbers and a positive width "
                             "(with a finite force impulse / width)")
        self._impulses.append((float(t0), float(t0) + width, imp / width))

    def advance(self) -> None:
        """Step the noise filter one control period."""
        if self._noisy:
            a = self._a
            self._noise = a * self._noise + math.sqrt(1 - a * a) * self._rng.standard_normal(
                (self.batch, 4))

    def value(self, t: float) -> Array:
        """F_d (B, 4) at time t (s)."""
        return np.broadcast_to(self.values(np.array([t]))[0], (self.batch, 4))

    def values(self, times: Array) -> Array:
        """F_d at several times (s) within the current control period: (len(times), B, 4),
        or (len(times), 1, 4) when every scenario feels the same force (no noise)."""
        tt = np.asarray(times, dtype=float)[:, None]
        f = self._amp * np.sin(self._w * tt + self._ph)
        if self._step.any():
            f = f + self._step * (tt >= self.config.step_time)
        if self._impulses:
            for t0, t1, level in self._impulses:
                f = f + level * ((tt >= t0) & (tt < t1))
            if tt[0, 0] > self._impulses[0][1] + 1.0:
                self._impulses = [i for i in self._impulses if i[1] > tt[0, 0]]
        if self._noisy:
            return f[:, None, :] + self._noise * self._nstd
        return f[:, None, :]
