"""The Plots tab: actuator forces, true vs observed disturbance, the switching term."""

from __future__ import annotations

import viser

from .._state import Snapshot
from ._base import AXES, Component
from ._plot import AXIS_STROKES, FORCE_STROKES, LivePlot, PlotData


class PlotsTab(Component):
    """Attributes: force_plot, obs_plot, sw_plot (``LivePlot``)."""

    name = "plots"
    title = "Plots"
    icon = viser.Icon.CHART_LINE

    def build(self) -> None:
        gui, s = self.ctx.server.gui, self.ctx.plot_seconds
        self.force_plot = LivePlot(gui, "Actuator forces tau (N)",
                                   [f"tau_{i + 1}" for i in range(4)], FORCE_STROKES, 160.0,
                                   seconds=s, fixed=True, settings=self.ctx)
        self.obs_plot = LivePlot(gui, "Disturbance: true (solid) vs observer (dashed), N",
                                 ["Fd_x", "Fd_y", "Fd_z", "est_x", "est_y", "est_z"],
                                 AXIS_STROKES[:3] * 2, 10.0, seconds=s, dashed=(3, 4, 5),
                                 settings=self.ctx)
        gui.add_markdown("<small>The observer estimates the lumped disturbance: it "
                         "includes the payload's weight and model errors (z).</small>")
        self.sw_plot = LivePlot(gui, "Switching term (fuzzy gain for AFTSMCO), N / N m",
                                [f"u_{a}" for a in AXES], AXIS_STROKES, 10.0, seconds=s,
                                settings=self.ctx)

    def plot(self, snap: Snapshot, data: PlotData) -> None:
        t, d0 = data["t"], data[data["order"][0]]
        self.force_plot.set(t, [d0["tau"][:, k] for k in range(4)], snap.t)
        self.obs_plot.set(t, [d0["F_d"][:, k] for k in range(3)]
                          + [d0["dhat"][:, k] for k in range(3)], snap.t)
        self.sw_plot.set(t, [d0["switching"][:, k] for k in range(4)], snap.t)


__all__ = ["PlotsTab"]
