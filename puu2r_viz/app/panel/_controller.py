"""The Controller tab: the controller dropdown and one slider per gain (made from the
gains dataclass: its fields, defaults and attribute docstrings)."""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import math
import textwrap
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from ...control import CONTROLLERS, Gains
from .._state import Snapshot, replace_gain
from ._base import AXES, Component, PanelContext


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass and its bases (first line each)."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for a, b in zip(body, body[1:], strict=False):
            if (isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name)
                    and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)
                    and isinstance(b.value.value, str)):
                docs[a.target.id] = " ".join(b.value.value.split())
    return docs


@dataclass(frozen=True)
class SliderSpec:
    """How one gain is shown. kind 'log': the slider moves log10(value) over [lo, hi];
    'linear': the value itself; 'bool': a checkbox."""

    kind: str
    lo: float = 0.0
    hi: float = 1.0
    step: float = 0.01

    def to_slider(self, value: float) -> float:
        if self.kind == "log":
            v = math.log10(max(value, 10**self.lo))
            return float(min(max(round(v / self.step) * self.step, self.lo), self.hi))
        return float(min(max(value, self.lo), self.hi))

    def from_slider(self, x: float) -> float:
        return float(10**x) if self.kind == "log" else float(x)

    @property
    def value_range(self) -> tuple[float, float]:
        """The range of the gain itself (its units), for the number field."""
        if self.kind == "log":
            return float(10**self.lo), float(10**self.hi)
        return float(self.lo), float(self.hi)

    def marks(self) -> tuple[tuple[float, str], ...] | None:
        """A log slider's ticks at whole decades, labelled with the gain (not its log)."""
        if self.kind != "log":
            return None
        decades = range(math.ceil(self.lo), math.floor(self.hi) + 1)
        return tuple((float(d), f"{10.0**d:g}") for d in decades)


# Fields whose range is not "a few decades around the default".
_LINEAR: dict[str, tuple[float, float, float]] = {
    "g1": (1.05, 3.0, 0.01),
    "g2": (1.01, 1.99, 0.01),
    "boundary": (0.0, 0.1, 0.001),
    "phi": (0.0, 0.01, 0.0001),
}


def slider_spec(field_name: str, default: Any) -> SliderSpec:
    """The slider of a gain field from its default: exponents and zero-default fields are
    linear over fixed ranges; the rest log-scaled over two decades each side."""
    if isinstance(default, bool):
        return SliderSpec("bool")
    if field_name in _LINEAR:
        lo, hi, step = _LINEAR[field_name]
        return SliderSpec("linear", lo, hi, step)
    d = float(np.max(np.abs(default))) if np.ndim(default) else abs(float(default))
    if d == 0.0:
        return SliderSpec("linear", 0.0, 1.0, 0.001)
    c = math.floor(math.log10(d) * 100) / 100
    return SliderSpec("log", round(c - 2, 2), round(c + 2, 2), 0.01)


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def _number_step(spec: SliderSpec) -> float:
    """The number field's arrow step: about 1 % of the low end of a log range."""
    if spec.kind == "log":
        return float(f"{10**spec.lo:.1g}")
    return spec.step


def controller_label(name: str) -> str:
    """The dropdown label of a controller id: 'AFTSMCO (aftsmco)'."""
    return f"{CONTROLLERS[name].label} ({name})"


GainKey = tuple[str, int | None]
"""(field name, axis index or None for a scalar or boolean field)."""


