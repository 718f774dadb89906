"""How live the browser app is: median and p95 of

  slider -> runner        a click on the speed slider's track until the runner holds it
  slider -> frame         the same click until the page has drawn a frame showing it (the
                          status line's speed, then the next animation frame; page clock)
  typed -> runner         a speed typed at a person's pace (0.3 s a key, no Enter) from its
                          last key, as the page stamped it, until the runner holds it; with
                          the gaps between its keys as the page saw them (Playwright waits
                          for each key to be handled: a starved page makes it type slower)
  Enter -> runner         the same, ended with Enter, from the Enter's stamp
  page -> panel           a page opened until its panel shows (page clock from navigation)
  page -> first frame     a page opened until it has drawn its scene (the reporter's
                          "drawn", two animation frames after the panel and the scene)

with the machine's load beside them. The app runs as ``main`` starts it (60 fps, the run
starting when the first page has drawn its scene), in this process; one headless Debian
Chromium (software WebGL) drives it through Playwright.

Usage: python benchmarks/app_latency.py [--trials 20] [--loads 20] [--pace 0.3]
       [--trajectory pick_and_place]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import report  # noqa: E402
from browser_support import APP_VIEWPORT, launch_chromium, slider_box  # noqa: E402

from puu2r_viz.app import start_app  # noqa: E402


def p95(xs: list[float]) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(0.95 * (len(s) - 1))))]


def line(name: str, xs: list[float]) -> str:
    if not xs:
        return f"{name:22s} no samples"
    return (f"{name:22s} median {statistics.median(xs):7.0f} ms   p95 {p95(xs):7.0f} ms   "
            f"(n = {len(xs)}, min {min(xs):.0f}, max {max(xs):.0f})")


def load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f}"


def wait(cond, timeout: float = 60.0) -> float:
    """perf_counter() when ``cond()`` first holds (polled every 0.5 ms)."""
    deadline = time.perf_counter() + timeout
    while not cond():
        if time.perf_counter() > deadline:
            raise RuntimeError("timed out")
        time.sleep(0.0005)
    return time.perf_counter()


def page_loads(browser, url: str, n: int) -> tuple[list[float], list[float]]:
    panel, frame = [], []
    for _ in range(n):
        pg = browser.new_page(viewport=APP_VIEWPORT)
        pg.goto(url)
        pg.wait_for_function("document.body.innerText.includes('Speed (x)')", polling=10,
                             timeout=180_000)
        panel.append(pg.evaluate("performance.now()"))
        pg.wait_for_function("window.__puu2rInput && window.__puu2rInput.ready", polling=10,
                             timeout=180_000)
        frame.append(pg.evaluate("window.__puu2rInput.ready"))
        pg.close()
    return panel, frame


def slider_clicks(page, app, n: int) -> tuple[list[float], list[float]]:
    r, speed = app.runner, app.panel["run"].speed
    taken: list[tuple[float, float]] = []
    real = r.set_speed

    def timed(v):
        out = real(v)
        taken.append((time.perf_counter(), out))
        return out

    r.set_speed = timed  # type: ignore[method-assign]
    to_runner, to_frame = [], []
    try:
        track = page.locator(f"[id='{speed._impl.uuid}']")
        for k in range(n):
            box = track.bounding_box()
            frac = 0.3 + 0.4 * (k % 2) + 0.02 * (k % 5)
            page.evaluate("window.__bench = performance.now()")
            del taken[:]
            t0 = time.perf_counter()
            page.mouse.click(box["x"] + frac * box["width"], box["y"] + box["height"] / 2)
            wait(lambda: taken)
            to_runner.append((taken[0][0] - t0) * 1e3)
            shown = f"speed {r.snapshot().speed:g}x"
            page.wait_for_function(
                "t => document.body.innerText.includes(t)", arg=shown, polling="raf",
                timeout=60_000)
            to_frame.append(page.evaluate(
                "new Promise(r => requestAnimationFrame(() => r(performance.now() - "
                "window.__bench)))"))
            page.wait_for_timeout(300)
    finally:
        r.set_speed = real  # type: ignore[method-assign]
    return to_runner, to_frame


STAMP_KEYS = """() => { if (window.__benchKeys) return; window.__benchKeys = [];
  document.addEventListener('keydown', e => window.__benchKeys.push(
    performance.timeOrigin + e.timeStamp), true); }"""
"""Records each key's time stamp on the page (epoch ms): when the key happened there."""


