"""Typed numbers over the websocket, with the app's default pauses: what a page sends while
a person types (every key, '.' repeating the number, keys 0.1 s to 3 s apart) is taken
whole, never a prefix; a refused value is quoted, stays in its box while the person may
still be typing, and the box shows what runs once the person has left it."""

from __future__ import annotations

import time

import pytest
from app_support import WsClient, wait_for

from puu2r_viz.app.panel._typing import FIRST_PAUSE, RESTORE_SECONDS, SETTLE_SECONDS


@pytest.fixture(scope="module")
def app(app_server):
    return app_server(fps=20.0, controller="pid", trajectory="pick_and_place")


@pytest.fixture
def notes(app, monkeypatch) -> list[str]:
    out: list[str] = []
    monkeypatch.setattr(app.panel.ctx, "notify",
                        lambda ev, title, body, color=None: out.append(f"{title}: {body}"))
    return out


def _type(client: WsClient, handle, values, gaps) -> None:
    """Send what the page sends per key (``values``), ``gaps`` s apart (the input under
    test, not a wait)."""
    for k, v in enumerate(values):
        if k:
            time.sleep(gaps[k - 1])
        client.send_value(handle, v)


@pytest.mark.parametrize(("keys", "gaps"), [
    ((2.0, 2.0, 2.5), (0.1, 0.1)), ((2.0, 2.0, 2.5), (0.3, 0.3)),  # '2', '2.', '2.5'
    ((2.0, 2.0, 2.5), (1.0, 1.0)), ((2.0, 2.0, 2.5), (3.0, 3.0)),
    ((2.0, 2.0, 2.5), (0.3, 3.0)), ((2.0, 2.0, 2.5), (3.0, 0.1)),
    ((1.0, 1.0, 1.2, 1.25), (0.1, 0.1, 3.0)), ((1.0, 1.0, 1.2, 1.25), (0.1, 3.0, 0.1)),
    ((2.0, 2.5), (6.0,)), ((0.0, 0.5), (6.0,))])  # keys 3 s apart, the '.' sending nothing
def test_speed_typed_at_any_pace_lands_whole(app, notes, monkeypatch, keys, gaps) -> None:
    r, speed = app.runner, app.panel["run"].speed
    r.set_speed(1.5)
    calls: list[float] = []
    real = r.set_speed
    monkeypatch.setattr(r, "set_speed", lambda v: (calls.append(v), real(v))[1])
    c = WsClient(app.port)
    try:
        assert wait_for(lambda: len(app.server.get_clients()) >= 1)
        _type(c, speed, keys, gaps)
        assert wait_for(lambda: r.snapshot().speed == keys[-1])
        assert calls == [keys[-1]] and not notes, (calls, notes)
        assert speed.value == keys[-1]  # the box shows what runs
    finally:
        c.close()


def test_a_fast_number_is_taken_soon_after_its_last_key(app) -> None:
    """Keys 0.1 s apart, enough of them to know the pace: taken about a second after the
    last key; a single key waits longer (a slow page's next key may come 3 s later)."""
    r, speed = app.runner, app.panel["run"].speed
    r.set_speed(0.5)
    c = WsClient(app.port)
    try:
        assert wait_for(lambda: len(app.server.get_clients()) >= 1)
        _type(c, speed, (1.0, 1.0, 1.2, 1.25), (0.1, 0.1, 0.1))
        t0 = time.monotonic()
        assert wait_for(lambda: r.snapshot().speed == 1.25)
        assert time.monotonic() - t0 < SETTLE_SECONDS + 1.5
        assert wait_for(lambda: not app.panel.ctx.pending(speed))
        c.send_value(speed, 3.0)
        t0 = time.monotonic()
        assert wait_for(lambda: r.snapshot().speed == 3.0)
        assert time.monotonic() - t0 > FIRST_PAUSE - 0.5
    finally:
        c.close()
        r.set_speed(1.0)


def test_refused_value_is_quoted_and_stays_until_the_person_leaves(app, notes) -> None:
    g, r = app.panel["geometry"], app.runner
    w, l_box = g.inputs["W"], g.inputs["L"]
    good = r.params
    c = WsClient(app.port)
    try:
        assert wait_for(lambda: len(app.server.get_clients()) >= 1)
        c.send_value(w, 3.0)  # '3' of '300', and the person stops there
        t0 = time.monotonic()
        assert wait_for(lambda: notes)
        assert "typed 3 in W" in notes[0] and "3.0" not in notes[0], notes
        assert r.params is good
        # the box keeps what was typed (never written into while it may be edited), and
        # another box works meanwhile (it never reads the refused one) ...
        _type(c, l_box, (6.0, 60.0, 600.0), (0.1, 0.1))
        while r.params.L != pytest.approx(0.6):
            assert w.value == 3.0 and time.monotonic() - t0 < RESTORE_SECONDS
            time.sleep(0.1)
        assert r.params.W == good.W and len(notes) == 1, notes
        # ... and once the person has left it, it shows what runs
        assert wait_for(lambda: w.value == pytest.approx(good.W * 1e3))
    finally:
        c.close()
        r.set_params(good)


def test_typing_on_after_a_long_pause_lands(app, notes) -> None:
    """A prefix that stood long enough is refused (quoted) but not put back: the rest of
    the number, typed into the same box, lands whole."""
    g, r = app.panel["geometry"], app.runner
    w, good = g.inputs["W"], r.params
    c = WsClient(app.port)
    try:
        assert wait_for(lambda: len(app.server.get_clients()) >= 1)
        c.send_value(w, 3.0)
        assert wait_for(lambda: notes)
        assert w.value == 3.0
        _type(c, w, (30.0, 300.0), (0.5,))
        assert wait_for(lambda: r.params.W == pytest.approx(0.3))
        assert w.value == 300.0 and len(notes) == 1, notes
    finally:
        c.close()
        r.set_params(good)
