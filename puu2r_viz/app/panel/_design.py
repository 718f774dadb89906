"""The Design tab: a design study's Pareto front (``app.py --design DIR``, the folder of
``python -m puu2r_viz design --out DIR``) and the pick of one of its designs.

Picking a design runs it as the Geometry tab does: ``set_params`` (the plant and the
controllers' nominal model take it, the run restarts at t = 0), the scene is rebuilt on it
(its layout, rails, frame) and the View tab's workspace overlay follows. The run keeps its
payload. A design on which the reference is unreachable is refused with the reason, and
nothing changes. A design is picked from the dropdown or by a click on its mark in the
front's figure (the page's reporter tells where the image was clicked; the nearest mark
within ``PICK_PIXELS`` is taken); the pointer over a mark names its design below the figure.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
import viser

from ...design import MIN_RADIUS as DESIGN_MIN_RADIUS
from ...design import OBJECTIVES, DesignResult, DesignStudy, paper_envelope
from ...model import LAYOUTS, MechanismParams
from ...plots import pareto_figure, pareto_marks, rgb
from ...studies import BackgroundStudies, StudyEvent
from .._state import Snapshot
from ._base import Component, Field, PanelContext, md_text

NONE = "(the running geometry: none of these)"
"""The dropdown's entry when the running mechanism is no design of the study."""
FIGURE_INCHES = (4.4, 2.5)
"""One panel of the front's figure, stacked (inches at 100 dpi: about the tab's width)."""
PICK_PIXELS = 14.0
"""How near a click on the front's figure must be to a design's mark (image pixels)."""

INTRO = ("<small>The Pareto front of a design study (regular-workspace radius R, GCI, cycle "
         "time T of the 1 kg pick-and-place cycle); the star is the paper's design, the "
         "diamond the design picked. Picking one (from the menu, or a click on its circle or "
         "star in the figure) runs it: the mechanism is rebuilt, the plant and the "
         "controllers take it, the run restarts at t = 0.</small>")
NO_STUDY = ("<small>No design study loaded: run a small one below, or run one with "
            "`puu2r-viz design --budget 200 --out DIR` and start "
            "the app with `python app.py --design DIR`.</small>")
STUDY_INTRO = ("<small>The `design` command's study (multi-objective TPE, trial 0 the "
               "paper's dimensions; the envelope and R bounds are the designer's constraints) in a "
               "background process at low priority: the live run goes on. Its front "
               "replaces the one above. About 0.3 s a trial here, more under load.</small>")
BUDGET = Field("budget", "Budget", "trials", 2, 300, 1)
"""Trials of a design study run from the tab."""
DEFAULT_BUDGET = 30
ENVELOPE = Field("max_envelope", "Envelope up to", "mm", 300.0, 1500.0, 1.0, scale=1e3)
"""The designer's envelope bound (``design --envelope``; default the paper's design's)."""
MIN_RADIUS = Field("min_radius", "Workspace R at least", "mm", 0.0, 300.0, 1.0, scale=1e3)
"""The smallest regular-workspace radius (``design --min-radius``)."""


def design_label(rec: dict[str, Any], objectives: tuple[tuple[str, str], ...] = OBJECTIVES
                 ) -> str:
    """A design's entry in the dropdown: its number, R, GCI, T (and its moving mass when
    it is one of the study's ``objectives``)."""
    paper = " (the paper's)" if rec["number"] == 0 else ""
    T = rec["cycle_time_s"]
    t = f"{T * 1e3:.0f} ms" if math.isfinite(T) else "no cycle"
    mass = (f", m {rec['moving_mass_kg']:.2f} kg"
            if any(k == "moving_mass_kg" for k, _ in objectives) else "")
    return (f"design {rec['number']}{paper}: R {rec['radius_m'] * 1e3:.0f} mm, "
            f"GCI {rec['gci']:.3f}, T {t}{mass}")


def design_choices(result: DesignResult) -> list[dict[str, Any]]:
    """The designs offered: the front (by decreasing R), then the paper's if not on it."""
    front = result.pareto()
    paper = result.paper()
    if paper is not None and all(r["number"] != 0 for r in front):
        front = [*front, paper]
    return front