def typed(page, app, n: int, pace: float, enter: bool) -> tuple[list[float], list[float]]:
    """Latencies (ms) from the last key (or Enter) as the page stamped it until the runner
    holds the value, and the gaps (ms) between the keys as the page saw them (Playwright
    waits for each key's handling, so on a starved page its keys come slower than
    ``pace``)."""
    r, speed = app.runner, app.panel["run"].speed
    box = slider_box(page, speed)
    page.evaluate(STAMP_KEYS)
    out, gaps = [], []
    for k in range(n):
        text = ("1.25", "2.5", "3.75", "1.5", "2.25")[k % 5]
        if r.snapshot().speed == float(text):
            text = "0.75"
        box.click()
        box.press("Control+a")
        page.evaluate("window.__benchKeys.length = 0")
        # press_sequentially's delay is between each key's down and up: the next key
        # goes down at once, so the keys go down ``pace`` apart, the last one too
        box.press_sequentially(text[:-1], delay=pace * 1000)
        box.press(text[-1])
        if enter:
            page.wait_for_timeout(pace * 1000)
            box.press("Enter")
        v = float(text)
        wait(lambda v=v: r.snapshot().speed == v)
        t1 = time.time() * 1e3
        stamps = page.evaluate("window.__benchKeys")
        typed_keys = stamps[:len(text)]
        gaps += [b - a for a, b in zip(typed_keys, typed_keys[1:], strict=False)]
        out.append(t1 - stamps[-1])
        wait(lambda: not app.panel.ctx.pending(speed))
        page.wait_for_timeout(300)
    return out, gaps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20, help="trials of each input (20)")
    ap.add_argument("--loads", type=int, default=20, help="page loads (20)")
    ap.add_argument("--pace", type=float, default=0.3, help="s between typed keys (0.3)")
    ap.add_argument("--trajectory", default="pick_and_place",
                    help="the reference running meanwhile (pick_and_place)")
    ap.add_argument("--record", action="store_true",
                    help="also write the table to docs/benchmarks/parts/app_latency.md")
    a = ap.parse_args()
    load0 = report.load()
    from playwright.sync_api import sync_playwright

    start_load = load()
    app = start_app("127.0.0.1", 0, export_dir="/tmp/puu2r_bench_exports",
                    play_on_connect=True, trajectory=a.trajectory)
    try:
        with sync_playwright() as pw:
            browser = launch_chromium(pw)
            panel, frame = page_loads(browser, app.url, a.loads)
            page = browser.new_page(viewport=APP_VIEWPORT)
            page.goto(app.url)
            page.wait_for_function("window.__puu2rInput && window.__puu2rInput.ready",
                                   timeout=180_000)
            s_runner, s_frame = slider_clicks(page, app, a.trials)
            t_runner, t_gaps = typed(page, app, a.trials, a.pace, enter=False)
            e_runner, _ = typed(page, app, a.trials, a.pace, enter=True)
            version = browser.version
            browser.close()
    finally:
        app.close()
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text()
                .splitlines() if ln.startswith("model name")), platform.processor())
    print(f"date {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC; {os.cpu_count()} "
          f"cores ({cpu}); Chromium {version} (software WebGL)")
    print(f"{start_load} at the start, {load()} at the end")
    print(line("slider -> runner", s_runner))
    print(line("slider -> frame", s_frame))
    print(line(f"typed -> runner ({a.pace:g} s/key)", t_runner))
    print(line("  its keys' gaps", t_gaps))
    print(line("Enter -> runner", e_runner))
    print(line("page -> panel", panel))
    print(line("page -> first frame", frame))
    if a.record:
        named = [("slider -> runner", s_runner), ("slider -> frame", s_frame),
                 (f"typed -> runner after the last key ({a.pace:g} s a key asked)",
                  t_runner),
                 ("gaps between those keys as the page saw them", t_gaps),
                 ("Enter -> runner", e_runner), ("page -> panel", panel),
                 ("page -> first frame", frame)]
        rows = [(n, f"{statistics.median(x):.0f} ms", f"{p95(x):.0f} ms", len(x))
                for n, x in named if x]
        cycle = a.trajectory == "pick_and_place"
        report.record("app_latency" if cycle else f"app_latency_{a.trajectory}",
                      "The app's latency" + ("" if cycle else f" ({a.trajectory} running)"),
                      ("from -> to", "median", "p95", "n"),
                      rows, load_before=load0, goal="slider -> runner 150 ms median, 400 ms "
                      "p95; typed -> runner within 1 s of the last key; page -> panel and "
                      "first frame within 3 s (idle machine)",
                      notes=f"One headless Chromium {version} with software WebGL as the "
                      f"client, the {a.trajectory} reference running. Playwright waits for "
                      "each key to be handled, so on a starved page its keys come slower "
                      "than asked: the gaps row says how they came.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
