"""The viser GUI: panel, live plots, the 3-D view following the simulation, export, replay.

``AppPanel`` builds every GUI element and scene node once, wires the callbacks to the
``SimulationRunner`` (which owns all state and logic) and runs one render thread that
draws snapshots: the scene at up to 60 Hz inside ``server.atomic()``, plots at 10 Hz, text
at 5 Hz. The GUI lives in ``server.gui``, so every browser tab sees the same panel.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import html
import inspect
import logging
import math
import re
import textwrap
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import viser
import viser.transforms as vtf

from ..control import CONTROLLERS, Gains
from ..model import mechanism_points
from ..sim import DisturbanceConfig, paper_disturbance
from ._export import REPLAY_COLORS, encode_png, safe_name, write_bundle
from ._scene import MechanismView, configure_scene
from ._state import TRAJECTORIES, SimulationRunner, Snapshot, replace_gain

log = logging.getLogger("puu2r_viz.app")
AXES = ("x", "y", "z", "alpha")
AXIS_STROKES = ("#d62728", "#2ca02c", "#1f77b4", "#9467bd")
FORCE_STROKES = ("#e08a28", "#4678be", "#8c564b", "#17becf")
DESIRED_COLOR = (70, 130, 255)
ERROR_SECONDS = 30.0
"""How long an internal error stays in the status line."""

# ----------------------------------------------------------------------------- gain sliders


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


REFUSED: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, OSError)
"""Exceptions that mean "this input or action was refused" (a message for people)."""


def _message(exc: BaseException) -> str:
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return str(text) or type(exc).__name__


class _Reported(Exception):
    """An error already shown to the client (its cause is the error)."""


def _update_note(note: Any, title: str, body: str, auto_close: float | None = None) -> None:
    try:
        note.title, note.body, note.loading = title, body, False
        note.with_close_button = True
        if auto_close is not None:
            note.auto_close_seconds = auto_close
    except Exception:  # noqa: BLE001  the client went away
        pass


def _md_text(text: str) -> str:
    """Text for a markdown element that renders HTML: no tags, no markdown syntax."""
    return re.sub(r"([\\`*_{}\[\]()#+!|~>-])", r"\\\1", html.escape(text, quote=False))


def _same_value(a: Any, b: Any) -> bool:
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
        raise ValueError(f"{name}: {v!r} is outside {lo:g} to {hi:g}; nothing changed")
    c = min(max(v, lo), hi)
    if c != v and snap is not None:
        snap(handle, c)
    return c


# ----------------------------------------------------------------------------- the panel


class AppPanel:
    """The whole browser UI over one runner.

    Args:
        server: the viser server (GUI and scene are shared by every client).
        runner: the simulation state; started and closed by the caller.
        export_dir: where export bundles go.
        fps: scene update rate (Hz); plot_hz: plot refresh rate (Hz).
    """

    def __init__(self, server: viser.ViserServer, runner: SimulationRunner, *,
                 export_dir: str | Path = "exports", fps: float = 60.0, plot_hz: float = 10.0):
        self.server = server
        self.runner = runner
        self.params = runner.params
        self.export_dir = Path(export_dir)
        self.fps, self.plot_hz = fps, plot_hz
        self.plot_seconds = 5.0
        self._quiet = threading.local()
        self._gain_lock = threading.RLock()
        self._gui_lock = threading.RLock()  # a GUI container is entered by one thread at a time
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._force = threading.Event()
        self.frames = 0
        """Scene updates sent so far (for the measured rate)."""
        self.last_export: Any = None
        self._frame_times: list[float] = []
        self._plot_range: dict[int, list[Any]] = {}
        self._gui_error: tuple[str, float] | None = None
        """The last internal error of a callback or the render loop (text, when): shown in
        the status line for ERROR_SECONDS."""
        self._gain_name: str | None = None
        self._export_lock = threading.Lock()
        configure_scene(server)
        self._build_scene()
        self._build_gui()

    # ------------------------------------------------------------------ helpers
    def _set_quiet(self, handle: Any, value: Any) -> None:
        """Assign a GUI value without running its callback (viser calls it synchronously)."""
        self._quiet.on = True
        try:
            handle.value = value
        finally:
            self._quiet.on = False

    def _cb(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """Wrap a callback: skip programmatic updates; on any exception put every control
        back to what the runner holds (nothing half-applied), log it and tell the client.

        Refused input (ValueError, TypeError, KeyError, OSError: a message for people) is
        logged at INFO and notified as "Refused"; anything else is a bug: logged with its
        traceback, notified as "Error" and shown in the status line. Neither reaches viser's
        thread pool, so the server and the simulation thread go on.
        """

        name = getattr(fn, "__name__", None) or getattr(getattr(fn, "func", None), "__name__",
                                                        "callback")

        def wrapped(event: Any) -> None:
            if getattr(self._quiet, "on", False):
                return
            target = getattr(event, "target", None)
            refused_value = getattr(target, "value", None)
            try:
                fn(event)
            except _Reported as rep:
                log.info("GUI action failed (%s): %s", name, rep.__cause__)
                self._restore_controls(target, refused_value)
            except REFUSED as exc:
                log.info("GUI action refused (%s): %s", name, exc)
                self._restore_controls(target, refused_value)
                self._notify(event, "Refused", _message(exc), color="red")
            except Exception as exc:  # noqa: BLE001  a bug must not kill the GUI
                log.exception("GUI callback %s failed", name)
                self._restore_controls()
                text = f"internal error in {name}: {_message(exc)} (logged; the run goes on)"
                self._gui_error = (text, time.monotonic())
                self._notify(event, "Error", text, color="red")

        wrapped.__name__ = name
        return wrapped

    def _value(self, handle: Any, label: str | None = None) -> float:
        """``checked_value`` of a slider, a rounding overshoot written back quietly."""
        return checked_value(handle, label, snap=self._set_quiet)

    def _restore_controls(self, only: Any = None, refused_value: Any = None) -> None:
        """Controls back to the runner's values (quietly).

        After a refused value, only its own control (``only``) is put back, and only if it
        still shows the refused value: a newer value from another client may have landed
        meanwhile, and its own callback decides on it (putting every control back here
        would drop such a value unseen). Without ``only`` (an internal error) every run,
        plant, disturbance and gain control is put back.
        """
        if only is not None and not _same_value(getattr(only, "value", None), refused_value):
            return

        def put(handle: Any, value: Any) -> None:
            if only is None or handle is only:
                self._set_quiet(handle, value)

        try:
            r = self.runner
            put(self.speed, r.speed)
            put(self.loop, r.loop)
            put(self.compare, r.compare)
            put(self.trajectory, TRAJECTORIES[r.trajectory_name])
            put(self.controller, f"{CONTROLLERS[r.controller].label} ({r.controller})")
            p, d = r.plant, r.disturbance
            put(self.payload, p.payload)
            put(self.mismatch, p.mass_mismatch * 100)
            put(self.noise_pos, p.noise_pos[0] * 1e3)
            put(self.noise_vel, p.noise_vel[0] * 1e3)
            for k in range(4):
                put(self.amp[k], d.amplitude[k])
                put(self.freq[k], d.frequency[k])
            if not np.isfinite(self.impulse_size.value) or not (
                    self.impulse_size.min <= self.impulse_size.value <= self.impulse_size.max):
                put(self.impulse_size, 0.5)
            rt = self.replay_time
            if not np.isfinite(rt.value) or not rt.min <= rt.value <= rt.max:
                put(rt, rt.max)
            with self._gain_lock:
                if (self.gain_inputs and self._gain_name == r.controller
                        and (only is None or any(h is only for h in self.gain_inputs.values()))):
                    self._sync_gain_inputs(r.gains())
        except Exception:  # noqa: BLE001  best effort; never mask the first error
            log.exception("could not restore the controls")

    def _notify(self, event: Any, title: str, body: str, color: str | None = None) -> None:
        client = getattr(event, "client", None)
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for c in targets:
            try:
                c.add_notification(title, body, auto_close_seconds=6.0, color=color)
            except Exception:  # noqa: BLE001  a client that went away
                pass

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> None:
        sc = self.server.scene
        self.view = MechanismView(sc, self.params, prefix="/mechanism")
        self.desired = MechanismView(sc, self.params, prefix="/desired", color=DESIRED_COLOR,
                                     opacity=0.22, static_parts=False)
        self.ghosts: dict[str, MechanismView] = {}
        pose = self.runner.current_reference()
        self.gizmo = sc.add_transform_controls(
            "/target", scale=0.12, position=tuple(pose[:3]), wxyz=tuple(vtf.SO3.from_z_radians(
                pose[3]).wxyz), depth_test=False, visible=False, line_width=3.0)
        self._accepted_target = pose.copy()
        self.gizmo.on_update(self._cb(self._on_gizmo))

    def _ghost(self, name: str) -> MechanismView:
        """The compare ghost of a controller, made once per name (bounded)."""
        if name not in self.ghosts:
            color = REPLAY_COLORS.get(name, (150, 150, 150))
            g = MechanismView(self.server.scene, self.params, prefix=f"/compare/{name}",
                              color=color, opacity=0.45, static_parts=False, trace_capacity=600)
            g.trace.colors = np.array(color, np.uint8)
            self.ghosts[name] = g
        return self.ghosts[name]

    def _on_gizmo(self, event: Any) -> None:
        if getattr(event, "phase", "end") == "end":  # act on release, not while dragging
            self._on_target(event)

    def _on_target(self, event: Any) -> None:
        g = self.gizmo
        yaw = float(vtf.SO3(np.asarray(g.wxyz)).as_rpy_radians().yaw)
        target = np.array([*np.asarray(g.position, float), yaw])
        try:
            self.runner.set_target(target)
        except Exception:
            self._place_gizmo(self._accepted_target)
            raise
        self._accepted_target = target
        self._place_gizmo(target)  # drop any tilt: the platform only turns about Z
        if self.trajectory.value != TRAJECTORIES["target"]:
            self._set_quiet(self.trajectory, TRAJECTORIES["target"])
        if not self.runner.playing:
            self.runner.play()

    def _place_gizmo(self, pose: np.ndarray) -> None:
        with self.server.atomic():
            self.gizmo.position = tuple(float(v) for v in pose[:3])
            self.gizmo.wxyz = tuple(vtf.SO3.from_z_radians(float(pose[3])).wxyz)

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        r = self.runner
        self.status = gui.add_markdown("**starting**")
        tabs = gui.add_tab_group()

        with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY) as self.run_tab:
            with gui.add_folder("Run"):
                self.run_buttons = gui.add_button_group("Run", ("Play", "Pause", "Step", "Reset"))
                self.run_buttons.on_click(self._cb(self._on_run_button))
                self.speed = gui.add_slider("Speed (x)", 0.1, 4.0, 0.1, r.speed,
                                            marks=((0.1, "0.1"), (1.0, "1"), (2.0, "2"),
                                                   (4.0, "4")))
                self.speed.on_update(self._cb(self._on_speed))
                self.loop = gui.add_checkbox("Loop finite runs", r.loop)
                self.loop.on_update(self._cb(self._on_loop))
                self.compare = gui.add_checkbox(
                    "Compare mode", r.compare,
                    hint="PID, SMC and AFTSMCO side by side on the same reference and "
                         "disturbance (restarts the run); the others are drawn as ghosts.")
                self.compare.on_update(self._cb(self._on_compare))
            with gui.add_folder("Trajectory"):
                self.trajectory = gui.add_dropdown("Reference", tuple(TRAJECTORIES.values()),
                                                   initial_value=TRAJECTORIES[r.trajectory_name])
                self.trajectory.on_update(self._cb(self._on_trajectory))
                self.target_hint = gui.add_markdown(
                    "Drag the gizmo (arrows: move, rings: turn about Z); on release the "
                    "platform moves there on a smooth path. Unreachable targets are refused.",
                    visible=r.trajectory_name == "target")
            with gui.add_folder("Figures"):
                self.figures = gui.add_markdown("")
            self.err_plot = self._uplot("Tracking error (mm, alpha mrad)",
                                        [f"e_{a}" for a in AXES], AXIS_STROKES, 1.0)
            self.cmp_plot: Any = None
            self._cmp_names: tuple[str, ...] = ()

        with tabs.add_tab("Controller", viser.Icon.ADJUSTMENTS) as self.ctrl_tab:
            labels = {n: f"{c.label} ({n})" for n, c in CONTROLLERS.items()}
            self._ctrl_by_label = {v: k for k, v in labels.items()}
            self.controller = gui.add_dropdown("Controller", tuple(labels.values()),
                                               initial_value=labels[r.controller])
            self.controller.on_update(self._cb(self._on_controller))
            self.reset_gains = gui.add_button("Reset gains to defaults", icon=viser.Icon.RESTORE)
            self.reset_gains.on_click(self._cb(self._on_reset_gains))
            self.gain_help = gui.add_markdown(
                "<small>Gains apply at the next control step, the run goes on. Log-scaled "
                "sliders (label 'log') move log10 of the gain; the label shows the value.</small>")
            self._gain_folder: Any = None
            self.gain_inputs: dict[tuple[str, int | None], Any] = {}

        with tabs.add_tab("Plant", viser.Icon.WEIGHT) as self.plant_tab:
            with gui.add_folder("Plant (true, unknown to the controllers)"):
                p = r.plant
                self.payload = gui.add_slider("Payload (kg)", 0.0, 3.0, 0.05, p.payload)
                self.mismatch = gui.add_slider("Mass mismatch (%)", -50.0, 100.0, 1.0,
                                               p.mass_mismatch * 100)
                self.noise_pos = gui.add_slider("Pose noise (mm, mrad)", 0.0, 0.5, 0.005,
                                                p.noise_pos[0] * 1e3)
                self.noise_vel = gui.add_slider("Velocity noise (mm/s)", 0.0, 20.0, 0.1,
                                                p.noise_vel[0] * 1e3)
                for h in (self.payload, self.mismatch, self.noise_pos, self.noise_vel):
                    h.on_update(self._cb(self._on_plant))
            with gui.add_folder("Disturbance F_d (sinusoids)"):
                d = r.disturbance
                self.dist_buttons = gui.add_button_group("Preset", ("Paper", "Off"))
                self.dist_buttons.on_click(self._cb(self._on_dist_preset))
                self.amp = [gui.add_slider(f"Amplitude {a} ({'N m' if a == 'alpha' else 'N'})",
                                           0.0, 1.0 if a == "alpha" else 20.0,
                                           0.01 if a == "alpha" else 0.1, d.amplitude[k])
                            for k, a in enumerate(AXES)]
                self.freq = [gui.add_slider(f"Frequency {a} (Hz)", 0.0, 10.0, 0.1,
                                            d.frequency[k]) for k, a in enumerate(AXES)]
                for h in (*self.amp, *self.freq):
                    h.on_update(self._cb(self._on_disturbance))
            with gui.add_folder("Impulse"):
                self.impulse_size = gui.add_slider("Impulse (N s; alpha N m s /10)", 0.0, 2.0,
                                                   0.05, 0.5)
                self.impulse_buttons = gui.add_button_group("Kick", AXES)
                self.impulse_buttons.on_click(self._cb(self._on_impulse))
                self.impulse_size.on_update(self._cb(self._on_impulse_size))

        with tabs.add_tab("Plots", viser.Icon.CHART_LINE) as self.plots_tab:
            self.force_plot = self._uplot("Actuator forces tau (N)",
                                          [f"tau_{i + 1}" for i in range(4)], FORCE_STROKES,
                                          160.0, fixed=True)
            self.obs_plot = self._uplot(
                "Disturbance: true (solid) vs observer (dashed), N",
                ["Fd_x", "Fd_y", "Fd_z", "est_x", "est_y", "est_z"],
                AXIS_STROKES[:3] * 2, 10.0, dashed=(3, 4, 5))
            gui.add_markdown("<small>The observer estimates the lumped disturbance: it "
                             "includes the payload's weight and model errors (z).</small>")
            self.sw_plot = self._uplot("Switching term (fuzzy gain for AFTSMCO), N / N m",
                                       [f"u_{a}" for a in AXES], AXIS_STROKES, 10.0)

        with tabs.add_tab("Export", viser.Icon.DOWNLOAD) as self.export_tab:
            self.export_button = gui.add_button("Export snapshot", icon=viser.Icon.FILE_EXPORT,
                                                hint="CSV, settings JSON, PNG plots, a PNG of "
                                                     "the view and an offline HTML replay, "
                                                     "as a zip download; the run goes on.")
            self.export_label = gui.add_text(
                "Label", "", hint="Optional, added to the bundle's name (letters, digits, "
                                  "'.', '-', '_'; anything else becomes '-').")
            self.export_button.on_click(self._cb(self._on_export))
            self.export_info = gui.add_markdown("")
            with gui.add_folder("Replay"):
                self.replay = gui.add_checkbox("Replay the recorded history", False,
                                               hint="Pauses the run; scrub through time.")
                self.replay.on_update(self._cb(self._on_replay))
                self.replay_time = gui.add_slider("Time (s)", 0.0, 1.0, 0.001, 0.0,
                                                  disabled=True)
                self.replay_time.on_update(self._cb(self._on_replay_time))
        self._build_gains()  # outside the tab's `with` (it re-enters the tab)

    def _uplot(self, title: str, labels: list[str], strokes: tuple[str, ...] | list[str],
               yrange: float, fixed: bool = False, dashed: tuple[int, ...] = ()) -> Any:
        x = np.array([-self.plot_seconds, 0.0])
        data = (x,) + tuple(np.zeros(2) for _ in labels)
        series: list[dict[str, Any]] = [{"label": "t - now (s)"}]
        for k, (lab, s) in enumerate(zip(labels, strokes, strict=False)):
            d: dict[str, Any] = {"label": lab, "stroke": s, "width": 1.5}
            if k in dashed:
                d["dash"] = (6, 4)
            series.append(d)
        h = self.server.gui.add_uplot(
            data, tuple(series), title=title, aspect=1.7,
            scales=self._scales(yrange), legend={"show": True}, cursor={"show": False})
        # never set extra attributes on a viser handle: they would be sent as props
        self._plot_range[id(h)] = [yrange, fixed]
        return h

    # ------------------------------------------------------------------ gains UI
    def _build_gains(self) -> None:
        with self._gui_lock:
            self._build_gains_locked()

    def _build_gains_locked(self) -> None:
        gui = self.server.gui
        if self._gain_folder is not None:
            self._gain_folder.remove()
        name = self.runner.controller
        cls = CONTROLLERS[name].gains_type
        gains = self.runner.gains(name)
        docs = field_docs(cls)
        defaults = cls()
        self.gain_inputs = {}
        self._gain_specs: dict[tuple[str, int | None], SliderSpec] = {}
        self._gain_name = name
        with self.ctrl_tab:
            with gui.add_folder(f"Gains of {CONTROLLERS[name].label}") as self._gain_folder:
                for k, f in enumerate(dataclasses.fields(cls)):
                    value, default = getattr(gains, f.name), getattr(defaults, f.name)
                    hint = docs.get(f.name)
                    if isinstance(default, bool):
                        self._gain_specs[(f.name, None)] = SliderSpec("bool")
                        h = gui.add_checkbox(f.name, bool(value), hint=hint)
                        h.on_update(self._cb(functools.partial(self._on_gain, name, f.name,
                                                                     None)))
                        self.gain_inputs[(f.name, None)] = h
                        continue
                    per_axis = isinstance(default, tuple)
                    kinds = {slider_spec(f.name, d).kind
                             for d in (default if per_axis else (default,))}
                    tag = " (log)" if kinds == {"log"} else ""
                    with gui.add_folder(f"{f.name}{tag}", expand_by_default=k < 2):
                        if hint:
                            gui.add_markdown(f"<small>{hint}</small>")
                        for axis, a in enumerate(AXES if per_axis else (f.name,)):
                            # each axis its own range: alpha's gains are ~170x smaller
                            d = default[axis] if per_axis else default
                            v = value[axis] if per_axis else value
                            key = (f.name, axis if per_axis else None)
                            spec = self._gain_specs[key] = slider_spec(f.name, d)
                            h = gui.add_slider(f"{a} = {_fmt(v)}", spec.lo, spec.hi, spec.step,
                                               spec.to_slider(v))
                            h.on_update(self._cb(functools.partial(self._on_gain, name, *key)))
                            self.gain_inputs[key] = h

    def _label(self, fname: str, axis: int | None, v: float) -> str:
        return f"{AXES[axis] if axis is not None else fname} = {_fmt(v)}"

    def _sync_gain_inputs(self, gains: Gains) -> None:
        for (fname, axis), h in self.gain_inputs.items():
            v = getattr(gains, fname)
            spec = self._gain_specs[(fname, axis)]
            if spec.kind == "bool":
                self._set_quiet(h, bool(v))
                continue
            v = v[axis] if isinstance(v, tuple) else v
            self._set_quiet(h, spec.to_slider(v))
            h.label = self._label(fname, axis, v)

    def _on_gain(self, name: str, fname: str, axis: int | None, event: Any) -> None:
        with self._gain_lock:  # read-modify-write of one whole gain set
            if name != self._gain_name or name != self.runner.controller:
                # another client switched the controller meanwhile: these sliders are gone
                raise ValueError(f"the {name} gain sliders are no longer shown (the "
                                 f"controller is now {self.runner.controller}); nothing changed")
            h = self.gain_inputs[(fname, axis)]
            spec = self._gain_specs[(fname, axis)]
            old = self.runner.gains(name)
            try:
                if spec.kind == "bool":
                    value: Any = bool(h.value)
                else:
                    x = self._value(h, f"{fname}{'' if axis is None else '_' + AXES[axis]}")
                    value = spec.from_slider(x)
                new = replace_gain(old, fname, axis, value)
                self.runner.set_gains(new, name)
            except Exception:
                self._sync_gain_inputs(old)  # put the slider back
                raise
        if spec.kind != "bool":
            h.label = self._label(fname, axis, value)

    def _on_reset_gains(self, event: Any) -> None:
        with self._gain_lock:
            g = self.runner.reset_gains()
            self._sync_gain_inputs(g)

    def _on_controller(self, event: Any) -> None:
        name = self._ctrl_by_label.get(self.controller.value)
        if name is None:
            raise ValueError(f"unknown controller {self.controller.value!r}")
        with self._gain_lock:  # no gain change lands between the switch and the new sliders
            self.runner.set_controller(name)
            self._build_gains()
        self._force.set()

    # ------------------------------------------------------------------ other callbacks
    def _on_speed(self, event: Any) -> None:
        self.runner.set_speed(self._value(self.speed, "speed"))

    def _on_loop(self, event: Any) -> None:
        self.runner.loop = bool(self.loop.value)

    def _on_replay_time(self, event: Any) -> None:
        self._value(self.replay_time, "replay time")
        self._force.set()

    def _on_run_button(self, event: Any) -> None:
        v = self.run_buttons.value
        r = self.runner
        if v not in ("Play", "Pause", "Step", "Reset"):
            raise ValueError(f"unknown run command {v!r}")
        if self.replay.value and v in ("Play", "Step", "Reset"):
            self._set_quiet(self.replay, False)
            self._on_replay(event)
        if v == "Play":
            r.play()
        elif v == "Pause":
            r.pause()
        elif v == "Step":
            r.pause()
            r.step(1)
        elif v == "Reset":
            r.reset()
        self._force.set()

    def _on_compare(self, event: Any) -> None:
        self.runner.set_compare(self.compare.value)
        self._set_quiet(self.controller,
                        f"{CONTROLLERS[self.runner.controller].label} ({self.runner.controller})")
        self._force.set()

    def _on_trajectory(self, event: Any) -> None:
        name = next((k for k, v in TRAJECTORIES.items() if v == self.trajectory.value), None)
        if name is None:
            raise ValueError(f"unknown trajectory {self.trajectory.value!r}")
        try:
            self.runner.set_trajectory(name)
        except Exception:
            self._set_quiet(self.trajectory, TRAJECTORIES[self.runner.trajectory_name])
            raise
        is_target = name == "target"
        self.target_hint.visible = is_target
        if is_target:
            self._accepted_target = self.runner.current_reference()
            self._place_gizmo(self._accepted_target)
        self.gizmo.visible = is_target
        self._force.set()

    def _on_plant(self, event: Any) -> None:
        npos = self._value(self.noise_pos, "pose noise") * 1e-3
        nvel = self._value(self.noise_vel, "velocity noise") * 1e-3
        plant = dataclasses.replace(
            self.runner.plant, payload=self._value(self.payload, "payload"),
            mass_mismatch=self._value(self.mismatch, "mass mismatch") / 100.0,
            noise_pos=(npos,) * 4,
            noise_vel=(nvel,) * 4)
        self.runner.set_plant(plant)

    def _on_disturbance(self, event: Any) -> None:
        d = dataclasses.replace(self.runner.disturbance,
                                amplitude=tuple(self._value(h, f"amplitude {a}")
                                                for h, a in zip(self.amp, AXES, strict=True)),
                                frequency=tuple(self._value(h, f"frequency {a}")
                                                for h, a in zip(self.freq, AXES, strict=True)))
        self.runner.set_disturbance(d)

    def _on_dist_preset(self, event: Any) -> None:
        v = self.dist_buttons.value
        if v not in ("Paper", "Off"):
            raise ValueError(f"unknown disturbance preset {v!r}")
        d = paper_disturbance() if v == "Paper" else DisturbanceConfig()
        self.runner.set_disturbance(d)
        for k in range(4):
            self._set_quiet(self.amp[k], d.amplitude[k])
            self._set_quiet(self.freq[k], d.frequency[k])

    def _on_impulse_size(self, event: Any) -> None:
        self._value(self.impulse_size, "impulse")  # used at the next kick

    def _on_impulse(self, event: Any) -> None:
        v = self.impulse_buttons.value
        if v not in AXES:
            raise ValueError(f"unknown impulse axis {v!r}")
        k = AXES.index(v)
        imp = np.zeros(4)
        imp[k] = self._value(self.impulse_size, "impulse") * (0.1 if k == 3 else 1.0)
        self.runner.impulse(imp)

    def _on_replay(self, event: Any) -> None:
        on = self.replay.value
        if on:
            self.runner.pause()
            t0, t1 = self.runner.history_span()
            if t1 <= t0:
                self._set_quiet(self.replay, False)
                raise ValueError("nothing recorded yet")
            self.replay_time.min, self.replay_time.max = t0, t1
            self._set_quiet(self.replay_time, t1)
        self.replay_time.disabled = not on
        self._force.set()

    def _on_export(self, event: Any) -> None:
        client = getattr(event, "client", None)
        note = None
        if client is not None:
            try:
                note = client.add_notification("Exporting", "writing the bundle...",
                                               loading=True, with_close_button=False)
            except Exception:  # noqa: BLE001  a client that went away: export anyway
                note = None
        try:
            bundle = self.export(client, label=str(self.export_label.value))
        except Exception as exc:
            if note is not None:
                _update_note(note, "Export failed", _message(exc))
                raise _Reported(exc) from exc
            raise
        if note is not None:
            _update_note(note, "Exported",
                         f"{bundle.folder} ({len(bundle.files)} files); download started", 8.0)
        if client is not None:
            try:
                client.send_file_download(bundle.zip_path.name, bundle.zip_path.read_bytes(),
                                          save_immediately=True)
            except Exception as exc:  # noqa: BLE001  the client left mid-export: the bundle stays
                log.info("export download not sent (%s); the bundle is in %s", exc,
                         bundle.folder)

    def export(self, client: Any = None, label: str = "") -> Any:
        """Write an export bundle now (this thread; the run goes on); returns the Bundle.

        One export at a time (another one meanwhile is refused). ``label`` (user text) is
        sanitised into the bundle's name, which always stays inside ``export_dir``.

        Raises:
            OSError: the folder cannot be written (message says which and why); the run
                goes on and nothing is left under a final name.
        """
        if not self._export_lock.acquire(blocking=False):
            raise ValueError("an export is already being written; try again when it is done")
        try:
            self.export_button.disabled = True
            results = self.runner.results()
            names = self.runner.scenario_names()
            settings = self.runner.settings()
            view_png = None
            if client is not None:
                try:
                    img = client.get_render(height=720, width=1080, transport_format="png",
                                            timeout=15.0)
                    view_png = encode_png(img)
                except Exception as exc:  # noqa: BLE001  the bundle is useful without it
                    log.info("no render of the 3-D view: %s", exc)
            stamp = time.strftime("run-%Y%m%d-%H%M%S")
            label = safe_name(label, "") if label else ""
            if label:
                stamp = f"{stamp}-{label}"
            try:
                bundle = write_bundle(self.export_dir, results, names, settings, self.params,
                                      view_png=view_png, stamp=stamp)
            except OSError as exc:
                raise OSError(exc.errno, f"cannot write the export to {self.export_dir}/: "
                                         f"{exc.strerror or exc}; the run goes on") from exc
            self.last_export = bundle
            self.export_info.content = (f"Last export: `{bundle.folder}`  \n"
                                        + ", ".join(bundle.files))
            return bundle
        finally:
            self.export_button.disabled = False
            self._export_lock.release()

    # ------------------------------------------------------------------ render loop
    def start(self) -> AppPanel:
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="puu2r-render", daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def frame_rate(self) -> float:
        """Scene updates per second over the last ~2 s."""
        ts = self._frame_times
        if len(ts) < 2:
            return 0.0
        return (len(ts) - 1) / (ts[-1] - ts[0])

    def _loop(self) -> None:
        period = 1.0 / self.fps
        last_steps, last_run, last_traj = -1, -1, -1
        next_plot = next_text = 0.0
        last_text = ("", "")
        while not self._stop.is_set():
            t0 = time.monotonic()
            try:
                snap = self.runner.snapshot()
                forced = self._force.is_set()
                self._force.clear()
                if snap.traj_id != last_traj:
                    self.view.set_path(self.runner.reference_path())
                    last_traj = snap.traj_id
                if snap.run_id != last_run:
                    for v in (self.view, *self.ghosts.values()):
                        v.trace_clear()
                    last_run = snap.run_id
                if self.replay.value:
                    if forced:
                        self._draw_replay(self.replay_time.value)
                elif forced or snap.steps != last_steps:
                    self._draw(snap)
                    last_steps = snap.steps
                if t0 >= next_plot and (not self.replay.value):
                    next_plot = t0 + 1.0 / self.plot_hz
                    if snap.state == "running" or forced:
                        self._update_plots(snap)
                if t0 >= next_text:
                    next_text = t0 + 0.2
                    text = (self._status_md(snap), self._figures_md(snap))
                    if text != last_text:
                        self.status.content, self.figures.content = text
                        last_text = text
                    for level, msg in self.runner.pop_events():
                        if level == "error":
                            self._notify(None, "Simulation", msg, color="red")
            except Exception as exc:  # noqa: BLE001  the render loop must not die either
                text = f"display error: {_message(exc)} (logged; the simulation goes on)"
                if self._gui_error is None or self._gui_error[0] != text:
                    log.exception("render loop error")  # once per distinct error
                    self._notify(None, "Error", text, color="red")
                self._gui_error = (text, time.monotonic())
                try:
                    self.status.content = f"**ERROR**: {_md_text(text)}"
                except Exception:  # noqa: BLE001
                    pass
                last_text = ("", "")
                time.sleep(0.1)
            rest = period - (time.monotonic() - t0)
            if rest > 0:
                self._stop.wait(rest)

    def _points(self, X: np.ndarray) -> Any:
        try:
            return mechanism_points(self.params, X)
        except Exception:  # noqa: BLE001  an unreachable pose (after a stop): keep the last
            return None

    def _draw(self, snap: Snapshot) -> None:
        p = snap.scenarios[0]
        pts, ref_pts = self._points(p.X), self._points(p.ref)
        others = snap.scenarios[1:]
        used = {s.name for s in others}
        ghost_pts = [(self._ghost(s.name), self._points(s.X), s) for s in others]
        with self.server.atomic():
            if pts is not None:
                self.view.update(pts)
                self.view.trace_append(p.X[:3])
            self.view.set_saturation(p.saturated)
            self.view.set_warning(bool({"near singularity", "near stroke limit"}
                                       & set(snap.warnings)) or snap.state == "stopped")
            if ref_pts is not None:
                self.desired.update(ref_pts)
            for g, gp, s in ghost_pts:
                if gp is not None:
                    g.update(gp)
                    g.trace_append(s.X[:3])
                g.set_visible(True)
            for name, g in self.ghosts.items():
                if name not in used:
                    g.set_visible(False)
                    g.trace_clear()
        self.frames += 1
        now = time.monotonic()
        self._frame_times.append(now)
        while self._frame_times and self._frame_times[0] < now - 2.0:
            self._frame_times.pop(0)

    def _draw_replay(self, t: float) -> None:
        poses = self.runner.recorded_poses(t)
        if not poses:
            return
        with self.server.atomic():
            name, X, ref, sat = poses[0]
            pts, ref_pts = self._points(X), self._points(ref)
            if pts is not None:
                self.view.update(pts)
            self.view.set_saturation(sat)
            if ref_pts is not None:
                self.desired.update(ref_pts)
            for name, X, _, _ in poses[1:]:
                gp = self._points(X)
                if gp is not None:
                    self._ghost(name).update(gp)

    @staticmethod
    def _nice(v: float) -> float:
        if not math.isfinite(v) or v <= 0:
            return 1.0
        e = 10 ** math.floor(math.log10(v))
        return next(m * e for m in (1, 2, 5, 10) if m * e >= v)

    def _scales(self, yrange: float) -> dict[str, Any]:
        # x is time relative to now over a fixed window: no rescaling while it scrolls
        return {"x": {"time": False, "auto": False, "range": (-self.plot_seconds, 0.0)},
                "y": {"auto": False, "range": (-yrange, yrange)}}

    def _set_plot(self, h: Any, t: np.ndarray, ys: list[np.ndarray]) -> None:
        finite = np.concatenate([y[np.isfinite(y)] for y in ys]) if ys else np.zeros(1)
        rng = self._plot_range[id(h)]
        if not rng[1] and finite.size:
            peak = float(np.max(np.abs(finite))) * 1.1
            r = rng[0]
            if peak > r or peak < 0.2 * r:  # change the fixed range rarely
                r = self._nice(max(peak, 1e-6))
                if r != rng[0]:
                    rng[0] = r
                    h.scales = self._scales(r)
        # contiguous float64 copies: viser ships the raw buffers (a strided column would not)
        h.data = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (t, *ys))

    def _update_plots(self, snap: Snapshot) -> None:
        pd = self.runner.plot_data(seconds=self.plot_seconds, points=400)
        t = pd["t"]
        if len(t) < 2:
            return
        t = t - snap.t
        order = tuple(pd["order"])
        d0 = pd[order[0]]
        e = d0["error"] * 1e3
        self._set_plot(self.err_plot, t, [e[:, k] for k in range(4)])
        self._set_plot(self.force_plot, t, [d0["tau"][:, k] for k in range(4)])
        self._set_plot(self.obs_plot, t, [d0["F_d"][:, k] for k in range(3)]
                       + [d0["dhat"][:, k] for k in range(3)])
        self._set_plot(self.sw_plot, t, [d0["switching"][:, k] for k in range(4)])
        if len(order) > 1:
            if order != self._cmp_names:
                self._rebuild_cmp_plot(order)
            self._set_plot(self.cmp_plot, t, [np.linalg.norm(pd[n]["error"][:, :3], axis=1) * 1e3
                                              for n in order])
        elif self.cmp_plot is not None:
            self.cmp_plot.remove()
            self.cmp_plot, self._cmp_names = None, ()

    def _rebuild_cmp_plot(self, order: tuple[str, ...]) -> None:
        if self.cmp_plot is not None:
            self.cmp_plot.remove()
        strokes = ["#{:02x}{:02x}{:02x}".format(*REPLAY_COLORS.get(n, (120, 120, 120)))
                   for n in order]
        strokes[0] = "#222222"
        with self._gui_lock, self.run_tab:
            self.cmp_plot = self._uplot("Position error |e| (mm) per controller",
                                        [CONTROLLERS[n].label for n in order], strokes, 1.0)
        self._cmp_names = order

    def _status_md(self, snap: Snapshot) -> str:
        state = snap.status.split(" | ")
        head, warns = state[0], state[1:]
        badge = {"running": "RUNNING", "paused": "PAUSED", "finished": "FINISHED",
                 "stopped": "STOPPED", "error": "ERROR"}[snap.state]
        rest = head[len(snap.state):] if head.startswith(snap.state) else ": " + head
        line = f"**{badge}**{rest}  \nt = {snap.t:.2f} s, speed {snap.speed:g}x, "
        line += f"{CONTROLLERS[snap.controller].label}, {snap.trajectory}"
        if self.replay.value:
            line += " (replay)"
        if warns:
            line += "  \n**Warning:** " + ", ".join(warns)
        err = self._gui_error
        if err is not None and time.monotonic() - err[1] < ERROR_SECONDS:
            line += f"  \n**Error:** {_md_text(err[0])}"
        line += f"  \n<small>cond {snap.condition:.1f}, constraint {snap.constraint:.2f}, " \
                f"stroke margin {snap.min_stroke * 1e3:.0f} mm</small>"
        return line

    def _figures_md(self, snap: Snapshot) -> str:
        rows = ["| | Jc | Jc t>1s | max e xyz mm | max e alpha mrad | chatter N |",
                "|---|---|---|---|---|---|"]
        for s in snap.scenarios:
            f = s.figures
            after = f["jc_after_1s"]
            me = f["max_error_mm"]
            label = s.label + ("" if s.alive else " (stopped)")
            rows.append(f"| {label} | {f['jc'] * 1e3:.3f} | "
                        f"{'-' if after is None else f'{after * 1e3:.3f}'} | "
                        f"{max(me[:3]):.2f} | {me[3]:.1f} | {f['chattering']:.3f} |")
        return "<small>Jc x 1000 (SI: m, rad)</small>\n\n" + "\n".join(rows)


__all__ = ["AppPanel", "SliderSpec", "field_docs", "slider_spec"]