class ControllerTab(Component):
    """The controller dropdown, 'reset gains' and the gain sliders of the selected one.

    Attributes:
        controller: the dropdown; reset_gains: the button.
        gain_inputs: per (field, axis) the slider (or checkbox) of the shown controller
            (log10 of the gain for a log-scaled gain, ticks labelled with the gain).
        gain_numbers: per (field, axis) the number field of the gain in its own units.
    """

    name = "controller"
    title = "Controller"
    icon = viser.Icon.ADJUSTMENTS

    def __init__(self, ctx: PanelContext):
        super().__init__(ctx)
        self._gain_lock = threading.RLock()
        self._gain_folder: Any = None
        self._gain_name: str | None = None
        self._shown_gains: Gains | None = None
        self.gain_inputs: dict[GainKey, Any] = {}
        self.gain_numbers: dict[GainKey, Any] = {}
        self._gain_specs: dict[GainKey, SliderSpec] = {}

    def build(self) -> None:
        gui = self.ctx.server.gui
        labels = {n: controller_label(n) for n in CONTROLLERS}
        self._ctrl_by_label = {v: k for k, v in labels.items()}
        self.controller = gui.add_dropdown("Controller", tuple(labels.values()),
                                           initial_value=labels[self.runner.controller])
        self.controller.on_update(self.callback(self._on_controller))
        self.reset_gains = gui.add_button("Reset gains to defaults", icon=viser.Icon.RESTORE)
        self.reset_gains.on_click(self.callback(self._on_reset_gains))
        gui.add_markdown(
            "<small>Gains apply at the next control step, the run goes on. Type a gain in "
            "its units (taken after a 1 s pause) or drag its slider ('log10' sliders move "
            "the exponent; ticks show the gain).</small>")
        self._build_gains(enter=False)

    def _on_controller(self, event: Any) -> None:
        name = self._ctrl_by_label.get(self.controller.value)
        if name is None:
            raise ValueError(f"unknown controller {self.controller.value!r}")
        with self._gain_lock:  # no gain change lands between the switch and the new sliders
            self.runner.set_controller(name)
            self._build_gains()
        self.ctx.redraw()

    def _on_reset_gains(self, event: Any) -> None:
        with self._gain_lock:
            self.show_gains(self.runner.reset_gains())

    def _on_gain(self, name: str, fname: str, axis: int | None, event: Any) -> None:
        with self._gain_lock:  # read-modify-write of one whole gain set
            if name != self._gain_name or name != self.runner.controller:
                # another client switched the controller meanwhile: these sliders are gone
                raise ValueError(f"the {name} gain sliders are no longer shown (the "
                                 f"controller is now {self.runner.controller}); nothing changed")
            h = self.gain_inputs[(fname, axis)]
            spec = self._gain_specs[(fname, axis)]
            old = self.runner.gains(name)
            label = f"{fname}{'' if axis is None else '_' + AXES[axis]}"
            # a refusal changes nothing here: the callback wrapper puts the control back
            if spec.kind == "bool":
                value: Any = bool(h.value)
            elif getattr(event, "target", None) is self.gain_numbers.get((fname, axis)):
                value = self.value(self.gain_numbers[(fname, axis)], label)
            else:
                value = spec.from_slider(self.value(h, label))
            new = replace_gain(old, fname, axis, value)
            self.runner.set_gains(new, name)
            self.show_gains(new)  # the other widget of this gain follows

    # ------------------------------------------------------------------ gain sliders
    def _build_gains(self, enter: bool = True) -> None:
        """(Re)build the gain folder for the runner's controller (inside the tab)."""
        with self.ctx.gui_lock, self._gain_lock:
            if self._gain_folder is not None:
                self._gain_folder.remove()
            if enter:
                with self.tab:
                    self._add_gain_folder()
            else:
                self._add_gain_folder()

    def _add_gain_folder(self) -> None:
        gui = self.ctx.server.gui
        name = self.runner.controller
        cls = CONTROLLERS[name].gains_type
        gains = self.runner.gains(name)
        docs = field_docs(cls)
        defaults = cls()
        self.gain_inputs, self.gain_numbers, self._gain_specs = {}, {}, {}
        self._gain_name, self._shown_gains = name, gains
        with gui.add_folder(f"Gains of {CONTROLLERS[name].label}") as self._gain_folder:
            for k, f in enumerate(dataclasses.fields(cls)):
                value, default = getattr(gains, f.name), getattr(defaults, f.name)
                hint = docs.get(f.name)
                if isinstance(default, bool):
                    self._gain_specs[(f.name, None)] = SliderSpec("bool")
                    h = gui.add_checkbox(f.name, bool(value), hint=hint)
                    h.on_update(self.callback(functools.partial(self._on_gain, name, f.name,
                                                                None)))
                    self.gain_inputs[(f.name, None)] = h
                    continue
                per_axis = isinstance(default, tuple)
                with gui.add_folder(f.name, expand_by_default=k < 2):
                    if hint:
                        gui.add_markdown(f"<small>{hint}</small>")
                    for axis, a in enumerate(AXES if per_axis else (f.name,)):
                        # each axis its own range: alpha's gains are ~170x smaller
                        d = default[axis] if per_axis else default
                        v = value[axis] if per_axis else value
                        key = (f.name, axis if per_axis else None)
                        spec = self._gain_specs[key] = slider_spec(f.name, d)
                        cb = self.callback(functools.partial(self._on_gain, name, *key))
                        lo, hi = spec.value_range
                        n = gui.add_number(a, float(v), min=lo, max=hi,
                                           step=_number_step(spec),
                                           hint=f"{a}: {_fmt(lo)} to {_fmt(hi)} (typed, taken "
                                                "after a 1 s pause)")
                        n.on_update(cb)
                        self.gain_numbers[key] = n
                        h = gui.add_slider(f"{a} log10" if spec.kind == "log" else f"{a} slide",
                                           spec.lo, spec.hi, spec.step, spec.to_slider(v),
                                           marks=spec.marks())
                        h.on_update(cb)
                        self.gain_inputs[key] = h

    def show_gains(self, gains: Gains) -> None:
        """Every gain slider and number field (quietly) from ``gains``, but those holding a
        value still being typed (it lands after its pause)."""
        ctx = self.ctx

        def show(h: Any, v: Any) -> None:
            if not ctx.pending(h):
                ctx.set_quiet(h, v)

        for (fname, axis), h in self.gain_inputs.items():
            v = getattr(gains, fname)
            spec = self._gain_specs[(fname, axis)]
            if spec.kind == "bool":
                show(h, bool(v))
                continue
            v = v[axis] if isinstance(v, tuple) else v
            show(h, spec.to_slider(v))
            show(self.gain_numbers[(fname, axis)], float(v))
        self._shown_gains = gains

    # ------------------------------------------------------------------ state
    def sync(self, snap: Snapshot) -> None:
        self.put(self.controller, controller_label(snap.controller))
        with self._gain_lock:
            if (self.gain_inputs and self._gain_name == snap.controller
                    and self.restoring([*self.gain_inputs.values(),
                                        *self.gain_numbers.values()])):
                self.show_gains(snap.gains)

    def follow(self, snap: Snapshot) -> None:
        """Another component or thread switched the controller (compare mode) or set its
        gains (a study applying its best): show them. Read fresh under the gain lock, so
        a stale snapshot never puts back older gains."""
        with self._gain_lock:
            name = self.runner.controller
            if name != self._gain_name:
                self.ctx.set_quiet(self.controller, controller_label(name))
                self._build_gains()
            elif self.runner.gains(name) is not self._shown_gains:
                self.show_gains(self.runner.gains(name))


__all__ = ["ControllerTab", "SliderSpec", "controller_label", "field_docs", "slider_spec"]
