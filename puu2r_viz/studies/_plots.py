"""PNG figures of the studies (matplotlib, Agg): convergence, sweep curves, heat maps."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

STOP_MARK = {"diverged": "D", "workspace": "W", "stroke": "S", "singular": "X",
             "nonfinite": "N", "controller": "C"}
"""Letter drawn on a map cell whose run stopped, by stop kind."""


def _plt():  # noqa: ANN202
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_convergence(result: Any, path: str | Path) -> None:
    """Objective of every trial and the best feasible so far, against the trial number."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    tr = sorted(result.trials, key=lambda r: r["number"])
    n = [r["number"] for r in tr]
    feas = [r for r in tr if r["feasible"]]
    ax.semilogy([r["number"] for r in feas], [r["value"] * 1e3 for r in feas], ".",
                color="tab:blue", alpha=0.6, label="feasible trial")
    bad = [r for r in tr if not r["feasible"]]
    if bad:
        top = max([r["value"] * 1e3 for r in feas], default=10.0) * 1.5
        ax.plot([r["number"] for r in bad], [top] * len(bad), "x", color="tab:red",
                label="infeasible (stopped or chattering > 1 N/step)")
    best, cur = [], math.inf
    for r in tr:
        if r["feasible"]:
            cur = min(cur, r["value"])
        best.append(cur * 1e3 if math.isfinite(cur) else np.nan)
    ax.step(n, best, where="post", color="k", label="best so far")
    if tr and tr[0]["feasible"]:
        ax.axhline(tr[0]["value"] * 1e3, color="gray", ls=":", label="the preset's gains")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective: mean whole-run Jc (1e-3 SI)")
    ax.set_title(f"tuning {result.preset} ({result.controller}), budget {result.budget}, "
                 f"seed {result.seed}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sweep(result: Any, path: str | Path) -> None:
    """Whole-run and after-1-s cost against the swept gain, per experiment and the mean."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    x = np.asarray(result.values)
    log = result.log
    for ax, key, title in ((axes[0], "cost", "whole run"),
                           (axes[1], "cost_after_1s", "after 1 s"),
                           (axes[2], "chattering", "chattering (N/step)")):
        for name, ys in result.curves(key).items():
            ys = np.asarray(ys) * (1.0 if key == "chattering" else 1e3)
            ax.plot(x, ys, "o-" if name == "mean" else ".-", lw=2 if name == "mean" else 1,
                    label=name, color="k" if name == "mean" else None)
        bad = ~np.asarray(result.feasible)
        if bad.any():
            mean = np.asarray(result.curves(key)["mean"]) * (1.0 if key == "chattering" else 1e3)
            ax.plot(x[bad], mean[bad], "X", color="tab:red", ms=9, label="infeasible")
            for xv in x[bad]:
                ax.axvspan(xv / 1.08 if log else xv - 1e-3, xv * 1.08 if log else xv + 1e-3,
                           color="tab:red", alpha=0.15, lw=0)
        ax.axvline(result.centre_value, color="gray", ls=":", label="preset value")
        if log:
            ax.set_xscale("log")
        ys_all = np.concatenate([np.asarray(v, dtype=float) for v in result.curves(key).values()])
        if np.any(np.isfinite(ys_all) & (ys_all > 0)):
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "no data (run shorter than 1 s?)", transform=ax.transAxes,
                    ha="center")
        ax.set_xlabel(f"{result.field} ({result.axis_note})")
        ax.set_ylabel("Jc (1e-3 SI)" if key != "chattering" else "N per step")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    if result.feasible is not None and (~np.asarray(result.feasible)).any():
        axes[2].axhline(1.0, color="tab:red", ls="--", label="1 N/step (infeasible above)")
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.suptitle(f"sensitivity of {result.preset} to {result.field} (others fixed; red: "
                 "a run stopped or chattering > 1 N/step)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_map(result: Any, path: str | Path) -> None:
    """Heat maps of log10 Jc, one column per controller, rows whole run and after 1 s;
    one colour scale per row for every controller; stopped cells hatched with a letter."""
    plt = _plt()
    from matplotlib.colors import LogNorm
    C = len(result.names)
    fig, axes = plt.subplots(2, C, figsize=(4.2 * C + 1.2, 7.6), squeeze=False,
                             constrained_layout=True)
    P, A = np.asarray(result.payloads), np.asarray(result.amplitudes)

    def edges(v: np.ndarray) -> np.ndarray:
        if len(v) == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = (v[1:] + v[:-1]) / 2
        return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])

    pe, ae = edges(P), edges(A)
    for row, key, title in ((0, "cost", "Jc whole run"), (1, "cost_after_1s", "Jc after 1 s")):
        data = np.asarray(getattr(result, key)) * 1e3
        ok = ~result.stopped_mask() & np.isfinite(data) & (data > 0)
        vmin = float(np.min(data[ok])) if ok.any() else 1e-3
        vmax = float(np.max(data[ok])) if ok.any() else 1.0
        norm = LogNorm(vmin=vmin, vmax=max(vmax, vmin * 1.01))
        for c, name in enumerate(result.names):
            ax = axes[row, c]
            d = np.where(ok[c], data[c], np.nan)
            im = ax.pcolormesh(ae, pe, d, norm=norm, cmap="viridis", shading="flat")
            for i in range(len(P)):
                for j in range(len(A)):
                    kind = result.stop_kinds[c][i][j]
                    if kind:
                        ax.add_patch(plt.Rectangle((ae[j], pe[i]), ae[j + 1] - ae[j],
                                                   pe[i + 1] - pe[i], facecolor="0.85",
                                                   edgecolor="tab:red", hatch="///", lw=0))
                        ax.text(A[j], P[i], STOP_MARK.get(kind, "?"), ha="center",
                                va="center", fontsize=7, color="tab:red", weight="bold")
            ax.set_title(f"{name}: {title}", fontsize=10)
            ax.set_xlabel("disturbance amplitude (x paper F_d)")
            ax.set_ylabel("payload (kg)")
        fig.colorbar(im, ax=list(axes[row]), label=f"{title} (1e-3 SI, log scale)")
    kinds = sorted({k for c in result.stop_kinds for r in c for k in r if k})
    legend = ", ".join(f"{STOP_MARK.get(k, '?')} = {k}" for k in kinds)
    fig.suptitle(f"robustness on {result.experiment}" + (f" (hatched: stopped; {legend})"
                                                         if legend else ""))
    fig.savefig(path, dpi=110)
    plt.close(fig)
