"""Soak the app: its simulation at top speed for N minutes of wall time with a client on.

Starts the app in this process (127.0.0.1, a free port), sets the speed to the top of the
slider (4x) on an endless trajectory, connects one websocket client that reads everything
the server sends (no browser: subprotocol ``viser-v<version>``, as the page uses), and
samples the process's RSS (``/proc/self/status`` VmRSS, or psutil if installed) and thread
counts at the start, every minute and at the end. Memory must stay bounded: the ring
buffers hold ``history_seconds`` per scenario, the scene nodes are made once.

Usage: python benchmarks/soak_app.py [--minutes 10] [--compare] [--controller aftsmco]
Exit code 1 if the simulation thread died, the client was dropped or RSS grew by more than
``--max-growth-mb`` between the first minute and the end.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from app_support import thread_alive  # noqa: E402

from puu2r_viz.app import start_app  # noqa: E402


def rss_mb() -> float:
    """Resident set size of this process (MB)."""
    try:
        import psutil  # type: ignore[import-not-found]

        return psutil.Process().memory_info().rss / 2**20
    except ImportError:
        pass
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def os_threads() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("Threads:"):
            return int(line.split()[1])
    return -1

CAMERA = {"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0),
          "position": (0.6, 0.6, 0.3),
          "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 720, "image_width": 1080,
          "look_at": (0.0, 0.0, -0.3), "up_direction": (0.0, 0.0, 1.0)}
"""The first camera message: viser counts a connection as a client from then on."""


class WsClient(threading.Thread):
    """A viser client without a browser: reads and counts every message."""

    def __init__(self, port: int):
        super().__init__(name="soak-ws-client", daemon=True)
        import msgspec
        import viser
        from websockets.sync.client import connect

        self.ws = connect(f"ws://127.0.0.1:{port}",
                          subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
                          max_size=None, open_timeout=30)
        self.ws.send(msgspec.msgpack.encode(CAMERA))  # now the server counts us as a client
        self.messages = 0
        self.bytes = 0
        self.error: str | None = None
        self._halt = threading.Event()

    def run(self) -> None:
        try:
            while not self._halt.is_set():
                try:
                    msg = self.ws.recv(timeout=1.0)
                except TimeoutError:
                    continue
                self.messages += 1
                self.bytes += len(msg)
        except Exception as exc:  # noqa: BLE001  reported at the end
            if not self._halt.is_set():
                self.error = repr(exc)

    def close(self) -> None:
        self._halt.set()
        self.ws.close()
        self.join(5)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--controller", default="aftsmco")
    ap.add_argument("--compare", action="store_true", help="three simulators side by side")
    ap.add_argument("--max-growth-mb", type=float, default=30.0)
    a = ap.parse_args()

    print(f"soak_app: {time.strftime('%Y-%m-%d %H:%M:%S')}, {platform.node()}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}", flush=True)
    rss0 = rss_mb()
    app = start_app("127.0.0.1", 0, export_dir="/tmp/puu2r_soak_exports",
                    controller=a.controller, trajectory="pick_and_place", speed=4.0)
    r = app.runner
    if a.snapshot().compare:
        r.set_compare(True)
    client = WsClient(app.port)
    client.start()
    deadline = time.monotonic() + 30
    while not app.server.get_clients() and time.monotonic() < deadline:
        time.sleep(0.05)
    print(f"clients connected: {len(app.server.get_clients())}", flush=True)
    t0 = time.monotonic()
    end = t0 + a.minutes * 60
    rows = []

    def sample(label: str) -> None:
        snap = r.snapshot()
        hist = sum(len(res.t) for res in r.results())
        row = (label, time.monotonic() - t0, rss_mb(), threading.active_count(), os_threads(),
               snap.t, snap.achieved, snap.state, hist, client.messages, client.bytes / 2**20)
        rows.append(row)
        print(f"{row[0]:>6} wall {row[1]:7.1f} s  RSS {row[2]:7.1f} MB  threads py {row[3]:3d} "
              f"os {row[4]:3d}  sim t {row[5]:8.1f} s ({row[6]:.2f}x, {row[7]})  "
              f"history {row[8]:6d} rows  client {row[9]} msgs {row[10]:.1f} MB", flush=True)

    print(f"RSS before the app: {rss0:.1f} MB", flush=True)
    sample("start")
    minute = 1
    try:
        while time.monotonic() < end:
            time.sleep(min(1.0, max(0.0, end - time.monotonic())))
            if time.monotonic() - t0 >= 60 * minute and time.monotonic() < end:
                sample(f"{minute} min")
                minute += 1
            if not thread_alive(r):
                break
        sample("end")
    finally:
        alive = thread_alive(r)
        client_ok = client.is_alive() and client.error is None
        client.close()
        app.close()
    base = rows[1][2] if len(rows) > 2 else rows[0][2]
    growth = rows[-1][2] - base
    wall = rows[-1][1]
    print(f"summary: {wall / 60:.1f} min wall, {rows[-1][5]:.0f} s simulated "
          f"({rows[-1][5] / max(wall, 1e-9):.2f}x average), RSS {rows[0][2]:.1f} -> "
          f"{rows[-1][2]:.1f} MB (growth after the first minute {growth:+.1f} MB), threads "
          f"{rows[0][3]} -> {rows[-1][3]} (os {rows[0][4]} -> {rows[-1][4]}), sim thread "
          f"{'alive' if alive else 'DEAD'}, client {'connected' if client_ok else client.error}",
          flush=True)
    return 0 if alive and client_ok and growth <= a.max_growth_mb else 1


if __name__ == "__main__":
    raise SystemExit(main())
