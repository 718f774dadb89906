"""Values over the websocket, as a page sends them (with and without the page's reporter,
``app/panel/_reporter.js``): a slider's track is taken when it arrives, a drag coalesced
to its newest value; a typed number when the person is done (Enter, leaving the box, or a
pause after the last key that follows the client's measured pace), never a prefix at a
person's pace; at slow key delivery the box and what runs agree once the person stops; a
refused value is quoted and stays in its box until the person leaves it; every view of a
value follows it."""

from __future__ import annotations

import time
from types import SimpleNamespace

import pytest
from app_support import WsClient, wait_for

from puu2r_viz.app._following import trajectory_label
from puu2r_viz.app.panel._plant import DELAY, HARDWARE
from puu2r_viz.app.panel._typing import PACE_FACTOR, SETTLE_SECONDS, TypedInput

LONG = 600.0
"""A typing pause no test waits for: a value taken within a test's deadline was not held
for a pause."""


@pytest.fixture(scope="module")
def app(app_server):
    return app_server(fps=20.0, controller="pid", trajectory="pick_and_place")


@pytest.fixture
def notes(app, monkeypatch) -> list[str]:
    out: list[str] = []
    monkeypatch.setattr(app.panel.ctx, "notify",
                        lambda ev, title, body, color=None: out.append(f"{title}: {body}"))
    return out


@pytest.fixture
def client(app):
    c = WsClient(app.port)
    assert wait_for(lambda: len(app.server.get_clients()) >= 1)
    yield c
    c.close()
    assert wait_for(lambda: not app.panel.ctx.pending())


@pytest.fixture
def speed_calls(app, monkeypatch) -> list[float]:
    r = app.runner
    r.set_speed(1.0)
    calls: list[float] = []
    real = r.set_speed
    monkeypatch.setattr(r, "set_speed", lambda v: (calls.append(v), real(v))[1])
    return calls


def _keys(client: WsClient, handle, values, gap: float, reporter: bool = True) -> None:
    """What the page sends per key (``values``; None: a key that sends no number, '.'),
    ``gap`` s apart (the input under test, not a wait); without the reporter, a '.'
    repeats the number and nothing else is sent."""
    for k, v in enumerate(values):
        if k:
            time.sleep(gap)
        if reporter:
            client.key(handle, v)
        else:
            client.send_value(handle, values[k - 1] if v is None else v)


# ---------------------------------------------------------------------- the track
def test_a_track_click_is_taken_without_a_typing_pause(app, client, speed_calls,
                                                       monkeypatch) -> None:
    monkeypatch.setattr(app.panel.ctx.typing, "settle_seconds", LONG)
    speed = app.panel["run"].speed
    client.track(speed, 2.7)
    assert wait_for(lambda: app.runner.snapshot().speed == 2.7)
    assert speed_calls == [2.7]


def test_a_drag_lands_on_its_newest_value(app, client, speed_calls, monkeypatch) -> None:
    monkeypatch.setattr(app.panel.ctx.typing, "settle_seconds", LONG)
    speed = app.panel["run"].speed
    values = [round(1.0 + 0.1 * k, 1) for k in range(30)]
    for v in values:
        client.track(speed, v)
    assert wait_for(lambda: app.runner.snapshot().speed == values[-1])
    assert wait_for(lambda: not app.panel.ctx.pending(speed))
    assert app.runner.snapshot().speed == values[-1] and speed.value == values[-1]
    assert speed_calls[-1] == values[-1] and len(speed_calls) <= len(values)
    assert all(v in values for v in speed_calls)


# ---------------------------------------------------------------------- typed numbers
def test_enter_takes_a_typed_number_at_once_and_exactly(app, client, speed_calls,
                                                        monkeypatch) -> None:
    monkeypatch.setattr(app.panel.ctx.typing, "settle_seconds", LONG)
    speed = app.panel["run"].speed
    assert speed.precision >= 2  # the box takes 1.25 (viser drops keys past its precision)
    _keys(client, speed, (1.0, None, 1.2, 1.25), 0.05)
    client.report(f"c {speed._impl.uuid} 1.25")
    assert wait_for(lambda: app.runner.snapshot().speed == 1.25)
    assert speed_calls == [1.25] and speed.value == 1.25


