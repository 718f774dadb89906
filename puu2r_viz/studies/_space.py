"""Search spaces of the tuning: the same shape for every family.

Built from a preset's gains (its centre) by one rule, for every field of the family's gains
dataclass, from the field's meaning (``control.GainMeta``, declared on the field):
- 'log' (every gain but those below): one log-scaled factor, gain = centre * 10^u with u
  over the field's decades (two either side; the per-axis ratios, which carry the mass
  scaling, are kept);
- 'linear': the value over its range, the same on every axis (the terminal exponent g2 in
  [1.05, 1.95], valid range 1 < g2 < 2);
- 'offset': the field = another + d (g1 = g2 + d, d in [0.05, 2]: valid range g1 > g2);
- 'ratio': the field = another x r, r log-scaled (AFTSMCO's theta_max = theta0 x r, r in
  [1, 100]: valid range >= 1);
- a gain that is 0 in the centre (the sign SMC's boundary layer, a removed ks) and flags
  (PID's gravity preload) stay fixed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import CONTROLLERS, Gains, gain_meta, get_preset


@dataclass(frozen=True)
class Param:
    """One search dimension: ``name`` in [low, high] (log-uniform if ``log``) and what it
    sets: kind 'scale' (field = centre * 10^u), 'linear' (field = value, all axes),
    'offset' (field = ``of`` + d) or 'ratio' (field = ``of`` x r)."""

    name: str
    field: str
    kind: str
    low: float
    high: float
    log: bool = False
    centre: float = 0.0
    of: str = ""

    def describe(self) -> str:
        rng = f"[{self.low:g}, {self.high:g}]"
        if self.kind == "scale":
            return f"{self.field}: default x 10^u, u in {rng}"
        if self.kind == "linear":
            return f"{self.field} in {rng} (all axes)"
        if self.kind == "offset":
            return f"{self.field} = {self.of} + d, d in {rng} (all axes)"
        return f"{self.field} = {self.of} x r, r in {rng} (log)"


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
        for p in self.params:  # the absolute ones first: offsets and ratios read them
            v = float(x[p.name])
            old = getattr(c, p.field)
            if p.kind == "scale":
                f = 10.0 ** v
                new[p.field] = tuple(f * a for a in old) if isinstance(old, tuple) else f * old
            elif p.kind == "linear":
                new[p.field] = (v,) * 4 if isinstance(old, tuple) else v
        for p in self.params:
            v = float(x[p.name])
            base = new.get(p.of, getattr(c, p.of)) if p.of else None
            if p.kind == "offset":
                new[p.field] = tuple(b + v for b in base) if isinstance(base, tuple) else base + v
            elif p.kind == "ratio":
                new[p.field] = tuple(b * v for b in base) if isinstance(base, tuple) else base * v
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
        meta = gain_meta(gtype, f.name)
        if isinstance(v, bool) or meta.scale == "fixed":
            continue
        arr = np.atleast_1d(np.asarray(v, dtype=float))
        if meta.scale == "linear":
            params.append(Param(f.name, f.name, "linear", meta.lo, meta.hi,
                                centre=float(np.clip(arr[0], meta.lo, meta.hi))))
        elif meta.scale == "offset":
            gap = float(np.clip(arr[0] - np.atleast_1d(getattr(c, meta.of))[0], meta.lo, meta.hi))
            params.append(Param(f"{f.name}_minus_{meta.of}", f.name, "offset", meta.lo, meta.hi,
                                centre=gap, of=meta.of))
        elif meta.scale == "ratio":
            r = float(np.clip(arr[0] / max(np.atleast_1d(getattr(c, meta.of))[0], 1e-300),
                              meta.lo, meta.hi))
            params.append(Param(f"{f.name}_over_{meta.of}", f.name, "ratio", meta.lo, meta.hi,
                                log=True, centre=r, of=meta.of))
        elif np.all(arr == 0):
            continue
        elif np.any(arr == 0):
            raise ValueError(f"{preset}.{f.name}: some axes are 0, others not: a log scale "
                             "cannot move them together")
        else:
            params.append(Param(f"log10_{f.name}", f.name, "scale", meta.lo, meta.hi))
    if not params:
        raise ValueError(f"{preset}: nothing to tune")
    space = SearchSpace(pr.name, pr.controller, c, tuple(params))
    space.gains(space.x0())  # the centre must be valid
    return space


