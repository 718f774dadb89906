"""PNG figures like the paper's Figures 4-8: XY path, x and y errors, actuator forces."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..colors import controller_color, hex_color  # noqa: E402
from ..sim import RunResult  # noqa: E402


def plot_xy(ax, results: dict[str, RunResult]) -> None:
    """XY path of the platform centre against the reference (mm)."""
    first = next(iter(results.values()))
    ref = first["ref"][:, 0]
    ax.plot(ref[:, 0] * 1e3, ref[:, 1] * 1e3, "k--", lw=1.2, label="reference")
    for name, r in results.items():
        X = r["X"][:, 0]
        ax.plot(X[:, 0] * 1e3, X[:, 1] * 1e3, lw=0.9, color=hex_color(controller_color(name)),
                label=name)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)


def plot_errors(axes, results: dict[str, RunResult]) -> None:
    """x and y tracking errors against time (mm) on two axes."""
    for name, r in results.items():
        e = r["error"][:, 0]
        for k, ax in enumerate(axes):
            ax.plot(r.t, e[:, k] * 1e3, lw=0.8, color=hex_color(controller_color(name)), label=name)
    for k, ax in enumerate(axes):
        ax.set_ylabel(f"e_{'xy'[k]} (mm)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=8, ncol=3)


def plot_forces(axes, results: dict[str, RunResult]) -> None:
    """The four actuator forces against time (N), one axis each."""
    for name, r in results.items():
        tau = r["tau"][:, 0]
        for i, ax in enumerate(axes):
            ax.plot(r.t, tau[:, i], lw=0.6, color=hex_color(controller_color(name)), label=name)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"tau_{i + 1} (N)")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=8, ncol=3)


def write_figures(out: Path, results: dict[tuple[str, str, str], RunResult],
                  names: Sequence[str]) -> list[Path]:
    """fig_<experiment>_{xy,errors,forces}.png for the paper setting; returns the paths."""
    paths = []
    for exp in sorted({k[0] for k in results}):
        sel = {n: results[(exp, "paper", n)] for n in names if (exp, "paper", n) in results}
        if not sel:
            continue
        fig, ax = plt.subplots(figsize=(5.5, 5))
        plot_xy(ax, sel)
        ax.set_title(f"{exp}: XY path")
        paths.append(_save(fig, out / f"fig_{exp}_xy.png"))
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        plot_errors(axes, sel)
        axes[0].set_title(f"{exp}: tracking errors")
        paths.append(_save(fig, out / f"fig_{exp}_errors.png"))
        fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
        plot_forces(axes, sel)
        axes[0].set_title(f"{exp}: actuator forces")
        paths.append(_save(fig, out / f"fig_{exp}_forces.png"))
    return paths


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
