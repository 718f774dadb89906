"""PNG figures like the paper's Figures 4-8 (XY path, x and y errors, actuator forces),
drawn by ``puu2r_viz.plots``; an XZ/YZ path beside them when the reference moves in z."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .. import plots
from ..sim import RunResult


def write_figures(out: Path, results: dict[tuple[str, str, str], RunResult],
                  names: Sequence[str]) -> list[Path]:
    """fig_<experiment>_{xy,errors,forces}.png (and _xz_yz.png when the reference moves in
    z) for the paper setting; returns the paths."""
    paths = []
    for exp in sorted({k[0] for k in results}):
        sel = {n: results[(exp, "paper", n)] for n in names if (exp, "paper", n) in results}
        if not sel:
            continue
        paths.append(plots.save(plots.path_figure(sel, ("xy",), f"{exp}: XY path"),
                                out / f"fig_{exp}_xy.png"))
        side = plots.side_planes(sel)
        if side:
            paths.append(plots.save(plots.path_figure(sel, side, f"{exp}: XZ and YZ paths"),
                                    out / f"fig_{exp}_xz_yz.png"))
        paths.append(plots.save(plots.errors_figure(sel, (0, 1), f"{exp}: tracking errors"),
                                out / f"fig_{exp}_errors.png"))
        paths.append(plots.save(plots.forces_figure(sel, f"{exp}: actuator forces"),
                                out / f"fig_{exp}_forces.png"))
    return paths
