"""The one plotting module: figures drawn from ``sim.RunResult`` for the app's export bundle
and the paper's figures (``reproduce``, ``run``).

matplotlib is imported here only, and only when a figure is drawn (importing the package
or starting the app does not load it). Figures are ``matplotlib.figure.Figure`` on the Agg
canvas, never pyplot: no global state, safe in the export threads. Colours come from
``colors`` (the same as in the live view).

``runs`` is a mapping name -> RunResult, primary first; each run's scenario 0 is drawn.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .colors import DESIRED, PART_COLORS, RGB, SATURATED, TRACE, controller_color, hex_color
from .sim import RunResult

Runs = Mapping[str, RunResult]
AXES = ("x", "y", "z", "alpha")
UNITS = ("mm", "mm", "mm", "mrad")
PLANES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
SIDE_VIEW_RATIO = 0.25
"""An XY path hides the motion when the reference's z span exceeds this fraction of its
narrower x/y span (pick-and-place: y span 0, z moves; the helices of Experiments 1 and 2:
z span 20 mm against 100 mm, the XY circle shows them)."""
MOVES_TOL = 1e-4
"""A z span up to this (m) is no motion."""


def figure(width: float = 8.0, height: float = 6.0) -> Any:
    """A new Agg figure (inches)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout="constrained")


def png(fig: Any, dpi: float | None = None) -> bytes:
    """The figure as PNG bytes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    buf = io.BytesIO()
    FigureCanvasAgg(fig)
    fig.savefig(buf, format="png", dpi=dpi or fig.dpi)
    return buf.getvalue()


def save(fig: Any, path: Path, dpi: float = 110) -> Path:
    path.write_bytes(png(fig, dpi))
    return path


def _color(name: str) -> str:
    return hex_color(controller_color(name))


def draw_errors(axs: Sequence[Any], runs: Runs, axes: Sequence[int] = (0, 1, 2, 3)) -> None:
    """Tracking error against time (mm, mrad), one axis per task axis, a line per run."""
    for name, r in runs.items():
        e = r["error"][:, 0] * 1e3
        for ax, k in zip(axs, axes, strict=True):
            ax.plot(r.t, e[:, k], lw=0.8, color=_color(name), label=name)
    for ax, k in zip(axs, axes, strict=True):
        ax.set_ylabel(f"e_{AXES[k]} ({UNITS[k]})")
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("t (s)")
    axs[0].legend(loc="upper right", fontsize=8, ncol=3)


def draw_forces(axs: Sequence[Any], runs: Runs) -> None:
    """The four actuator forces against time (N), one axis each, a line per run."""
    for name, r in runs.items():
        tau = r["tau"][:, 0]
        for i, ax in enumerate(axs):
            ax.plot(r.t, tau[:, i], lw=0.6, color=_color(name), label=name)
    for i, ax in enumerate(axs):
        ax.set_ylabel(f"tau_{i + 1} (N)")
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("t (s)")
    axs[0].legend(loc="upper right", fontsize=8, ncol=3)


def draw_path(ax: Any, runs: Runs, plane: str = "xy") -> None:
    """The platform centre's path in a plane ('xy', 'xz', 'yz') against the reference (mm)."""
    i, j = PLANES[plane]
    ref = next(iter(runs.values()))["ref"][:, 0] * 1e3
    ax.plot(ref[:, i], ref[:, j], "--", color=hex_color(DESIRED), lw=1.2, label="desired")
    for name, r in runs.items():
        X = r["X"][:, 0] * 1e3
        ax.plot(X[:, i], X[:, j], lw=0.9, color=_color(name), label=name)
    ax.set_xlabel(f"{plane[0]} (mm)")
    ax.set_ylabel(f"{plane[1]} (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def side_planes(runs: Runs) -> tuple[str, ...]:
    """The planes beside XY a path needs: ('xz', 'yz') when the reference moves in z more
    than the XY view shows (``SIDE_VIEW_RATIO``; e.g. pick-and-place, whose XY path is a
    flat line), else none."""
    ref = next(iter(runs.values()))["ref"][:, 0, :3]
    if len(ref) == 0:
        return ()
    span = np.ptp(ref, axis=0)
    if span[2] <= MOVES_TOL or span[2] <= SIDE_VIEW_RATIO * min(span[0], span[1]):
        return ()
    return ("xz", "yz")


def errors_figure(runs: Runs, axes: Sequence[int] = (0, 1, 2, 3),
                  title: str = "Tracking error") -> Any:
    fig = figure(8, 1.4 * len(axes) + 1.2)
    axs = np.atleast_1d(fig.subplots(len(axes), 1, sharex=True))
    draw_errors(axs, runs, axes)
    fig.suptitle(title)
    return fig


def forces_figure(runs: Runs, title: str = "Actuator forces") -> Any:
    fig = figure(8, 8)
    draw_forces(fig.subplots(4, 1, sharex=True), runs)
    fig.suptitle(title)
    return fig


def path_figure(runs: Runs, planes: Sequence[str] = ("xy",),
                title: str = "Path of the platform centre") -> Any:
    fig = figure(5.5 * len(planes), 5.5)
    axs = np.atleast_1d(fig.subplots(1, len(planes)))
    for ax, plane in zip(axs, planes, strict=True):
        draw_path(ax, runs, plane)
        ax.set_title(plane.upper(), fontsize=9)
    fig.suptitle(title)
    return fig


def legend_entries(names: Sequence[str]) -> list[tuple[str, RGB]]:
    """What the colours of the 3-D view mean: the primary mechanism, the ghosts of the other
    controllers, the desired pose and path, the actual path, a saturated slider."""
    out = [(f"{names[0]}: the mechanism", PART_COLORS["platform"])] if names else []
    out += [(f"{n} (ghost)", controller_color(n)) for n in names[1:]]
    return out + [("desired pose and path", DESIRED), ("actual path", TRACE),
                  ("slider at its force limit", SATURATED)]


def with_legend(image_png: bytes, names: Sequence[str]) -> bytes:
    """The PNG of the 3-D view with a legend of its colours and the controller names below
    (the bytes unchanged if they are not a PNG matplotlib can read)."""
    import matplotlib.image
    from matplotlib.patches import Patch

    try:
        img = matplotlib.image.imread(io.BytesIO(image_png), format="png")
    except (OSError, ValueError, SyntaxError):
        return image_png
    h, w = img.shape[:2]
    fig = figure(w / 100, h / 100 + 0.9)
    fig.set_layout_engine(None)
    ax = fig.add_axes((0, 0.9 / (h / 100 + 0.9), 1, h / 100 / (h / 100 + 0.9)))
    ax.imshow(img)
    ax.set_axis_off()
    handles = [Patch(color=hex_color(c), label=label) for label, c in legend_entries(names)]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    return png(fig)


def encode_png(image: NDArray[Any]) -> bytes:
    """PNG bytes of an (H, W, 3|4) uint8 (or 0-1 float) image."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.asarray(image), format="png")
    return buf.getvalue()


__all__ = ["AXES", "PLANES", "Runs", "draw_errors", "draw_forces", "draw_path", "encode_png",
           "errors_figure", "figure", "forces_figure", "legend_entries", "path_figure", "png",
           "save", "side_planes", "with_legend"]
