"""Search spaces of the tuning: the same shape for every family.

Built from a preset's gains (its centre) by one rule, for every field of the family's gains
dataclass:
- a gain (per-axis tuple or number) with a non-zero default: one log-scaled factor over two
  decades either side of the default, gain = default * 10^u with u in [-2, 2] (the
  per-axis ratios, which carry the mass scaling, are kept);
- the terminal exponents: g2 in [1.05, 1.95] (valid range 1 < g2 < 2) and g1 = g2 + d with
  d in [0.05, 2] (valid range g1 > g2), the same on every axis;
- AFTSMCO's theta_max as the ratio theta_max / theta0 in [1, 100] (log; valid: >= 1);
- a field whose default is 0 (the sign SMC's boundary layer, a removed ks) and flags
  (PID's gravity preload) stay fixed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import CONTROLLERS, Gains, get_preset

U_RANGE = 2.0
"""Decades either side of the default."""
G2_RANGE = (1.05, 1.95)
G1_GAP_RANGE = (0.05, 2.0)
THETA_RATIO_RANGE = (1.0, 100.0)


@dataclass(frozen=True)
class Param:
    """One search dimension: ``name`` in [low, high] (log-uniform if ``log``) and what it
    sets: kind 'scale' (field = centre * 10^u), 'g2', 'g1_gap' or 'theta_ratio'."""

    name: str
    field: str
    kind: str
    low: float
    high: float
    log: bool = False
    centre: float = 0.0

    def describe(self) -> str:
        if self.kind == "scale":
            return f"{self.field}: default x 10^u, u in [{self.low:g}, {self.high:g}]"
        if self.kind == "g2":
            return f"g2 in [{self.low:g}, {self.high:g}] (all axes)"
        if self.kind == "g1_gap":
            return f"g1 = g2 + d, d in [{self.low:g}, {self.high:g}] (all axes)"
        return f"theta_max = theta0 x r, r in [{self.low:g}, {self.high:g}] (log)"


@dataclass(frozen=True)
class SearchSpace:
    """The space of one preset: its family, its centre gains and the dimensions."""

    preset: str
    controller: str
    centre: Gains
    params: tuple[Param, ...]

    def distributions(self) -> dict[str, Any]:
        import optuna
        return {p.name: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
                for p in self.params}

    def x0(self) -> dict[str, float]:
        """The parameters that give the centre gains."""
        return {p.name: p.centre for p in self.params}

    def gains(self, x: dict[str, float]) -> Gains:
        """The gains at point ``x`` (parameter name -> value)."""
        c = self.centre
        new: dict[str, Any] = {}
        g2 = None
        for p in self.params:
            v = float(x[p.name])
            if p.kind == "scale":
                f = 10.0 ** v
                old = getattr(c, p.field)
                new[p.field] = tuple(f * a for a in old) if isinstance(old, tuple) else f * old
            elif p.kind == "g2":
                g2 = v
                new["g2"] = (v,) * 4
        for p in self.params:
            v = float(x[p.name])
            if p.kind == "g1_gap":
                new["g1"] = ((g2 if g2 is not None else c.g2[0]) + v,) * 4
            elif p.kind == "theta_ratio":
                theta0 = new.get("theta0", c.theta0)
                new["theta_max"] = tuple(v * t for t in theta0)
        return dataclasses.replace(c, **new)

    def describe(self) -> list[str]:
        return [p.describe() for p in self.params]


def search_space(preset: str, centre: Gains | None = None) -> SearchSpace:
    """The search space around preset ``preset`` (or around ``centre``, gains of its family)."""
    pr = get_preset(preset)
    c = centre if centre is not None else pr.gains
    gtype = CONTROLLERS[pr.controller].gains_type
    if not isinstance(c, gtype):
        raise ValueError(f"centre gains of {preset}: expected {gtype.__name__}")
    params: list[Param] = []
    for f in dataclasses.fields(c):
        v = getattr(c, f.name)
        if isinstance(v, bool):
            continue
        arr = np.atleast_1d(np.asarray(v, dtype=float))
        if f.name == "g2":
            params.append(Param("g2", "g2", "g2", *G2_RANGE,
                                centre=float(np.clip(arr[0], *G2_RANGE))))
        elif f.name == "g1":
            gap = float(np.clip(arr[0] - np.asarray(c.g2)[0], *G1_GAP_RANGE))
            params.append(Param("g1_minus_g2", "g1", "g1_gap", *G1_GAP_RANGE, centre=gap))
        elif f.name == "theta_max":
            r = float(np.clip(arr[0] / max(np.asarray(c.theta0)[0], 1e-300),
                              *THETA_RATIO_RANGE))
            params.append(Param("theta_max_over_theta0", "theta_max", "theta_ratio",
                                *THETA_RATIO_RANGE, log=True, centre=r))
        elif np.all(arr == 0):
            continue
        elif np.any(arr == 0):
            raise ValueError(f"{preset}.{f.name}: some axes are 0, others not: a log scale "
                             "cannot move them together")
        else:
            params.append(Param(f"log10_{f.name}", f.name, "scale", -U_RANGE, U_RANGE))
    if not params:
        raise ValueError(f"{preset}: nothing to tune")
    space = SearchSpace(pr.name, pr.controller, c, tuple(params))
    space.gains(space.x0())  # the centre must be valid
    return space