def design_text(result: DesignResult, rec: dict[str, Any]) -> str:
    """A design's dimensions and indices in words (mm, degrees)."""
    own = {q.field: q for q in LAYOUTS[result.layout].own}  # in their units (deg)
    dims = ", ".join(f"{n} = {rec[n] * own[n].scale:.1f} {own[n].unit}" if n in own
                     else f"{n} = {rec[n] * 1e3:.1f} mm" for n in result.space.names)
    fit = "feasible" if rec["feasible"] else f"infeasible: {rec.get('reason') or 'constraints'}"
    T = rec["cycle_time_s"]
    cycle = f"cycle {T * 1e3:.0f} ms" if math.isfinite(T) else "no cycle"
    return (f"Design {rec['number']} ({result.layout}; {fit}): {dims}. Regular workspace "
            f"R = {rec['radius_m'] * 1e3:.1f} mm, h = {rec['height_m'] * 1e3:.1f} mm at "
            f"z = {rec['z_centre_m'] * 1e3:.0f} mm; GCI {rec['gci']:.3f}; {cycle}; moving "
            f"mass {rec['moving_mass_kg']:.2f} kg.")


def summary_md(result: DesignResult) -> str:
    """The study in one line (markdown)."""
    return (f"<small>Layout {result.layout}: {len(result.records)} trials, "
            f"{len(result.feasible())} feasible, {len(result.pareto())} on the front "
            f"(envelope <= {result.max_envelope * 1e3:.0f} mm, R >= "
            f"{result.min_radius * 1e3:.0f} mm).</small>")


def _key(p: MechanismParams) -> tuple:
    """A mechanism's fields but its payload (the run's, not the design's)."""
    return tuple(getattr(p, f.name) for f in dataclasses.fields(p) if f.name != "payload")


