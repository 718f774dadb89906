"""Trying to break the app's state layer and panel: arbitrary commands and values
(hypothesis), injected faults in callbacks, the simulation step and the render loop,
exports into unwritable or full folders and from hostile labels, and the security rules.

Every property: no crash, no NaN in the recorded history, the simulation thread alive, a
refused input changes nothing and says why.
"""

from __future__ import annotations

import ast
import dataclasses
import errno
import math
import os
import re
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from puu2r_viz.app import main, start_app
from puu2r_viz.app._export import safe_name, write_bundle
from puu2r_viz.app._state import TRAJECTORIES, SimulationRunner, replace_gain
from puu2r_viz.control import CONTROLLERS
from puu2r_viz.sim import HISTORY_FIELDS, DisturbanceConfig, PlantConfig

ROOT = Path(__file__).resolve().parents[1]
NAMES = list(CONTROLLERS)
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
extreme = st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e-12, 1e6, 1e12, 1e300, -1e300,
                           math.nan, math.inf, -math.inf])
value = st.one_of(anything, extreme)
# plausible and hostile poses (m, rad): inside the box, just outside, far outside, NaN
pose = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.6, 0.0),
                 st.floats(-4, 4)) | st.tuples(value, value, value, value)
FAST = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


from app_support import poll  # noqa: E402


def wait_for(cond, timeout: float = 20.0, period: float = 0.02) -> bool:
    return poll(cond, timeout, period)


def assert_history_finite(r: SimulationRunner) -> None:
    for res in r.results():
        for f in HISTORY_FIELDS:
            a = res[f]
            assert np.all(np.isfinite(a)), f"{res.settings.get('controller')}: NaN/inf in {f}"
        assert np.all(np.isfinite(res.t))


# ----------------------------------------------------------------------------- state layer

@pytest.fixture(scope="module")
def runner():
    r = SimulationRunner(playing=False, history_seconds=2.0, trajectory="pick_and_place").start()
    yield r
    r.close()
    assert not r.thread_alive


def _gain_cmd(draw) -> tuple:
    name = draw(st.sampled_from(NAMES))
    cls = CONTROLLERS[name].gains_type
    f = draw(st.sampled_from(dataclasses.fields(cls)))
    axis = draw(st.none() | st.integers(0, 3))
    return ("gain", name, f.name, axis, draw(value | st.floats(-1e4, 1e5)))


command = st.one_of(
    st.builds(lambda v: ("speed", v), value | st.floats(-10, 10)),
    st.builds(lambda k: ("step", k), st.integers(-5, 300)),
    st.composite(lambda draw: _gain_cmd(draw))(),
    st.builds(lambda n: ("controller", n), st.sampled_from(NAMES) | st.text(max_size=8)),
    st.builds(lambda n: ("trajectory", n), st.sampled_from(list(TRAJECTORIES))
              | st.text(max_size=8)),
    st.builds(lambda p: ("target", p), pose),
    st.builds(lambda f, v: ("plant", f, v),
              st.sampled_from(["payload", "mass_mismatch", "viscous", "coulomb", "noise_pos",
                               "noise_vel"]), value | st.floats(-2, 20)),
    st.builds(lambda f, v: ("dist", f, v),
              st.sampled_from(["amplitude", "frequency", "phase", "step", "noise_std",
                               "noise_cutoff", "step_time"]), value | st.floats(-50, 500)),
    st.builds(lambda v, w: ("impulse", v, w), st.tuples(value, value, value, value),
              value | st.floats(1e-4, 0.1)),
    st.builds(lambda on: ("compare", on), st.booleans()),
    st.sampled_from([("reset",), ("play",), ("pause",), ("reset_gains",)]),
)


