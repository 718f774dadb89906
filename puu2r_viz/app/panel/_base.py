"""What every panel component shares: the context, the ``Component`` base, ``Field``.

A component owns one tab (or folder) of the panel: it builds its widgets in ``build``,
keeps their callbacks beside them (wrapped by ``Component.callback``), declares the unit
conversions of its sliders once as ``Field`` specs, and puts its widgets back from the
runner's state in one ``sync(snapshot)``. ``AppPanel`` only assembles components and runs
the render loop, which calls ``plot`` (at the plot rate) and ``refresh`` (at 5 Hz).
"""

from __future__ import annotations

import html
import logging
import math
import re
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import viser

from .._state import SimulationRunner, Snapshot
from ._typing import SETTLE_SECONDS, TypedInput, typed_text

if TYPE_CHECKING:
    from ._plot import PlotData

log = logging.getLogger("puu2r_viz.app")

AXES = ("x", "y", "z", "alpha")

REFUSED: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, OSError)
"""Exceptions that mean "this input or action was refused" (a message for people)."""


def message(exc: BaseException) -> str:
    """The text of an exception for people (a KeyError's argument without quotes)."""
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return str(text) or type(exc).__name__


class Reported(Exception):
    """An error already shown to the client (its cause is the error)."""


def md_text(text: str) -> str:
    """Text for a markdown element that renders HTML: no tags, no markdown syntax."""
    return re.sub(r"([\\`*_{}\[\]()#+!|~>-])", r"\\\1", html.escape(text, quote=False))


def same_value(a: Any, b: Any) -> bool:
    """Equal, with NaN equal to NaN (a refused NaN still shown counts as unchanged)."""
    try:
        if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
            return True
        return bool(a == b)
    except Exception:  # noqa: BLE001  odd types from the wire: treat as unchanged
        return True