def test_a_commit_ahead_of_its_value_takes_the_value_not_the_prefix(
        app, client, speed_calls, monkeypatch) -> None:
    """Enter while the last key's value is still in the page's 50 ms throttle."""
    monkeypatch.setattr(app.panel.ctx.typing, "settle_seconds", LONG)
    speed = app.panel["run"].speed
    _keys(client, speed, (2.0, None, None), 0.05)  # '2', '.', '5': its value not sent yet
    client.report(f"c {speed._impl.uuid} 2.5")
    assert wait_for(lambda: app.panel.ctx.pending(speed))
    client.report(f"v {speed._impl.uuid} box")
    client.send_value(speed, 2.5)
    assert wait_for(lambda: app.runner.snapshot().speed == 2.5)
    assert speed_calls == [2.5]


@pytest.mark.parametrize("gap", [0.3, 0.5])
def test_typed_at_a_persons_pace_lands_whole(app, client, speed_calls, gap) -> None:
    """Without the page's reporter: the server's own pause after the last value."""
    speed = app.panel["run"].speed
    _keys(client, speed, (2.0, None, 2.5), gap, reporter=False)
    assert wait_for(lambda: app.runner.snapshot().speed == 2.5)
    assert speed_calls == [2.5] and speed.value == 2.5  # never 2


@pytest.mark.parametrize("gap", [0.3, 1.5])
def test_the_page_says_when_its_pause_ended(app, client, speed_calls, gap) -> None:
    """With the reporter the page times the pause: keys that reach the server further
    apart than the pause (1.5 s: a starved server's event loop, a page's queued keys) run
    no prefix; the page's report of the pause's end takes the number."""
    speed = app.panel["run"].speed
    _keys(client, speed, (2.0, None, 2.5), gap)
    assert wait_for(lambda: speed.value == 2.5)
    assert not wait_for(lambda: speed_calls, timeout=SETTLE_SECONDS + 0.5)  # the page's say
    client.settle(speed, "2.5")
    assert wait_for(lambda: app.runner.snapshot().speed == 2.5)
    assert speed_calls == [2.5]


def test_a_shorter_pause_than_the_servers_is_not_believed(app, client, speed_calls,
                                                         monkeypatch) -> None:
    monkeypatch.setattr(app.panel.ctx.typing, "settle_seconds", LONG)
    speed = app.panel["run"].speed
    _keys(client, speed, (2.0,), 0.0)
    client.settle(speed, "2", pause=SETTLE_SECONDS)  # the server's pause is longer
    assert not wait_for(lambda: speed_calls, timeout=SETTLE_SECONDS + 0.5)
    client.report(f"c {speed._impl.uuid} 2")
    assert wait_for(lambda: app.runner.snapshot().speed == 2.0)
    assert speed_calls == [2.0]


def test_a_page_silent_on_its_pause_is_taken_after_the_fallback(app, client, speed_calls,
                                                                monkeypatch) -> None:
    from puu2r_viz.app.panel import _typing

    monkeypatch.setattr(_typing, "SETTLE_MAX", 1.0)  # the fallback: 1 + PAGE_GRACE s
    speed = app.panel["run"].speed
    t0 = time.monotonic()
    _keys(client, speed, (3.0,), 0.0)
    assert wait_for(lambda: app.runner.snapshot().speed == 3.0, timeout=30)
    assert time.monotonic() - t0 >= 1.0 + _typing.PAGE_GRACE - 0.1
    assert speed_calls == [3.0]