def _apply(r: SimulationRunner, cmd: tuple) -> None:
    """Run one command; a refused one must raise a clear error and change nothing."""
    kind = cmd[0]
    before = r.settings()
    traj_before = r.trajectory
    try:
        if kind == "speed":
            r.set_speed(cmd[1])
        elif kind == "step":
            r.step(cmd[1])
        elif kind == "gain":
            _, name, fname, axis, v = cmd
            old = r.gains(name)
            new = replace_gain(old, fname, axis, v)
            r.set_gains(new, name)
            assert r.gains(name) is new
            if name in r.scenario_names():
                assert r.running_gains(name) is new  # whole, and what the controller runs
        elif kind == "controller":
            r.set_controller(cmd[1])
        elif kind == "trajectory":
            r.set_trajectory(cmd[1])
        elif kind == "target":
            r.set_target(np.array(cmd[1], dtype=float))
        elif kind == "plant":
            _, f, v = cmd
            old = getattr(r.plant, f)
            r.set_plant(dataclasses.replace(r.plant, **{f: (v,) * 4 if isinstance(old, tuple)
                                                        else v}))
        elif kind == "dist":
            _, f, v = cmd
            old = getattr(r.disturbance, f)
            r.set_disturbance(dataclasses.replace(
                r.disturbance, **{f: (v,) * 4 if isinstance(old, tuple) else v}))
        elif kind == "impulse":
            r.impulse(np.array(cmd[1], dtype=float), cmd[2])
        elif kind == "compare":
            r.set_compare(cmd[1])
        elif kind == "reset":
            r.reset()
        elif kind == "play":
            r.play()
        elif kind == "pause":
            r.pause()
        elif kind == "reset_gains":
            r.reset_gains()
    except (ValueError, TypeError, OverflowError) as exc:  # WorkspaceError is a ValueError
        assert str(exc), f"{cmd}: an error without a message"
        after = r.settings()
        for key in ("gains", "app"):
            a, b = dict(before[key]), dict(after[key])
            if key == "app":
                a.pop("time"), b.pop("time")
            assert a == b, f"{cmd} was refused ({exc}) but changed {key}"
        assert r.trajectory is traj_before, f"{cmd} was refused but changed the reference"
        assert [s["plant"] for s in before["scenarios"]] == \
               [s["plant"] for s in after["scenarios"]]
        assert [s["disturbance"] for s in before["scenarios"]] == \
               [s["disturbance"] for s in after["scenarios"]]


def _fresh(r: SimulationRunner) -> None:
    r.pause()
    r.set_compare(False)
    r.set_controller("aftsmco")
    for name in NAMES:
        r.reset_gains(name)
    r.set_plant(PlantConfig())
    r.set_disturbance(DisturbanceConfig())
    r.set_speed(1.0)
    r.set_trajectory("pick_and_place")
    r.pop_events()


@FAST
@given(st.lists(command, min_size=1, max_size=10))
def test_arbitrary_commands_never_break_the_runner(runner, cmds) -> None:
    r = runner
    _fresh(r)  # every example from the same start: failures reproduce and shrink
    for cmd in cmds:
        _apply(r, cmd)
        assert r.thread_alive
    r.pause()
    r.step(50)
    snap = r.snapshot()
    assert snap.state in ("running", "paused", "finished", "stopped"), snap.status
    assert snap.fault is None, snap.fault
    if snap.state == "stopped":
        assert any(s.stop is not None and s.stop.message for s in snap.scenarios)
    assert_history_finite(r)
    assert math.isfinite(snap.condition) or snap.state == "stopped"
    # whatever happened, a reset with sane settings runs again (absurd but finite plant or
    # disturbance values, e.g. a 1e300 N amplitude, are accepted and stop the run at once)
    r.set_plant(PlantConfig())
    r.set_disturbance(DisturbanceConfig())
    r.set_compare(False)
    r.reset_gains()
    r.set_trajectory("pick_and_place")
    r.step(20)
    assert r.snapshot().state in ("running", "paused")


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(NAMES), st.sampled_from(list(TRAJECTORIES)),
                          st.booleans()), min_size=2, max_size=12))
def test_rapid_switching_while_the_thread_runs(cmds) -> None:
    with SimulationRunner(controller="pid", speed=4.0, history_seconds=1.0) as r:
        for name, traj, compare in cmds:
            r.set_controller(name)
            try:
                r.set_trajectory(traj)
            except ValueError:  # 'hold'/'target' of a stopped pose may be unreachable
                pass
            if compare:
                r.set_compare(not r.compare)
            assert r.thread_alive
        r.pause()
        time.sleep(0.02)
        assert r.snapshot().fault is None
        assert_history_finite(r)


