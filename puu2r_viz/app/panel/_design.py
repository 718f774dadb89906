"""The Design tab: a design study's Pareto front (``app.py --design DIR``, the folder of
``python -m puu2r_viz design --out DIR``) and the pick of one of its designs.

Picking a design runs it as the Geometry tab does: ``set_params`` (the plant and the
controllers' nominal model take it, the run restarts at t = 0), the scene is rebuilt on it
(its layout, rails, frame) and the View tab's workspace overlay follows. The run keeps its
payload. A design on which the reference is unreachable is refused with the reason, and
nothing changes.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import viser

from ...design import DesignResult
from ...model import MechanismParams
from ...plots import pareto_figure, rgb
from .._state import Snapshot
from ._base import Component, PanelContext, md_text

NONE = "(the running geometry: none of these)"
"""The dropdown's entry when the running mechanism is no design of the study."""
FIGURE_INCHES = (8.0, 3.4)

INTRO = ("<small>The Pareto front of a design study (regular-workspace radius R, GCI, cycle "
         "time T of the 1 kg pick-and-place cycle); the star is the paper's design, the "
         "diamond the design picked. Picking one runs it: the mechanism is rebuilt, the "
         "plant and the controllers take it, the run restarts at t = 0.</small>")
NO_STUDY = ("<small>No design study loaded. Run one with `python -m puu2r_viz design "
            "--layout pinwheel --budget 100 --out DIR`, then start the app with "
            "`python app.py --design DIR`.</small>")


def design_label(rec: dict[str, Any]) -> str:
    """A design's entry in the dropdown: its number and its three objectives."""
    paper = " (the paper's)" if rec["number"] == 0 else ""
    T = rec["cycle_time_s"]
    t = f"{T * 1e3:.0f} ms" if math.isfinite(T) else "no cycle"
    return (f"design {rec['number']}{paper}: R {rec['radius_m'] * 1e3:.0f} mm, "
            f"GCI {rec['gci']:.3f}, T {t}")


def design_choices(result: DesignResult) -> list[dict[str, Any]]:
    """The designs offered: the front (by decreasing R), then the paper's if not on it."""
    front = result.pareto()
    paper = result.paper()
    if paper is not None and all(r["number"] != 0 for r in front):
        front = [*front, paper]
    return front


def design_text(result: DesignResult, rec: dict[str, Any]) -> str:
    """A design's dimensions and indices in words (mm, degrees)."""
    dims = ", ".join(f"{n} = {math.degrees(rec[n]):.1f} deg" if n == "rail_tilt"
                     else f"{n} = {rec[n] * 1e3:.1f} mm" for n in result.space.names)
    fit = "feasible" if rec["feasible"] else f"infeasible: {rec.get('reason') or 'constraints'}"
    return (f"Design {rec['number']} ({result.layout}; {fit}): {dims}. Regular workspace "
            f"R = {rec['radius_m'] * 1e3:.1f} mm, h = {rec['height_m'] * 1e3:.1f} mm at "
            f"z = {rec['z_centre_m'] * 1e3:.0f} mm; GCI {rec['gci']:.3f}; cycle "
            f"{rec['cycle_time_s'] * 1e3:.0f} ms; moving mass "
            f"{rec.get('moving_mass_kg', math.nan):.2f} kg.")


def _key(p: MechanismParams) -> tuple:
    """A mechanism's fields but its payload (the run's, not the design's)."""
    return tuple(getattr(p, f.name) for f in dataclasses.fields(p) if f.name != "payload")


class DesignTab(Component):
    """Attributes: result (the study, or None), choice (dropdown), image (the front),
    info (markdown: the running design, or why a pick was refused), shown (the trial
    number marked in the image, or None)."""

    name = "design"
    title = "Design"
    icon = viser.Icon.CHART_DOTS

    def __init__(self, ctx: PanelContext, *, design: DesignResult | None = None):
        super().__init__(ctx)
        self.result = design
        self._by_label: dict[str, dict[str, Any]] = {}
        self.shown: int | None = None

    def build(self) -> None:
        gui = self.ctx.server.gui
        if self.result is None:
            gui.add_markdown(NO_STUDY)
            return
        res = self.result
        gui.add_markdown(INTRO)
        gui.add_markdown(f"<small>Layout {res.layout}: {len(res.records)} trials, "
                         f"{len(res.feasible())} feasible, {len(res.pareto())} on the front "
                         f"(envelope <= {res.max_envelope * 1e3:.0f} mm, R >= "
                         f"{res.min_radius * 1e3:.0f} mm).</small>")
        self._by_label = {design_label(r): r for r in design_choices(res)}
        self._keys = {int(r["number"]): _key(res.params(r)) for r in self._by_label.values()}
        running = self.running()
        self.image = gui.add_image(self._figure(running), format="png")
        self.shown = running
        options = [NONE, *self._by_label]
        self.choice = gui.add_dropdown("Design", options, initial_value=self._label_of(running),
                                       hint="Runs the design picked: the mechanism is "
                                            "rebuilt and the run restarts at t = 0.")
        self.choice.on_update(self.callback(self._on_choice))
        self.info = gui.add_markdown(self._info(running))

    def _figure(self, chosen: int | None) -> np.ndarray:
        assert self.result is not None
        return rgb(pareto_figure(self.result, chosen, FIGURE_INCHES))

    def params_of(self, rec: dict[str, Any]) -> MechanismParams:
        """The mechanism of a design, with the run's payload (the Plant tab's)."""
        assert self.result is not None
        return dataclasses.replace(self.result.params(rec), payload=self.runner.params.payload)

    def running(self) -> int | None:
        """The trial number of the design the runner runs (whatever its payload), or None."""
        key = _key(self.runner.params)
        return next((n for n, k in self._keys.items() if k == key), None)

    def _label_of(self, number: int | None) -> str:
        return next((lab for lab, r in self._by_label.items() if r["number"] == number), NONE)

    def _info(self, number: int | None, refused: str = "") -> str:
        assert self.result is not None
        text = ("Running a geometry that is no design of this study (the Geometry tab's)."
                if number is None else "Running " + design_text(self.result,
                                                                self.result.record(number)))
        small = f"<small>{md_text(text)}</small>"
        return f"**Refused:** {md_text(refused)} Nothing changed.  \n{small}" if refused else small

    def _on_choice(self, event: Any) -> None:
        rec = self._by_label.get(self.choice.value)
        if rec is None:  # the placeholder: nothing to run, the running design shown again
            self.ctx.set_quiet(self.choice, self._label_of(self.running()))
            return
        try:
            params = self.params_of(rec)
            if params != self.runner.params:
                self.runner.set_params(params)
                self.ctx.rebuild_scene()
        except ValueError as exc:
            self.info.content = self._info(self.running(), f"design {rec['number']}: {exc}.")
            raise
        self._show(int(rec["number"]))

    def _show(self, number: int | None) -> None:
        if number != self.shown:
            self.image.image = self._figure(number)
            self.shown = number
        self.info.content = self._info(number)

    def sync(self, snap: Snapshot) -> None:
        if self.result is None:
            return
        self.put(self.choice, self._label_of(self.running()))

    def follow(self, snap: Snapshot) -> None:
        """Another tab changed the geometry: show which design runs (or none)."""
        if self.result is None:
            return
        number = self.running()
        if number != self.shown:
            self.sync(snap)
            self._show(number)


__all__ = ["NONE", "DesignTab", "design_choices", "design_label", "design_text"]
