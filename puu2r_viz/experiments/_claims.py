"""How a claim "A beats B" is judged (MECHANISM.md "Fair comparison"): against the best
surviving variant of each other family, on rows keyed by their name."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def survivors(by: dict[str, dict[str, Any]], names: Sequence[str], col: str) -> list[str]:
    """The rows of ``names`` that ran to the end with a ``col`` (not stopped, not marked
    infeasible, not NaN)."""
    return [k for k in names if k in by and not by[k].get("stopped")
            and not by[k].get("infeasible") and not math.isnan(by[k][col])]


def against_families(by: dict[str, dict[str, Any]], subject: str,
                     families: dict[str, Sequence[str]], col: str) -> tuple[bool, list[str]]:
    """Whether row ``subject`` of ``by`` (row name -> row) has a lower ``col`` than the best
    surviving variant of every family it is not in, and per family the rival it met."""
    holds, rivals = not by[subject].get("stopped"), []
    for fam, names in families.items():
        if subject in names:
            continue
        alive = survivors(by, names, col)
        if not alive:
            rivals.append(f"{fam}: every variant stopped")
            continue
        best = min(alive, key=lambda k: by[k][col])
        rivals.append(f"{fam}: {best} {by[best][col]:.4g}")
        holds = holds and by[subject][col] < by[best][col]
    return holds, rivals