class DesignTab(Component):
    """The front of a design study and the pick of a design; a small study in the
    background.

    Parameters
    ----------
    ctx
        the panel context. design: the study shown at start (or None). nice: the
        study worker's added niceness.

    Attributes
    ----------
    result
        the study shown (or None). summary (markdown), image (the front), choice
    (dropdown), info (markdown: the running design, or why a pick was refused), shown
    (the trial number marked in the image, or None); study_layout (dropdown), budget,
    envelope, min_radius (sliders), mass_objective (checkbox), start_button,
    cancel_button, progress, study_status
        the background study's widgets.
    background
        its ``BackgroundStudies`` (a worker process, started by the first
    study).
    """

    name = "design"
    title = "Design"
    icon = viser.Icon.CHART_DOTS

    def __init__(self, ctx: PanelContext, *, design: DesignResult | None = None,
                 nice: int = 5):
        super().__init__(ctx)
        self.result: DesignResult | None = None
        self._initial = design
        self._by_label: dict[str, dict[str, Any]] = {}
        self._keys: dict[int, tuple] = {}
        self.shown: int | None = None
        self.marks: list[tuple[int, float, float]] = []
        """(trial number, column, row): where the designs offered are drawn in the image."""
        self._front_shape: tuple[int, int] | None = None
        self._lock = threading.RLock()
        self.background = BackgroundStudies(self._on_event, nice=nice)
        self._t0 = 0.0

    def build(self) -> None:
        gui = self.ctx.server.gui
        gui.add_markdown(INTRO)
        self.summary = gui.add_markdown(NO_STUDY)
        self.choice = gui.add_dropdown("Design", (NONE,), initial_value=NONE, visible=False,
                                       hint="Runs the design picked: the mechanism is "
                                            "rebuilt and the run restarts at t = 0.")
        self.choice.on_update(self.callback(self._on_choice))
        self.info = gui.add_markdown("")
        self.image = gui.add_image(np.full((2, 2, 3), 255, np.uint8), format="png",
                                   visible=False)
        self.hover = gui.add_markdown("")
        self._hovered: int | None = None
        self.ctx.typing.image_callbacks.append(self._on_front_click)
        self.ctx.typing.hover_callbacks.append(self._on_front_hover)
        with gui.add_folder("Run a design study", expand_by_default=self._initial is None):
            gui.add_markdown(STUDY_INTRO)
            self.study_layout = gui.add_dropdown(
                "Layout", tuple(LAYOUTS), initial_value=self.runner.snapshot().params.layout)
            self.budget = BUDGET.add(gui, DEFAULT_BUDGET)
            paper = paper_envelope()
            self.envelope = ENVELOPE.add(gui, math.ceil(paper * 1e3) / 1e3,
                                         hint="The largest half-width of the mechanism's "
                                              f"footprint (default: the paper's design's, "
                                              f"{paper * 1e3:.1f} mm, to the mm above).")
            self.min_radius = MIN_RADIUS.add(gui, DESIGN_MIN_RADIUS)
            self.mass_objective = gui.add_checkbox(
                "Moving mass too", False,
                hint="Minimise the moving mass as a fourth objective (design --objectives).")
            self.start_button = gui.add_button("Run the design study", icon=viser.Icon.FLASK)
            self.start_button.on_click(self.callback(self._on_start))
            self.cancel_button = gui.add_button("Cancel", icon=viser.Icon.X, disabled=True)
            self.cancel_button.on_click(self.callback(self._on_cancel))
            self.progress = gui.add_progress_bar(0.0)
            self.study_status = gui.add_markdown("")
        if self._initial is not None:
            self.show_result(self._initial)

    # ------------------------------------------------------------------ the front
    def show_result(self, result: DesignResult) -> None:
        """Show ``result``'s front and offer its designs (the running one marked)."""
        with self._lock:
            self.result = result
            self._hovered = None
            self.hover.content = ""
            self._by_label = {design_label(r, result.objectives): r
                              for r in design_choices(result)}
            self._keys = {int(r["number"]): _key(result.params(r))
                          for r in self._by_label.values()}
            self.summary.content = summary_md(result)
            running = self.running()
            self.choice.options = (NONE, *self._by_label)
            self.ctx.set_quiet(self.choice, self._label_of(running))
            self.shown = -1  # redrawn below
            self._show(running)
            self.image.visible = self.choice.visible = True

    def _figure(self, chosen: int | None) -> np.ndarray:
        assert self.result is not None
        fig = pareto_figure(self.result, chosen, FIGURE_INCHES, stacked=True)
        img = rgb(fig)
        self.marks = pareto_marks(fig, self.result, list(self._by_label.values()))
        self._front_shape = img.shape[:2]
        return img

    def params_of(self, rec: dict[str, Any]) -> MechanismParams:
        """The mechanism of a design, with the run's payload (the Plant tab's)."""
        assert self.result is not None
        payload = self.runner.snapshot().params.payload
        return dataclasses.replace(self.result.params(rec), payload=payload)

    def running(self, params: MechanismParams | None = None) -> int | None:
        """The trial number of the design ``params`` (default: the runner's) are, whatever
        their payload, or None."""
        key = _key(params if params is not None else self.runner.snapshot().params)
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
        with self._lock:
            rec = self._by_label.get(self.choice.value)
            if rec is None:  # the placeholder: nothing to run, the running design shown again
                self.ctx.set_quiet(self.choice, self._label_of(self.running()))
                return
            self.pick(rec)

    def pick(self, rec: dict[str, Any]) -> None:
        """Run design ``rec`` (a record of the study shown) and mark it; ValueError when
        the run refuses it (the reason shown in the tab, nothing changed)."""
        with self._lock:
            try:
                params = self.params_of(rec)
                if params != self.runner.snapshot().params:
                    self.runner.set_params(params)
                    self.ctx.rebuild_scene()
            except ValueError as exc:
                self.info.content = self._info(self.running(), f"design {rec['number']}: {exc}.")
                raise
            self.ctx.set_quiet(self.choice, self._label_of(int(rec["number"])))
            self._show(int(rec["number"]))

    def design_at(self, shape: tuple[int, int], fx: float, fy: float) -> dict[str, Any] | None:
        """The design whose mark is nearest the point at fractions (fx, fy) of the front's
        image of ``shape`` (height, width) pixels, within ``PICK_PIXELS``; None if none is
        (or the image is another one)."""
        with self._lock:
            if self.result is None or tuple(shape) != self._front_shape or not self.marks:
                return None
            x, y = fx * shape[1], fy * shape[0]
            n, mx, my = min(self.marks, key=lambda m: (m[1] - x) ** 2 + (m[2] - y) ** 2)
            return self.result.record(n) if math.hypot(mx - x, my - y) <= PICK_PIXELS else None

    def _on_front_click(self, client_id: Any, shape: tuple[int, int], fx: float,
                        fy: float) -> None:
        """A click on a GUI image (the reporter's thread): pick the design clicked."""
        if self.result is None or tuple(shape) != self._front_shape:
            return
        event = SimpleNamespace(client=self.ctx.server.get_clients().get(client_id))
        rec = self.design_at(shape, fx, fy)
        if rec is None:
            self.ctx.notify(event, "No design there", "Click a design's circle or the star "
                            "in the front's figure, or pick one from the Design menu.")
            return
        try:
            self.pick(rec)
        except Exception as exc:  # noqa: BLE001  a refusal (ValueError) or any failure: said
            self.ctx.notify(event, "Design refused", f"design {rec['number']}: {exc}",
                            color="red")

    def _on_front_hover(self, client_id: Any, shape: tuple[int, int] | None, fx: float,
                        fy: float) -> None:
        """The pointer over a GUI image (None: it left): name the design under it."""
        rec = None if shape is None else self.design_at(shape, fx, fy)
        number = None if rec is None else int(rec["number"])
        if number == self._hovered:
            return
        self._hovered = number
        self.hover.content = "" if rec is None else (
            f"<small>Under the pointer: {md_text(design_text(self.result, rec))} "
            "Click to run it.</small>")

    def _show(self, number: int | None) -> None:
        if number != self.shown:
            self.image.image = self._figure(number)
            self.shown = number
        self.info.content = self._info(number)

    def sync(self, snap: Snapshot) -> None:
        if self.result is not None:
            self.put(self.choice, self._label_of(self.running(snap.params)))

    def follow(self, snap: Snapshot) -> None:
        """Another tab changed the geometry: show which design runs (or none). Skipped
        while a pick or a new front holds the tab (the render thread does not wait)."""
        if not self._lock.acquire(blocking=False):
            return
        try:
            if self.result is None:
                return
            number = self.running(snap.params)
            if number != self.shown:
                self.sync(snap)
                self._show(number)
        finally:
            self._lock.release()

    # ------------------------------------------------------------------ the study
    def _on_start(self, event: Any) -> None:
        budget = self.read(self.budget, BUDGET)
        if budget != int(budget):
            raise ValueError(f"budget: a whole number of trials, got {budget:g}")
        layout = self.study_layout.value
        if layout not in LAYOUTS:
            raise ValueError(f"layout: unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
        with self._lock:
            cold = self.background.worker_pid is None
            objectives = [k for k, _ in OBJECTIVES] + (["moving_mass_kg"]
                                                       if self.mass_objective.value else [])
            self.background.submit(DesignStudy.name, layout=layout, budget=int(budget),
                                   max_envelope=self.read(self.envelope, ENVELOPE),
                                   min_radius=self.read(self.min_radius, MIN_RADIUS),
                                   objectives=objectives)
            self._t0 = time.monotonic()
            self.progress.value = 0.0
            self.progress.animated = True
            self.study_status.content = (f"Design study of {layout}: "
                                         + ("starting the study worker (a few seconds)..."
                                            if cold else "started"))
            self._set_busy(True)

    def _on_cancel(self, event: Any) -> None:
        if not self.background.cancel():
            raise ValueError("no design study is running")
        self.study_status.content = "Cancelling..."

    def _set_busy(self, busy: bool) -> None:
        self.start_button.disabled = busy
        self.cancel_button.disabled = not busy

    def _on_event(self, ev: StudyEvent) -> None:
        """A study's event (the worker's reader thread)."""
        with self._lock:
            if ev.kind == "progress":
                self.progress.value = float(min(100.0, 100.0 * ev.done / max(ev.total, 1.0)))
                self.study_status.content = f"{ev.done:.0f} / {ev.total:.0f} trials"
                return
            self.progress.animated = False
            self._set_busy(False)
            wall = time.monotonic() - self._t0
            if ev.kind == "done":
                self.progress.value = 100.0
                self.show_result(ev.result)
                text = (f"Done in {wall:.0f} s: {len(ev.result.records)} trials, "
                        f"{len(ev.result.pareto())} on the front (shown above).")
            else:
                text = ("Cancelled." if ev.kind == "cancelled"
                        else f"The design study failed: {ev.text}")
            self.study_status.content = f"<small>{md_text(text)}</small>"
            if ev.kind == "error":
                self.ctx.notify(None, "Design study failed", ev.text, color="red")

    def close(self) -> None:
        """Cancel a running study and stop its worker process."""
        self.background.close()


__all__ = ["BUDGET", "ENVELOPE", "MIN_RADIUS", "NONE", "DesignTab", "design_choices",
           "design_label", "design_text", "summary_md"]