def test_slow_key_delivery_ends_agreeing_and_its_pace_is_learnt(app, client,
                                                                speed_calls) -> None:
    """Without the reporter, keys 1.8 s apart from a page not seen before: once the keys
    stop, the box and the runner agree; the page's pace is measured then, so its next
    number waits for it (with the reporter the page measures its own pace)."""
    speed = app.panel["run"].speed
    _keys(client, speed, (2.0, None, 2.5), 1.8, reporter=False)
    assert wait_for(lambda: app.runner.snapshot().speed == 2.5 and speed.value == 2.5)
    assert wait_for(lambda: not app.panel.ctx.pending(speed))
    del speed_calls[:]
    _keys(client, speed, (3.0, None, 3.5), 1.8, reporter=False)
    assert wait_for(lambda: app.runner.snapshot().speed == 3.5)
    assert speed_calls == [3.5] and speed.value == 3.5


def _box(uuid: str, value: float) -> SimpleNamespace:
    return SimpleNamespace(_impl=SimpleNamespace(uuid=uuid), value=value, update_timestamp=0.0)


def test_the_pause_follows_each_clients_measured_pace() -> None:
    """The rule itself: a page whose keys arrive 1.8 s apart waits 1.6 x 1.8 s after its
    last key; a page typing 0.4 s apart meanwhile keeps the short pause."""
    t = TypedInput()
    for k in range(6):
        t.report("slow", "k A", now=100.0 + 1.8 * k)
        t.report("fast", "k B", now=100.0 + 0.4 * k)
    assert t.pauses("slow", _box("A", 1.0))[1] == pytest.approx(PACE_FACTOR * 1.8)
    assert t.pauses("fast", _box("B", 1.0))[1] == pytest.approx(SETTLE_SECONDS)
    assert t.pauses("new", _box("C", 1.0))[1] == pytest.approx(SETTLE_SECONDS)
    t.report("fast", "c B 2.5", now=103.0)
    assert t.pauses("fast", _box("B", 2.5))[3] == "commit"
    assert t.pauses("fast", _box("B", 2.0))[3] == ""  # its value has not arrived yet
    t.report("slow", "l A", now=111.0)
    assert t.pauses("slow", _box("A", 1.0))[3] == "empty"


def test_refused_on_enter_is_quoted_and_stays_until_the_box_is_left(app, client,
                                                                     notes) -> None:
    g, r = app.panel["geometry"], app.runner
    w, good = g.inputs["W"], r.params
    try:
        client.key(w, 3.0)  # '3' of '300', and Enter
        client.report(f"c {w._impl.uuid} 3")
        assert wait_for(lambda: notes)
        assert "typed 3 in W" in notes[0] and "3.0" not in notes[0], notes
        assert r.params is good and w.value == 3.0  # what was typed stays in the box
        client.report(f"c {w._impl.uuid} 3")  # the person leaves the box
        assert wait_for(lambda: w.value == pytest.approx(good.W * 1e3))
        assert len(notes) == 1 and r.params is good
    finally:
        r.set_params(good)


def test_the_clamp_viser_sends_after_the_box_is_left_is_never_taken(app, client, notes,
                                                                    monkeypatch) -> None:
    """viser's box clamps an out-of-range number on blur and sends it: after '3' (of a
    100-500 mm range), Enter and Tab, the page sends 100; the reporter marks it 'left'."""
    from puu2r_viz.app.panel import _typing

    monkeypatch.setattr(_typing, "SETTLE_MAX", 0.5)  # the server's fallback pause: 0.5 s
    monkeypatch.setattr(_typing, "PAGE_GRACE", 0.0)
    g, r = app.panel["geometry"], app.runner
    w, good = g.inputs["W"], r.params
    low = float(w.min)
    assert low > 3.0 and low * 1e-3 != good.W
    try:
        client.key(w, 3.0)
        client.report(f"c {w._impl.uuid} 3")  # Enter: refused, quoted
        assert wait_for(lambda: notes)
        client.report(f"c {w._impl.uuid} 3")  # the person leaves the box
        client.report(f"v {w._impl.uuid} left")
        client.send_value(w, low)  # viser's clamp
        assert wait_for(lambda: w.value == pytest.approx(good.W * 1e3))
        # never tried: neither taken nor refused (100 mm would be refused, a singular cycle)
        assert not wait_for(lambda: len(notes) > 1 or r.params is not good, timeout=3.0), notes
    finally:
        r.set_params(good)