# ----------------------------------------------------------------------------- faults

def test_exception_in_the_simulation_step_is_shown_and_survived(caplog) -> None:
    with SimulationRunner(controller="pid") as r:
        assert wait_for(lambda: r.snapshot().t > 0.05)
        sim = r.call_locked(lambda: r._primary.sim)
        orig = sim.step

        def broken(*a, **k):
            raise RuntimeError("injected step fault")

        sim.step = broken
        assert wait_for(lambda: r.snapshot().state == "error")
        snap = r.snapshot()
        assert "injected step fault" in snap.status and "injected step fault" in snap.fault
        assert r.thread_alive
        assert any("simulation step failed" in rec.getMessage() for rec in caplog.records)
        assert any("injected" in text for _, text in r.pop_events())
        sim.step = orig
        r.reset()
        r.play()
        t0 = r.snapshot().t
        assert wait_for(lambda: r.snapshot().t > t0 + 0.05)
        assert r.snapshot().state == "running"
        assert_history_finite(r)


def test_controller_exception_stops_the_run_with_a_reason() -> None:
    with SimulationRunner(controller="smc") as r:
        assert wait_for(lambda: r.snapshot().t > 0.05)
        ctrl = r.call_locked(lambda: r._primary.sim.controller)
        orig = ctrl.step
        ctrl.step = lambda *a, **k: (_ for _ in ()).throw(ZeroDivisionError("injected"))
        assert wait_for(lambda: r.snapshot().state in ("stopped", "error"))
        snap = r.snapshot()
        assert r.thread_alive and snap.status, snap
        ctrl.step = orig
        r.reset()
        r.play()
        assert wait_for(lambda: r.snapshot().state == "running" and r.snapshot().t > 0.05)
        assert_history_finite(r)


# ----------------------------------------------------------------------------- the panel

class Recorder:
    """Collects the panel's notifications (there is no client in these tests)."""

    def __init__(self, panel):
        self.notes: list[tuple[str, str]] = []
        self._orig = panel._notify
        panel._notify = self

    def __call__(self, event, title, body, color=None):
        self.notes.append((title, body))
        self._orig(event, title, body, color)

    def take(self) -> list[tuple[str, str]]:
        out, self.notes = self.notes, []
        return out


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = start_app("127.0.0.1", 0, export_dir=tmp_path_factory.mktemp("exports"),
                  fps=20.0, controller="pid", history_seconds=2.0)
    a.rec = Recorder(a.panel)
    yield a
    a.close()
    assert not a.runner.thread_alive


def _sliders(p) -> dict[str, object]:
    hs = {"speed": p.speed, "payload": p.payload, "mismatch": p.mismatch,
          "noise_pos": p.noise_pos, "noise_vel": p.noise_vel, "impulse": p.impulse_size}
    hs.update({f"amp{k}": h for k, h in enumerate(p.amp)})
    hs.update({f"freq{k}": h for k, h in enumerate(p.freq)})
    return hs


def _state_of(r) -> tuple:
    return (r.speed, r.plant, r.disturbance, r.gains(), r.controller, r.trajectory_name)


slider_value = st.one_of(value, st.floats(-200, 200))
panel_action = st.one_of(
    st.tuples(st.just("slider"), st.sampled_from(["speed", "payload", "mismatch", "noise_pos",
                                                  "noise_vel", "impulse", "amp0", "amp3",
                                                  "freq1", "freq3"]), slider_value),
    st.tuples(st.just("gain"), st.integers(0, 50), slider_value),
    st.tuples(st.just("dropdown"), st.sampled_from(["controller", "trajectory"]),
              st.text(max_size=12) | st.just("valid")),
    st.tuples(st.just("buttons"), st.sampled_from(["run", "dist", "impulse"]),
              st.text(max_size=6) | st.just("valid")),
    st.tuples(st.just("gizmo"), pose),
    st.tuples(st.just("replay_time"), slider_value),
    st.tuples(st.just("checkbox"), st.sampled_from(["compare", "loop", "replay"]), st.booleans()),
    st.tuples(st.just("reset_gains"), st.just(None)),
)


