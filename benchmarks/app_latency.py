"""Measure the browser app: scene updates per second, server CPU with one client at 1x, and
the time from a slider change in the page to its effect on the running controller.

Starts the app in this process, connects one headless Chromium (Debian's, software WebGL),
then:
  1. counts scene updates sent over ``--seconds`` and the server process's CPU time;
  2. types ``--changes`` gain values into the page's kp_x input and times, for each, (a) from
     the key press to the runner holding the new gain set (end to end through the browser,
     websocket and viser's callback pool) and (b) from the callback handing the gains over
     to the first control step that uses them.

Usage: python benchmarks/app_latency.py [--seconds 10] [--changes 10]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from app_support import primary_sim, running_gains  # noqa: E402
from browser_support import launch_chromium  # noqa: E402

from puu2r_viz.app import start_app  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--changes", type=int, default=10)
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    app = start_app("127.0.0.1", 0, export_dir="/tmp/puu2r_bench_exports", controller="pid",
                    trajectory="pick_and_place")
    r, p = app.runner, app.panel
    handed, used = [], []
    set_gains = r.set_gains

    def timed_set_gains(gains, name=None):
        handed.append((time.perf_counter(), gains))
        set_gains(gains, name)

    r.set_gains = timed_set_gains  # type: ignore[method-assign]
    ctrl = primary_sim(r).controller
    step = ctrl.step

    def timed_step(*args, **kw):
        if handed and (not used or used[-1][1] is not ctrl.gains) and ctrl.gains is handed[-1][1]:
            used.append((time.perf_counter(), ctrl.gains))
        return step(*args, **kw)

    ctrl.step = timed_step
    try:
        with sync_playwright() as pw:
            browser = launch_chromium(pw)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.get_by_text("RUNNING").first.wait_for(timeout=60_000)
            page.wait_for_timeout(3000)

            f0, c0, w0, s0 = p.frames, time.process_time(), time.monotonic(), r.snapshot().t
            time.sleep(a.seconds)
            f1, c1, w1, s1 = p.frames, time.process_time(), time.monotonic(), r.snapshot().t
            fps = (f1 - f0) / (w1 - w0)
            cpu = 100 * (c1 - c0) / (w1 - w0)
            speed = (s1 - s0) / (w1 - w0)

            page.get_by_role("tab", name="Controller").click()
            slider = p["controller"].gain_inputs[("kp", 0)]
            box = page.locator(f"[id='{slider._impl.uuid}']").locator("xpath=..").locator(
                "input:not([type=hidden])").first
            e2e, handover = [], []
            for k in range(a.changes):
                value = 3.9 + 0.04 * (k % 5) + 0.01 * (k % 2)  # near the default 10^3.97
                box.fill(f"{value:.2f}")
                n_used = len(used)
                t_press = time.perf_counter()
                box.press("Enter")
                deadline = t_press + 10
                while abs(running_gains(r, "pid").kp[0] - 10**round(value, 2)) > 1e-6 * 10**value:
                    if time.perf_counter() > deadline:
                        raise RuntimeError("the gain never arrived")
                    time.sleep(0.0005)
                t_held = time.perf_counter()
                while len(used) == n_used and time.perf_counter() < deadline:
                    time.sleep(0.0005)
                e2e.append((t_held - t_press) * 1e3)
                if len(used) > n_used:
                    handover.append((used[-1][0] - handed[-1][0]) * 1e3)
                page.wait_for_timeout(300)
            browser.close()
    finally:
        app.close()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    print(f"scene updates per second (one client, 1x): {fps:.1f}")
    print(f"simulated speed reached: {speed:.2f}x")
    print(f"server CPU with one client at 1x: {cpu:.0f} % of one core")
    print(f"slider change in the page -> runner holds the new gains: median "
          f"{statistics.median(e2e):.0f} ms, max {max(e2e):.0f} ms (n = {len(e2e)})")
    print(f"gain hand-over -> first control step using them: median "
          f"{statistics.median(handover):.2f} ms, max {max(handover):.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