def checked_value(handle: Any, label: str | None = None,
                  snap: Callable[[Any, float], None] | None = None) -> float:
    """A slider's value as a finite float inside the slider's [min, max] (a client can send
    any number, viser does not clamp); ValueError naming the control otherwise. A value out
    by rounding only (1e-9 relative) is clamped, and written back through ``snap``."""
    name = label or getattr(handle, "label", "value")
    try:
        v = float(handle.value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {handle.value!r}") from None
    lo, hi = float(handle.min), float(handle.max)
    tol = 1e-9 * max(1.0, abs(lo), abs(hi))
    if not math.isfinite(v) or not lo - tol <= v <= hi + tol:
        raise ValueError(f"{name}: {typed_text(v)} is outside {lo:g} to {hi:g}; nothing "
                         "changed")
    c = min(max(v, lo), hi)
    if c != v and snap is not None:
        snap(handle, c)
    return c


@dataclass(frozen=True)
class Field:
    """One slider's quantity, declared once: its name in messages, its label and unit in
    the GUI, the scale from SI to the GUI unit and the GUI range.

    ``to_gui(si) = si * scale``; ``to_si(gui) = gui / scale``. ``lo``, ``hi``, ``step`` are
    in GUI units. The slider's label is ``"{label} ({unit})"``. The track moves in
    ``step``; a typed value is taken exactly (its box takes ``typed_digits(step)``
    decimals), but an ``integer`` field refuses a fraction, naming its step.
    """

    name: str
    label: str
    unit: str
    lo: float
    hi: float
    step: float
    scale: float = 1.0
    marks: tuple[tuple[float, str], ...] | None = None
    integer: bool = False

    @property
    def title(self) -> str:
        return f"{self.label} ({self.unit})"

    def to_gui(self, si: float) -> float:
        return float(si) * self.scale

    def to_si(self, gui: float) -> float:
        return float(gui) / self.scale if self.scale != 1.0 else float(gui)

    def add(self, gui: viser.GuiApi, si: float, **kwargs: Any) -> Any:
        """Add the slider showing the SI value ``si``; extra keywords go to viser."""
        if self.marks is not None:
            kwargs.setdefault("marks", self.marks)
        h = gui.add_slider(self.title, self.lo, self.hi, self.step, self.to_gui(si),
                           **kwargs)
        h.precision = typed_digits(self.step)
        return h

    def checked(self, gui_value: float) -> float:
        """``gui_value`` as it is taken: a fraction in an ``integer`` field is refused."""
        if self.integer and gui_value != round(gui_value):
            raise ValueError(f"{self.label}: {typed_text(gui_value)} {self.unit} is not a "
                             f"whole number (steps of 1); nothing changed")
        return gui_value


def typed_digits(step: float) -> int:
    """Decimals a slider's box takes: two more than its step's (at least 3, at most 6), so
    that a typed value is taken as typed (viser's box drops keys past its precision, and
    with none it drops the '.', so '2.5' became 25)."""
    digits = 0
    while digits < 6 and abs(step * 10**digits - round(step * 10**digits)) > 1e-9:
        digits += 1
    return min(max(digits + 2, 3), 6)


def swatch(rgb: Sequence[int], text: str = "") -> str:
    """An inline colour square (HTML for a markdown element), then ``text``."""
    r, g, b = (int(c) for c in rgb)
    box = (f'<span style="display:inline-block;width:0.9em;height:0.9em;'
           f'background:rgb({r},{g},{b});border:1px solid #555;vertical-align:middle">'
           '</span>')
    return f"{box} {text}" if text else box


def update_note(note: Any, title: str, body: str, auto_close: float | None = None) -> None:
    """Turn a loading notification into a final one (ignored if its client went away)."""
    try:
        note.title, note.body, note.loading = title, body, False
        note.with_close_button = True
        if auto_close is not None:
            note.auto_close_seconds = auto_close
    except Exception:  # noqa: BLE001  the client went away
        pass


class NoReplay:
    """The replay seen by components when no component offers one."""

    active = False
    time = 0.0

    def leave(self, event: Any) -> None:
        pass


class PanelContext:
    """What components share: the server, the runner and the panel's services.

    Attributes
    ----------
    server, runner, params
        the viser server, the simulation runner, its mechanism.
    gui_lock
        held while a thread adds widgets into a container (one at a time).
    gui_error
        the last internal error (text, monotonic time), shown in the status.
    replay
        the replay state (``active``, ``time``, ``leave(event)``), set by the
        component that offers it (the Export tab).
    plot_seconds
        the time window of the live plots (s); plot_skip: see below.
    """

    def __init__(self, server: viser.ViserServer, runner: SimulationRunner):
        self.server = server
        self.runner = runner
        self.params = runner.params
        self.gui_lock = threading.RLock()
        self.gui_error: tuple[str, float] | None = None
        self.replay: Any = NoReplay()
        self.plot_seconds = 5.0
        self.plot_skip = 1.0
        """Seconds from t = 0 that the live plots' y scales ignore (the start transient)."""
        self.rebuild_scene: Callable[[], None] = lambda: None
        """Rebuild the 3-D views on ``runner.params`` (set by ``AppPanel``)."""
        self.components: list[Component] = []
        self.typing = TypedInput()
        """When a typed number is taken (``_typing``)."""
        self.typing.watch(server)
        self._quiet = threading.local()
        self._force = threading.Event()

    @property
    def settle_seconds(self) -> float:
        """The shortest commit pause of typed numbers (s); see ``_typing``."""
        return self.typing.settle_seconds

    @settle_seconds.setter
    def settle_seconds(self, v: float) -> None:
        self.typing.settle_seconds = float(v)

    def pending(self, handle: Any = None) -> bool:
        """Whether a typed value (of ``handle``, or of any control) is held: showing the
        state in that control would overwrite what is being typed."""
        return self.typing.pending(handle)

    def set_quiet(self, handle: Any, value: Any) -> None:
        """Assign a GUI value without running its callback (viser calls it synchronously)."""
        self._quiet.on = True
        try:
            handle.value = value
        finally:
            self._quiet.on = False

    @property
    def quiet(self) -> bool:
        return bool(getattr(self._quiet, "on", False))

    def redraw(self) -> None:
        """Ask the render loop to draw the scene and the plots at its next frame."""
        self._force.set()

    def take_redraw(self) -> bool:
        forced = self._force.is_set()
        self._force.clear()
        return forced

    def notify(self, event: Any, title: str, body: str, color: str | None = None) -> None:
        """A notification to the event's client, or to every client without one."""
        client = getattr(event, "client", None)
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for c in targets:
            try:
                c.add_notification(title, body, auto_close_seconds=6.0, color=color)
            except Exception:  # noqa: BLE001  a client that went away
                pass

    def restore_all(self) -> None:
        """Every component's controls back to the runner's state (after an internal error)."""
        for c in self.components:
            c.restore()

    def state_changed(self, source: Component | None = None) -> None:
        """A command changed the runner's state: the other components follow it now."""
        snap = self.runner.snapshot()
        for c in self.components:
            if c is not source:
                c.follow_at(snap)


class Component:
    """One part of the panel (usually one tab): builds its widgets, keeps their callbacks,
    puts them back from the state.

    Subclasses set ``name`` (key in ``AppPanel.components``), ``title`` and ``icon`` (the
    tab), and implement ``build`` (called inside the tab, once); they may override
    ``sync``, ``follow``, ``plot``, ``refresh`` and ``close``. ``self.tab`` is the tab
    handle (enter it with ``with self.ctx.gui_lock, self.tab:`` to add widgets later).
    """

    name: ClassVar[str] = ""
    title: ClassVar[str] = ""
    icon: ClassVar[Any] = None

    def __init__(self, ctx: PanelContext):
        self.ctx = ctx
        self.runner = ctx.runner
        self.tab: Any = None
        self._only = threading.local()

    # ------------------------------------------------------------------ to implement
    def build(self) -> None:
        """Add the widgets (the tab is entered) and hook their callbacks."""
        raise NotImplementedError

    def sync(self, snap: Snapshot) -> None:
        """Put every control of this component back to the state in ``snap``, through
        ``self.put`` (which ``restore`` narrows to one control)."""

    def follow(self, snap: Snapshot) -> None:
        """Show what another component (or the runner's own logic) changed; called after
        every command of another component and at 5 Hz. Default: nothing."""

    def plot(self, snap: Snapshot, data: PlotData) -> None:
        """Refresh live plots (render thread, at the plot rate while running)."""

    def refresh(self, snap: Snapshot) -> None:
        """Refresh text (render thread, 5 Hz)."""

    def close(self) -> None:
        """Stop anything this component started (background work)."""

    # ------------------------------------------------------------------ services
    def put(self, handle: Any, value: Any) -> None:
        """Inside ``sync``: show ``value`` in ``handle`` quietly, unless narrowed away by
        ``restore``, or (not restoring it) the handle holds a value the page sent that is
        not taken yet or was just taken: never write into a box being typed into, nor a
        stale state into a slider just moved."""
        only = getattr(self._only, "handle", None)
        if handle is only or (only is None and not self.ctx.pending(handle)
                              and not self._newer(handle)):
            self.ctx.set_quiet(handle, value)

    def _newer(self, handle: Any) -> bool:
        """Whether ``handle`` changed, or its value was taken, after the snapshot being
        shown (``follow_at``) was copied: that snapshot is older than what it shows."""
        taken = getattr(self._only, "taken", None)
        return taken is not None and (
            float(getattr(handle, "update_timestamp", 0.0)) > taken
            or self.ctx.typing.taken_at(handle) > taken)

    def follow_at(self, snap: Snapshot) -> None:
        """``follow(snap)``, its ``put`` never writing this snapshot over a newer value."""
        self._only.taken = getattr(snap, "taken", None)
        try:
            self.follow(snap)
        finally:
            self._only.taken = None

    def restoring(self, handles: Iterable[Any]) -> bool:
        """Inside ``sync``: whether any of ``handles`` is being put back."""
        only = getattr(self._only, "handle", None)
        return only is None or any(h is only for h in handles)

    def restore(self, only: Any = None, refused_value: Any = None) -> None:
        """Controls back to the runner's values (quietly).

        After a refused value, only its own control (``only``) is put back, and only if it
        still shows the refused value: a newer value from another client may have landed
        meanwhile, and its own callback decides on it. Without ``only`` every control of
        this component is put back.
        """
        if only is not None and not same_value(getattr(only, "value", None), refused_value):
            return
        self._only.handle = only
        try:
            self.sync(self.runner.snapshot())
        except Exception:  # noqa: BLE001  best effort; never mask the first error
            log.exception("could not restore the controls of %s", self.name)
        finally:
            self._only.handle = None

    def value(self, handle: Any, label: str | None = None) -> float:
        """``checked_value`` of a slider, a rounding overshoot written back quietly."""
        return checked_value(handle, label, snap=self.ctx.set_quiet)

    def read(self, handle: Any, field: Field) -> float:
        """A slider's checked value converted to SI by its ``Field``."""
        return field.to_si(field.checked(self.value(handle, field.name)))

    def read_if(self, event: Any, handle: Any, field: Field, current: float) -> float:
        """``read`` of ``handle`` if it is what ``event`` changed, else ``current`` (SI):
        a command of one control never takes another box's value (which may hold a typed
        value still waiting, or refused)."""
        if getattr(event, "target", None) is handle:
            return self.read(handle, field)
        return float(current)

    def callback(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """Wrap a callback: skip programmatic updates; on any exception put the controls
        back to what the runner holds (nothing half-applied), log it and tell the client.

        A slider's track is taken at once (a drag coalesced to its newest value), a typed
        number when the person is done (``TypedInput``), never a prefix; a refused typed
        value stays in its box, quoted, until the person has left the box. Other refused
        input (ValueError, TypeError, KeyError, OSError: a message for people) is logged
        at INFO, notified as "Refused" and puts back only its own control; anything
        else is a bug: logged with its traceback, notified as "Error", shown in the status
        line, and every control of every component is put back. Neither reaches viser's
        thread pool, so the server and the simulation thread go on. After a successful
        command the other components ``follow`` the new state.
        """
        name, ctx = getattr(fn, "__name__", None) or getattr(
            getattr(fn, "func", None), "__name__", "callback"), self.ctx

        def wrapped(event: Any) -> None:
            if not ctx.quiet:
                self._dispatch(event, apply, typed)

        def typed(event: Any, final: bool) -> bool:
            return apply(event, final, typed=True)

        def apply(event: Any, final: bool = True, typed: bool = False) -> bool:
            target = getattr(event, "target", None)
            refused_value = getattr(target, "value", None)
            try:
                fn(event)
            except REFUSED as exc:
                if not final:  # nothing changed; maybe a prefix: refuse it only if it stays
                    log.debug("typed value %r held (%s): %s", refused_value, name, exc)
                    return False
                log.info("GUI action refused (%s): %s", name, exc)
                if not typed:
                    ctx.typing.release(target)
                self._refused(event, exc, refused_value, typed)
                return False
            except Reported as rep:
                log.info("GUI action failed (%s): %s", name, rep.__cause__)
                ctx.typing.release(target)
                self.restore(target, refused_value)
            except Exception as exc:  # noqa: BLE001  a bug must not kill the GUI
                log.exception("GUI callback %s failed", name)
                ctx.typing.release(target)
                ctx.restore_all()
                text = f"internal error in {name}: {message(exc)} (logged; the run goes on)"
                ctx.gui_error = (text, time.monotonic())
                ctx.notify(event, "Error", text, color="red")
            else:
                try:
                    ctx.state_changed(self)
                except Exception:  # noqa: BLE001  the render loop follows at 5 Hz anyway
                    log.exception("components could not follow %s", name)
            return True

        wrapped.__name__ = name
        return wrapped

    def _dispatch(self, event: Any, apply: Callable[[Any], Any],
                  typed: Callable[[Any, bool], bool]) -> None:
        """A value by its source: a slider's track now (a drag coalesced to its newest),
        the program's now (in flight until taken: no view writes over it), a typed one
        when the person is done (``TypedInput.hold``)."""
        typing = self.ctx.typing
        target, source = getattr(event, "target", None), typing.source(event)
        if source == "track":
            typing.newest(target)(lambda: apply(event))
        elif source == "left":  # viser's clamp on blur, not the person's number
            typing.release(target)
            self.restore(target, getattr(target, "value", None))
        elif source == "program":
            done = typing.entering(target)
            try:
                apply(event)
            finally:
                done()
        elif not typing.hold(event, typed, lambda: self.restore(
                target, getattr(target, "value", None))):
            apply(event)

    def _refused(self, event: Any, exc: BaseException, value: Any, typed: bool) -> None:
        """Tell the client why; a typed value is quoted and stays in its box (until the
        person leaves it), other controls are put back now."""
        target = getattr(event, "target", None)
        body = message(exc)
        if typed:
            body = f"typed {typed_text(value)} in {getattr(target, 'label', 'a box')}: {body}"
        else:
            self.restore(target, value)
        self.ctx.notify(event, "Refused", body, color="red")


__all__ = ["AXES", "REFUSED", "SETTLE_SECONDS", "Component", "Field",
           "PanelContext", "Reported", "checked_value", "md_text", "message", "same_value",
           "swatch", "typed_digits", "typed_text", "update_note"]