def _inside(v: float, h) -> bool:
    tol = 1e-9 * max(1.0, abs(h.min), abs(h.max))  # rounding overshoots are clamped
    return math.isfinite(v) and h.min - tol <= v <= h.max + tol


def _do(p, action, data) -> bool:
    """Perform a GUI action the way viser does (assigning the handle's value runs the
    callback); returns whether the input was within the control's range."""
    kind = action[0]
    if kind == "slider":
        h = _sliders(p)[action[1]]
        v = action[2]
        h.value = v
        return _inside(v, h)
    if kind == "gain":
        keys = sorted(p.gain_inputs, key=str)
        h = p.gain_inputs[keys[action[1] % len(keys)]]
        v = action[2]
        if isinstance(h.value, bool):
            h.value = not h.value
            return True
        h.value = v
        return _inside(v, h)
    if kind == "dropdown":
        h = p.controller if action[1] == "controller" else p.trajectory
        v = data.draw(st.sampled_from(h.options)) if action[2] == "valid" else action[2]
        h.value = v
        return v in h.options
    if kind == "buttons":
        h = {"run": p.run_buttons, "dist": p.dist_buttons, "impulse": p.impulse_buttons}[
            action[1]]
        v = data.draw(st.sampled_from(h.options)) if action[2] == "valid" else action[2]
        h.value = v  # a click
        return v in h.options
    if kind == "gizmo":
        p.gizmo.position = action[1][:3]
        p._cb(p._on_target)(None)
        return True
    if kind == "checkbox":
        getattr(p, action[1]).value = action[2]
        return True
    if kind == "reset_gains":
        p.reset_gains.value = True  # a click
        return True
    if kind == "replay_time":
        p.replay_time.value = action[1]
        return _inside(action[1], p.replay_time)
    raise AssertionError(kind)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(panel_action, min_size=1, max_size=8), st.data())
def test_arbitrary_gui_input_is_applied_or_refused_whole(app, actions, data) -> None:
    p, r, rec = app.panel, app.runner, app.rec
    for action in actions:
        rec.take()
        before = _state_of(r)
        in_range = _do(p, action, data)
        notes = rec.take()
        assert not [n for n in notes if n[0] == "Error"], (action, notes)
        if action[0] == "checkbox" and action[1] == "replay" and notes:
            assert notes[0][1] == "nothing recorded yet"  # right after a reset
        if not in_range:
            assert any(t == "Refused" and b for t, b in notes), (action, notes)
            after = _state_of(r)
            assert after == before, f"{action} refused but changed the state"
        for name, h in _sliders(p).items():  # no control is left showing a refused value
            assert math.isfinite(h.value) and h.min <= h.value <= h.max, (name, h.value)
        for h in p.gain_inputs.values():
            if not isinstance(h.value, bool):
                assert math.isfinite(h.value) and h.min <= h.value <= h.max
        assert r.thread_alive and p._thread.is_alive()
    # the panel and the runner agree, and the recorded data is clean
    assert p.controller.value.endswith(f"({r.controller})")
    assert p.trajectory.value == TRAJECTORIES[r.trajectory_name]
    assert p.payload.value == pytest.approx(r.plant.payload)
    assert r.speed == pytest.approx(p.speed.value) or p.speed.value > 4.0
    assert r.snapshot().fault is None
    assert_history_finite(r)
    p.replay.value = False
    r.reset()


def test_a_stale_gain_slider_does_not_touch_the_new_controller(app) -> None:
    """Client A moves a PID slider while client B has switched to CTC (both have kp)."""
    import functools

    p, r, rec = app.panel, app.runner, app.rec
    p.controller.value = next(o for o in p.controller.options if o.endswith("(pid)"))
    stale = p._cb(functools.partial(p._on_gain, "pid", "kp", 0))
    p.controller.value = next(o for o in p.controller.options if o.endswith("(ctc)"))
    before = r.gains("ctc")
    p.gain_inputs[("kp", 0)]._impl.value = 0.5  # what the stale slider would read
    rec.take()
    stale(None)
    notes = rec.take()
    assert notes and notes[0][0] == "Refused" and "no longer shown" in notes[0][1]
    assert r.gains("ctc") is before and r.running_gains() is before
    p._sync_gain_inputs(r.gains())


