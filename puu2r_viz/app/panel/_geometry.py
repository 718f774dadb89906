"""The Geometry tab: the mechanism's layout (``model.LAYOUTS``; the roof's rail tilt) and
dimensions (W, L, e, r, s, the stroke limits).

A change builds a new ``MechanismParams`` (which checks that the home pose is inside its
workspace); the runner then restarts on it (plant and controllers' nominal model), and the
3-D views are rebuilt. A refused geometry changes nothing and says why.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import viser

from ...model import LAYOUTS, MechanismParams
from .._state import Snapshot
from ._base import Component, Field

FIELDS: dict[str, Field] = {
    "W": Field("W", "W, rail spacing", "mm", 100.0, 500.0, 1.0, scale=1e3),
    "L": Field("L", "L, arm length", "mm", 200.0, 1000.0, 1.0, scale=1e3),
    "e": Field("e", "e, platform half width", "mm", 20.0, 200.0, 1.0, scale=1e3),
    "r": Field("r", "r, bar offset", "mm", 10.0, 200.0, 1.0, scale=1e3),
    "s": Field("s", "s, bar half length", "mm", 10.0, 200.0, 1.0, scale=1e3),
    "stroke_min": Field("stroke_min", "Stroke min", "mm", 0.0, 400.0, 1.0, scale=1e3),
    "stroke_max": Field("stroke_max", "Stroke max", "mm", 100.0, 1500.0, 1.0, scale=1e3),
}
"""The editable MechanismParams fields (GUI in mm)."""
TILT = Field("rail_tilt", "Rail tilt", "deg", 0.0, 45.0, 0.5, scale=180.0 / math.pi)
"""The roof layout's rail tilt (GUI in degrees)."""
TILTED = "roof"
"""The layout whose rails tilt by ``rail_tilt`` (the slider shows only for it)."""


class GeometryTab(Component):
    """Attributes: layout (dropdown of LAYOUTS), layout_info (markdown), tilt (slider, the
    roof's), inputs (field name -> slider), reset (button), info (markdown)."""

    name = "geometry"
    title = "Geometry"
    icon = viser.Icon.RULER_MEASURE

    def build(self) -> None:
        gui, p = self.ctx.server.gui, self.runner.snapshot().params
        gui.add_markdown("<small>The plant and the controllers' model both take the new "
                         "mechanism; the run restarts at t = 0. A geometry whose home pose "
                         "is outside its workspace is refused.</small>")
        self.layout = gui.add_dropdown("Layout", tuple(LAYOUTS), initial_value=p.layout,
                                       hint="The arrangement of the four rails.")
        self.layout.on_update(self.callback(self._on_layout))
        self.layout_info = gui.add_markdown(_layout_md(p.layout))
        self.tilt = TILT.add(gui, p.rail_tilt, visible=p.layout == TILTED,
                             hint="Each rail tilted down outwards about its horizontal normal.")
        self.tilt.on_update(self.callback(self._on_tilt))
        doc = {f.name: f for f in dataclasses.fields(MechanismParams)}
        self.inputs: dict[str, Any] = {}
        for name, field in FIELDS.items():
            assert name in doc, name
            h = field.add(gui, getattr(p, name))
            h.on_update(self.callback(self._on_field))
            self.inputs[name] = h
        self._shown = p
        self.reset = gui.add_button("Reset to the spec's geometry", icon=viser.Icon.RESTORE)
        self.reset.on_click(self.callback(self._on_reset))
        self.info = gui.add_markdown("")

    def _on_field(self, event: Any) -> None:
        p = self.runner.snapshot().params
        values = {n: self.read_if(event, h, FIELDS[n], getattr(p, n))
                  for n, h in self.inputs.items()}
        self._apply(dataclasses.replace(p, **values))

    def _on_layout(self, event: Any) -> None:
        name = self.layout.value
        if name not in LAYOUTS:
            raise ValueError(f"layout: unknown layout {name!r}; known: {', '.join(LAYOUTS)}")
        self._apply(dataclasses.replace(self.runner.snapshot().params, layout=name))

    def _on_tilt(self, event: Any) -> None:
        p = self.runner.snapshot().params
        if p.layout != TILTED:  # the slider is hidden then; a stale page may still send it
            raise ValueError(f"rail_tilt: only the {TILTED} layout tilts its rails (running "
                             f"{p.layout}); nothing changed")
        self._apply(dataclasses.replace(p, rail_tilt=self.read(self.tilt, TILT)))

    def _on_reset(self, event: Any) -> None:
        spec = MechanismParams()
        values = {n: getattr(spec, n) for n in (*FIELDS, "layout", "rail_tilt")}
        self._apply(dataclasses.replace(self.runner.snapshot().params, **values))
        self.restore()

    def _apply(self, params: MechanismParams) -> None:
        """Run on ``params`` (already checked by MechanismParams); ValueError otherwise."""
        if params == self.runner.snapshot().params:
            return
        self.runner.set_params(params)
        self.ctx.rebuild_scene()
        self._show_layout(params)
        tilt = f", rails tilted {math.degrees(params.rail_tilt):.1f} deg" \
            if params.layout == TILTED else ""
        self.info.content = "<small>Running on W = {:.0f}, L = {:.0f}, e = {:.0f}, r = {:.0f}, " \
            "s = {:.0f} mm, stroke {:.0f} to {:.0f} mm; the {} layout{}</small>".format(
                *(getattr(params, n) * 1e3 for n in FIELDS), params.layout, tilt)

    def sync(self, snap: Snapshot) -> None:
        p = snap.params
        for n, h in self.inputs.items():
            self.put(h, FIELDS[n].to_gui(getattr(p, n)))
        self.put(self.layout, p.layout)
        self.put(self.tilt, TILT.to_gui(p.rail_tilt))
        self._show_layout(p)

    def _show_layout(self, p: MechanismParams) -> None:
        self._shown = p
        self.tilt.visible = p.layout == TILTED
        self.layout_info.content = _layout_md(p.layout)

    def follow(self, snap: Snapshot) -> None:
        """Another tab (the Design tab) changed the mechanism: show it."""
        if snap.params is not self._shown:
            self.sync(snap)


def _layout_md(name: str) -> str:
    return f"<small>{LAYOUTS[name].summary}.</small>"


__all__ = ["FIELDS", "TILT", "GeometryTab"]