def test_refused_without_the_reporter_waits_then_the_box_shows_what_runs(
        app, client, notes, monkeypatch) -> None:
    monkeypatch.setattr(app.panel.ctx.typing, "restore_seconds", 3.0)
    g, r = app.panel["geometry"], app.runner
    w, l_box, good = g.inputs["W"], g.inputs["L"], r.params
    try:
        client.send_value(w, 3.0)
        assert wait_for(lambda: notes)
        assert "typed 3 in W" in notes[0] and r.params is good
        _keys(client, l_box, (6.0, 60.0, 600.0), 0.1, reporter=False)  # another box works
        assert wait_for(lambda: r.params.L == pytest.approx(0.6))
        assert r.params.W == good.W and len(notes) == 1, notes
        assert wait_for(lambda: w.value == pytest.approx(good.W * 1e3))
    finally:
        r.set_params(good)


def test_typing_on_after_a_long_pause_lands(app, client, notes) -> None:
    """A prefix that stood long enough is refused (quoted) but not put back: the rest of
    the number, typed into the same box, lands whole."""
    g, r = app.panel["geometry"], app.runner
    w, good = g.inputs["W"], r.params
    try:
        client.send_value(w, 3.0)
        assert wait_for(lambda: notes)
        assert w.value == 3.0
        _keys(client, w, (30.0, 300.0), 0.3, reporter=False)
        assert wait_for(lambda: r.params.W == pytest.approx(0.3))
        assert w.value == 300.0 and len(notes) == 1, notes
    finally:
        r.set_params(good)


def test_a_fraction_in_a_whole_number_field_is_refused_with_its_step(app, client,
                                                                     notes) -> None:
    plant = app.panel["plant"]
    delay = plant.hardware[HARDWARE.index(DELAY)]
    app.runner.set_trajectory("experiment1")  # no cycle to plan again for the plant
    before = app.runner.snapshot().plant
    client.key(delay, 2.5)
    client.report(f"c {delay._impl.uuid} 2.5")
    assert wait_for(lambda: notes)
    assert "not a whole number (steps of 1)" in notes[0], notes
    assert app.runner.snapshot().plant == before
    client.key(delay, 2.0)
    client.report(f"c {delay._impl.uuid} 2")
    assert wait_for(lambda: app.runner.snapshot().plant.delay_steps == 2), notes
    app.runner.set_plant(before)
    app.runner.set_trajectory("pick_and_place")


# ---------------------------------------------------------------------- one source per value
def test_every_view_of_the_payload_and_the_trajectory_follows_it(app, client) -> None:
    r = app.runner
    plant0 = r.snapshot().plant
    cycle, run, plant = app.panel["cycle"], app.panel["run"], app.panel["plant"]
    try:
        client.track(plant.payload, 1.5)  # the Plant tab's payload ...
        assert wait_for(lambda: r.snapshot().plant.payload == 1.5)
        assert wait_for(lambda: cycle.inputs["payload"].value == 1.5)  # ... is the Cycle's
        r.set_trajectory("experiment1")
        assert wait_for(lambda: run.trajectory.value == trajectory_label("experiment1"))
        client.track(cycle.inputs["dwell"], 60.0)  # the Cycle tab runs its cycle ...
        assert wait_for(lambda: r.snapshot().cycle is not None
                        and r.snapshot().cycle.spec.dwell == pytest.approx(0.06))
        want = trajectory_label(r.snapshot().trajectory)
        assert want != trajectory_label("experiment1")
        assert wait_for(lambda: run.trajectory.value == want)  # ... and the Run tab says so
        client.track(cycle.inputs["payload"], 0.5)
        assert wait_for(lambda: plant.payload.value == 0.5)
    finally:
        r.set_plant(plant0)
        r.set_trajectory("pick_and_place")