def test_gui_callback_exception_is_logged_and_shown(app, caplog) -> None:
    p, r, rec = app.panel, app.runner, app.rec
    rec.take()
    orig = r.set_speed
    r.set_speed = lambda v: (_ for _ in ()).throw(
        RuntimeError("injected GUI fault <img src=x onerror=alert(1)>"))
    try:
        p.speed.value = 2.0
    finally:
        r.set_speed = orig
    notes = rec.take()
    assert notes and notes[0][0] == "Error" and "injected GUI fault" in notes[0][1]
    assert any("GUI callback" in rec_.getMessage() and rec_.exc_info for rec_ in caplog.records)
    assert p.speed.value == pytest.approx(r.speed)  # put back to what runs
    assert wait_for(lambda: "injected GUI fault" in p.status.content)
    assert "<img" not in p.status.content  # shown as text to every client, never as HTML
    assert r.thread_alive and p._thread.is_alive()
    p._gui_error = None


def test_render_loop_exception_is_shown_and_survived(app) -> None:
    p, r, rec = app.panel, app.runner, app.rec
    r.play()
    rec.take()
    orig = p._draw
    p._draw = lambda snap: (_ for _ in ()).throw(RuntimeError("injected render fault"))
    try:
        assert wait_for(lambda: "injected render fault" in p.status.content)
        assert any("injected render fault" in b for _, b in rec.notes)
    finally:
        p._draw = orig
    frames = p.frames
    assert wait_for(lambda: p.frames > frames + 3)  # it draws again
    assert p._thread.is_alive() and r.thread_alive
    assert len([n for n in rec.take() if "render fault" in n[1]]) == 1  # notified once
    p._gui_error = None


def test_simulation_fault_reaches_the_page_status(app) -> None:
    p, r = app.panel, app.runner
    r.play()
    sim = r.call_locked(lambda: r._primary.sim)
    sim.step = lambda *a, **k: (_ for _ in ()).throw(RuntimeError("injected sim fault"))
    try:
        assert wait_for(lambda: "ERROR" in p.status.content
                        and "injected sim fault" in p.status.content)
        assert any("injected sim fault" in b for _, b in app.rec.take())
    finally:
        del sim.step
    p.run_buttons.value = "Reset"
    p.run_buttons.value = "Play"
    assert wait_for(lambda: r.snapshot().state == "running")
    assert wait_for(lambda: "RUNNING" in p.status.content)


# ----------------------------------------------------------------------------- exports

class Click:
    client = None


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_safe_name_is_a_plain_file_name(text) -> None:
    name = safe_name(text)
    assert re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,63}", name), name
    assert ".." not in name.split("-") and "/" not in name and not name.startswith(".")


@settings(max_examples=20, deadline=None)
@given(st.sampled_from(["../../etc/passwd", "/etc/cron.d/x", "..", ".", "a/../../b",
                        "..\\..\\win", "\x00nul", "~/.ssh/id", "CON", " ", "-rf"])
       | st.text(max_size=20))
def test_bundle_names_stay_inside_the_export_folder(tmp_path_factory, label) -> None:
    out = tmp_path_factory.mktemp("ex")
    r = _small_run()
    b = write_bundle(out, r.results(), ["../../x"], r.settings(), r.params, make_replay=False,
                     stamp=label)
    assert b.folder.resolve().parent == out.resolve() and b.zip_path.parent == out
    for f in b.files:
        assert (b.folder / f).resolve().parent == b.folder.resolve()
    with zipfile.ZipFile(b.zip_path) as zf:
        for n in zf.namelist():
            assert not n.startswith("/") and ".." not in n.split("/")
    assert sorted(os.listdir(out)) == sorted([b.folder.name, b.zip_path.name])


_RUN: list[SimulationRunner] = []


def _small_run() -> SimulationRunner:
    if not _RUN:
        r = SimulationRunner(playing=False, controller="pid", history_seconds=1.0)
        r.step(300)
        _RUN.append(r)
    return _RUN[0]


