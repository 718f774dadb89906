"""Several clients at once, without a browser: websocket clients speaking viser's protocol
(subprotocol ``viser-v<version>``) connect, send GUI input (also hostile values), and leave
mid-run and mid-export; the server, the simulation thread and the other clients go on."""

from __future__ import annotations

import math
import threading

import pytest
from app_support import WsClient, running_gains, thread_alive, wait_for


@pytest.fixture(scope="module")
def app(app_server):
    return app_server(fps=20.0, controller="pid", trajectory="pick_and_place",
                      history_seconds=3.0)


def _alive(app) -> bool:
    return thread_alive(app.runner) and app.panel._thread.is_alive()


def test_several_clients_connect_and_leave_mid_run(app) -> None:
    r, server = app.runner, app.server
    r.play()
    clients = [WsClient(app.port) for _ in range(4)]
    try:
        assert wait_for(lambda: len(server.get_clients()) == 4)
        assert wait_for(lambda: all(c.received > 20 for c in clients))
        clients[0].close()
        clients[1].drop()
        late = WsClient(app.port)  # joins mid-run and gets the whole scene
        clients.append(late)
        assert wait_for(lambda: len(server.get_clients()) == 3)
        n = [c.received for c in clients[2:]]
        assert wait_for(lambda: all(c.received > k + 20 for c, k in zip(clients[2:], n,
                                                                      strict=True)))
        t0 = r.snapshot().t
        assert wait_for(lambda: r.snapshot().t > t0 + 0.1)
        assert _alive(app) and all(c.error is None for c in clients[2:])
    finally:
        for c in clients[2:]:
            c.close()
    assert wait_for(lambda: len(server.get_clients()) == 0)
    assert _alive(app)


def test_hostile_values_over_the_websocket_are_refused(app) -> None:
    r, p = app.runner, app.panel
    a, b = WsClient(app.port), WsClient(app.port)
    try:
        assert wait_for(lambda: len(app.server.get_clients()) >= 2)
        speed, payload = r.snapshot().speed, r.snapshot().plant.payload
        for v in (math.nan, math.inf, -1e308, 1e308, 99.0):
            a.send_value(p["run"].speed, v)
            a.send_value(p["plant"].payload, v)
        # viser's own cast fails: its problem, not ours
        a.send_value(p["run"].speed, "not a number")
        a.send_value(p["run"].loop, "yes")
        a.send_value(p["controller"].controller, "no such controller")
        a.send_value(p["run"].trajectory, "../../etc/passwd")
        # the callbacks run in viser's pool: wait until the controls are back to what runs
        assert wait_for(lambda: p["run"].speed.value == r.snapshot().speed
                        and p["plant"].payload.value == r.snapshot().plant.payload
                        and p["controller"].controller.value.endswith(f"({r.controller})"))
        assert r.snapshot().speed == speed and r.snapshot().plant.payload == payload
        b.send_value(p["run"].speed, 2.0)  # a valid value from another client is applied
        assert wait_for(lambda: r.snapshot().speed == 2.0)
        assert _alive(app) and b.error is None
        c = WsClient(app.port)  # the server still takes new clients
        assert wait_for(lambda: c.received > 5)
        c.close()
    finally:
        a.close()
        b.close()


def test_gain_changes_from_two_clients_apply_whole(app) -> None:
    r, p = app.runner, app.panel
    r.set_controller("pid")
    p["controller"]._build_gains()
    a, b = WsClient(app.port), WsClient(app.port)
    try:
        assert wait_for(lambda: len(app.server.get_clients()) >= 2)
        hx, hy = p["controller"].gain_inputs[("kp", 0)], p["controller"].gain_inputs[("kp", 1)]
        for k in range(10):
            a.send_value(hx, 3.0 + 0.01 * k)
            b.send_value(hy, 3.0 + 0.01 * k)
        want = 10 ** 3.09
        assert wait_for(lambda: abs(r.gains().kp[0] - want) < 1e-6 * want
                        and abs(r.gains().kp[1] - want) < 1e-6 * want)
        g = running_gains(r)
        assert g == r.gains()  # one gain set, both changes in it, what the controller runs
    finally:
        a.close()
        b.close()
        r.reset_gains()


def test_clients_leave_mid_export(app) -> None:
    """An export for a client that leaves while it is written: its 3-D render fails fast,
    the bundle is written without view.png, the download is skipped; others unaffected."""
    r, p, server = app.runner, app.panel, app.server
    r.play()
    leaving, staying = WsClient(app.port), WsClient(app.port)
    try:
        assert wait_for(lambda: len(server.get_clients()) >= 2)
        handle = sorted(server.get_clients().values(), key=lambda c: c.client_id)[-2]
        result: dict[str, object] = {}

        class Click:
            client = handle

        def run() -> None:
            try:
                p["export"]._on_export(Click())
                result["bundle"] = p["export"].last_export
            except Exception as exc:  # noqa: BLE001
                result["error"] = exc

        t = threading.Thread(target=run)
        before = p["export"].last_export
        t.start()
        wait_for(lambda: p["export"]._export_lock.locked() or not t.is_alive())  # mid-export
        leaving.drop()
        more = WsClient(app.port)  # and one joins mid-export
        t.join(120)
        assert not t.is_alive()
        assert "error" not in result, result
        bundle = p["export"].last_export
        assert bundle is not None and bundle is not before
        assert bundle.zip_path.exists() and "history.csv" in bundle.files
        n = staying.received
        assert wait_for(lambda: staying.received > n + 10 and more.received > 10)
        t0 = r.snapshot().t
        assert wait_for(lambda: r.snapshot().t > t0 + 0.05)
        assert _alive(app) and staying.error is None
        more.close()
    finally:
        staying.close()


def test_two_exports_at_once_both_whole_or_refused(app) -> None:
    p = app.panel
    out: list[object] = []

    def run() -> None:
        try:
            out.append(p["export"].export(None))
        except ValueError as exc:  # "already being written"
            out.append(exc)

    ts = [threading.Thread(target=run) for _ in range(3)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(120)
    bundles = [b for b in out if not isinstance(b, Exception)]
    refused = [e for e in out if isinstance(e, Exception)]
    assert len(out) == 3 and bundles and all("already" in str(e) for e in refused)
    for b in bundles:
        assert b.zip_path.exists() and (b.folder / "settings.json").exists()
    assert not [f for f in p["export"].export_dir.iterdir() if f.name.startswith(".")]
    assert _alive(app)
