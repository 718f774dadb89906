"""The pick-and-place cycle in headless Chromium, used as a person would: read the planned
cycle in the Cycle tab, type a payload at a person's pace and see the cycle planned again
for it (never for a prefix), type a force margin too small for that payload and see it
refused with the limit that fails (nothing changes), read the forces against their limit
and the place-point errors."""

from __future__ import annotations

import browser_support as ui
import pytest
from app_support import wait_for
from browser_support import app_page  # noqa: F401  (the page fixture)

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def app(app_server):
    """The app on the registered cycle, looping (a cycle run lasts about 1 s)."""
    return app_server(fps=20, trajectory="pick_and_place_cycle", loop=True)


def test_cycle_typed_at_a_persons_pace_and_a_bad_margin_refused(page, app, monkeypatch,
                                                                 tmp_path) -> None:
    c, r = app.panel["cycle"], app.runner
    calls = ui.record_calls(monkeypatch, r, "set_plant")
    ui.open_tab(page, "Cycle")
    ms = r.snapshot().cycle.cycle_time * 1e3
    page.get_by_text(f"Planned cycle {ms:.0f} ms,").first.wait_for(timeout=30_000)
    ui.type_slowly(page, ui.slider_box(page, c.inputs["payload"]), "1.5")
    assert wait_for(lambda: r.snapshot().cycle.payload == 1.5, timeout=60)
    # planned once, for 1.5 kg: never for 1 (a prefix of 1.5)
    assert [args[1].plan.payload for args in calls] == [1.5], calls
    plan = r.snapshot().cycle
    page.get_by_text(f"Planned cycle {plan.cycle_time * 1e3:.0f} ms,").first.wait_for(
        timeout=30_000)
    page.get_by_text("at 1.5 kg picked").first.wait_for(timeout=30_000)
    # 10 % of 150 N cannot hold 1.5 kg near the pick: refused with the limit that fails
    ui.type_slowly(page, ui.slider_box(page, c.inputs["margin"]), "10")
    page.get_by_text("is too small for a payload of 1.5 kg").first.wait_for(timeout=90_000)
    page.get_by_text("Refused").first.wait_for(timeout=30_000)
    assert r.snapshot().cycle is plan  # nothing changed
    page.screenshot(path=str(tmp_path / "cycle_tab.png"))
    # each actuator's peak force against its limit and the cycle's budget, live
    ui.open_tab(page, "Plots")
    page.get_by_text("limit 150 N, budget 120 N").first.wait_for(timeout=30_000)
    page.screenshot(path=str(tmp_path / "plots_tab.png"))
    # the place-point errors in the Run tab's figures
    ui.open_tab(page, "Run")
    page.get_by_text("Place-point errors").first.wait_for(timeout=60_000)
    page.get_by_text("place at").first.wait_for(timeout=60_000)
    page.screenshot(path=str(tmp_path / "run_tab.png"))
    assert r.snapshot().state == "running"