def test_export_label_from_the_page_cannot_escape(app) -> None:
    p = app.panel
    p.export_label.value = "../../../tmp/evil name"
    p.export_button.value = True  # a click (viser runs the callback)
    assert wait_for(lambda: p.last_export is not None, 60)
    b = p.last_export
    assert b.folder.parent == p.export_dir and b.folder.name.endswith("-tmp-evil-name")
    assert not Path("/tmp/evil name").exists()
    p.export_label.value = ""


def _no_leftovers(folder: Path, before: set[str]) -> None:
    assert set(os.listdir(folder)) == before, "something was left behind"


def test_export_to_an_unwritable_folder_is_a_message_and_the_run_goes_on(app, tmp_path) -> None:
    p, r, rec = app.panel, app.runner, app.rec
    r.play()
    old = p.export_dir
    try:
        # not a folder at all (root ignores permission bits, so this one works for everyone)
        blocker = tmp_path / "file"
        blocker.write_text("x")
        p.export_dir = blocker / "exports"
        rec.take()
        p._cb(p._on_export)(Click())
        notes = rec.take()
        assert notes and notes[0][0] == "Refused" and "cannot write the export" in notes[0][1]
        if os.geteuid() != 0:  # a read-only folder (as root, writes would succeed)
            ro = tmp_path / "ro"
            ro.mkdir()
            ro.chmod(0o555)
            p.export_dir = ro
            p._cb(p._on_export)(Click())
            notes = rec.take()
            assert notes and "cannot write the export" in notes[0][1], notes
            _no_leftovers(ro, set())
        t0 = r.snapshot().t
        assert wait_for(lambda: r.snapshot().t > t0 + 0.05 or r.snapshot().run_id > 0)
        assert r.thread_alive and not p.export_button.disabled
    finally:
        p.export_dir = old


def test_read_only_folder_by_permission_error(app, tmp_path, monkeypatch) -> None:
    """What a read-only folder does to a non-root user: EACCES on creating the bundle."""
    import tempfile

    p, rec = app.panel, app.rec
    old = p.export_dir
    p.export_dir = tmp_path
    try:
        def denied(*a, **k):
            raise PermissionError(errno.EACCES, "Permission denied")

        monkeypatch.setattr(tempfile, "mkdtemp", denied)
        rec.take()
        p._cb(p._on_export)(Click())
        notes = rec.take()
        assert notes[0][0] == "Refused" and "Permission denied" in notes[0][1]
        _no_leftovers(tmp_path, set())
    finally:
        p.export_dir = old


@pytest.mark.parametrize("where", ["png", "zip", "rename"])
def test_full_disk_leaves_nothing_half_written(app, tmp_path, monkeypatch, where) -> None:
    p, r, rec = app.panel, app.runner, app.rec
    r.play()
    old_dir = p.export_dir
    p.export_dir = tmp_path
    full = OSError(errno.ENOSPC, "No space left on device")

    def raise_full(*a, **k):
        raise full

    if where == "png":
        monkeypatch.setattr(Path, "write_bytes", raise_full)
    elif where == "zip":
        monkeypatch.setattr(zipfile.ZipFile, "write", raise_full)
    else:
        real = os.rename
        monkeypatch.setattr(os, "rename", lambda a, b: raise_full() if ".tmp" in str(a)
                            else real(a, b))
    try:
        rec.take()
        p._cb(p._on_export)(Click())
        notes = rec.take()
        assert notes and notes[0][0] == "Refused" and "No space left" in notes[0][1], notes
        _no_leftovers(tmp_path, set())
        monkeypatch.undo()
        # the disk has room again: the next export works and the run went on
        t0 = r.snapshot().steps
        assert wait_for(lambda: r.snapshot().steps != t0)
        b = p.export(None)
        assert b.folder.exists() and b.zip_path.exists()
        assert sorted(os.listdir(tmp_path)) == sorted([b.folder.name, b.zip_path.name])
    finally:
        p.export_dir = old_dir
    assert r.thread_alive


def test_one_export_at_a_time(app) -> None:
    p = app.panel
    assert p._export_lock.acquire()
    try:
        with pytest.raises(ValueError, match="already"):
            p.export(None)
    finally:
        p._export_lock.release()


# ----------------------------------------------------------------------------- security

