"""The tables the experiments write: CSV at full precision, markdown rounded."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def write_table(rows: Sequence[dict[str, Any]], path_csv: Path, path_md: Path | None,
                columns: Sequence[str]) -> None:
    """Write rows as CSV (full precision) and, optionally, a markdown table (rounded)."""
    with open(path_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r[c], 9) for c in columns])
    if path_md is not None:
        lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        lines += ["| " + " | ".join(_fmt(r[c], 4) for c in columns) + " |" for r in rows]
        notes = [f"- {r['experiment']} {r['controller']}"
                 + (f" ({r['case']})" if "case" in r else "") + f": {r['stopped']}"
                 for r in rows if r.get("stopped")]
        notes += [f"- {r['experiment']} {r['controller']}: {r['infeasible']}"
                  for r in rows if r.get("infeasible")]
        if notes:
            lines += ["", "Runs that stopped early (metrics cover the run until the stop) "
                      "or have no feasible tuning:"]
            lines += notes
        path_md.write_text("\n".join(lines) + "\n")


def _fmt(v: Any, digits: int) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)