def test_default_binding_is_loopback(app) -> None:
    assert app.host == "127.0.0.1"
    import socket

    # the port answers on loopback ...
    with socket.create_connection(("127.0.0.1", app.port), timeout=5):
        pass
    # ... and the listening sockets are bound to loopback only
    listening = Path("/proc/net/tcp").read_text().splitlines()[1:]
    ports = {int(line.split()[1].split(":")[1], 16): line.split()[1].split(":")[0]
             for line in listening if line.split()[3] == "0A"}
    assert ports.get(app.port) == "0100007F", ports.get(app.port)


def test_non_loopback_host_warns(capsys, caplog) -> None:
    assert main(["--host", "0.0.0.0", "--port", "0", "--run-for", "0"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "0.0.0.0" in err and "anyone" in err
    assert any(rec.levelname == "WARNING" and "no authentication" in rec.getMessage()
               for rec in caplog.records)  # start_app warns too (library use)
    assert main(["--port", "0", "--run-for", "0"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_no_eval_exec_or_uploads_in_the_package() -> None:
    """No eval/exec/compile/__import__ of anything, and no upload widget: nothing from the
    browser reaches the interpreter or the file system (except the sanitised export)."""
    bad = []
    for path in (ROOT / "puu2r_viz").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.id if isinstance(f, ast.Name) else getattr(f, "attr", "")
                builtin = isinstance(f, ast.Name) and name in ("eval", "exec", "compile",
                                                               "__import__")
                if builtin or name in ("add_upload_button", "literal_eval", "system", "popen"):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} {name}")
    assert not bad, bad
    # the app writes files only in _export (under export_dir)
    for path in (ROOT / "puu2r_viz" / "app").glob("*.py"):
        if path.name == "_export.py":
            continue
        text = path.read_text()
        assert not re.search(r"\.write_(text|bytes)\(|open\([^)]*['\"]w", text), path


# ----------------------------------------------------------------------------- lower layers

def test_a_long_held_move_is_checked_to_its_end() -> None:
    """Found here: a held move longer than the 10 s check horizon was checked only for
    10 s, so a far target was accepted and a later reset failed (sim fix)."""
    from puu2r_viz.model import MechanismParams, WorkspaceError
    from puu2r_viz.sim import check_trajectory, point_to_point

    P = MechanismParams()
    far = point_to_point(P.home_pose, np.array([3.0, 0.0, 2.0, 0.0]), start_time=0.02,
                         hold=True)
    assert sum(far.durations) > 10
    with pytest.raises(WorkspaceError):
        check_trajectory(P, far)
    huge = point_to_point(P.home_pose, np.array([1e6, 1e6, 1e6, 0.0]), hold=True)
    with pytest.raises(WorkspaceError):  # bounded samples, not 25 GiB
        check_trajectory(P, huge)


def test_an_impulse_with_an_infinite_force_is_refused() -> None:
    """Found here: 1e300 N s over 1e-66 s gave an infinite F_d in the history (sim fix)."""
    from puu2r_viz.sim import Disturbance

    d = Disturbance(DisturbanceConfig())
    with pytest.raises(ValueError, match="finite"):
        d.add_impulse(0.0, np.array([0.0, 1e300, 0.0, 0.0]), 1e-66)
    r = SimulationRunner(playing=False)
    for width in (0.0, 1e-66, math.nan, 5.0):
        with pytest.raises(ValueError, match="width"):
            r.impulse(np.ones(4), width)


def test_absurd_velocity_noise_stops_with_a_finite_history() -> None:
    """Found here: 1.8e100 m/s of velocity noise made AFTSMCO's force non-finite; the run
    stopped, but its last recorded row held NaN diagnostics (sim fix)."""
    r = SimulationRunner(playing=False, controller="aftsmco", trajectory="pick_and_place",
                         disturbance=DisturbanceConfig(), history_seconds=2.0)
    r.set_plant(PlantConfig(noise_vel=(1.8124289100127386e100,) * 4))
    r.step(200)  # each scenario's own noise stream (issue 10): it stops at 71 ms now
    snap = r.snapshot()
    assert snap.state == "stopped" and snap.scenarios[0].stop is not None
    assert_history_finite(r)
