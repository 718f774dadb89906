"""The Controller menu's presets, the Geometry tab and the View tab's cameras in headless
Chromium, used as a person would: pick a preset and read its gain back from the page, type
a new rail spacing at a person's pace and see the scene follow, type a geometry that has
no workspace at home and see it refused, click a camera preset and see the page's camera
move."""

from __future__ import annotations

import browser_support as ui
import numpy as np
import pytest
from app_support import primary_sim, running_gains, wait_for
from browser_support import app_page, typing_app  # noqa: F401  (the app, page fixtures)

from puu2r_viz.app.panel._view import CAMERAS, CENTRE
from puu2r_viz.control import PRESETS
from puu2r_viz.model import MechanismParams

pytestmark = pytest.mark.browser

VIEWPORT = ui.APP_VIEWPORT
"""Small (software WebGL renders on the CPU), tall enough for the Geometry tab."""


def _shows(box, want: float, timeout: float = 30.0) -> bool:
    """Whether a number box in the page comes to show ``want`` (polled)."""
    def ok() -> bool:
        try:
            return float(box.input_value()) == pytest.approx(want)
        except ValueError:
            return False
    return wait_for(ok, timeout, period=0.25)


def test_preset_picked_in_the_menu_shows_its_gains(page, app) -> None:
    robust = PRESETS["smc_robust"].gains  # control's definition, independent of the GUI
    c = app.panel["controller"]
    ui.open_tab(page, "Controller")
    ui.select(page, c.controller, "smc_robust (smc)")
    assert wait_for(lambda: app.runner.snapshot().preset == "smc_robust", timeout=90)
    assert app.runner.controller == "smc" and running_gains(app.runner) == robust
    assert wait_for(lambda: ("k", 2) in c.gain_numbers)
    assert _shows(ui.by_handle(page, c.gain_numbers[("k", 2)]), robust.k[2])  # 20 N on z
    assert ui.by_handle(page, c.controller).input_value() == "smc_robust (smc)"
    page.get_by_text("SMC (smc_robust)").first.wait_for(timeout=30_000)  # the status line
    assert app.runner.snapshot().state == "running"


def _cross_rail(A: np.ndarray) -> np.ndarray:
    """Each slider's offset across its rail (m): rails 1, 3 along x at y = +-W, rails 2, 4
    along y at x = +-W (MECHANISM.md)."""
    return np.abs([A[0, 1], A[1, 0], A[2, 1], A[3, 0]])


def test_geometry_typed_at_a_persons_pace_and_a_bad_one_refused(page, app, monkeypatch) -> None:
    g, r = app.panel["geometry"], app.runner
    calls = ui.record_calls(monkeypatch, r, "set_params")
    ui.open_tab(page, "Geometry")
    w_box = ui.slider_box(page, g.inputs["W"])
    ui.type_slowly(page, w_box, "300")  # 3 and 30 mm are outside the slider: never applied
    assert wait_for(lambda: r.params.W == pytest.approx(0.3), timeout=60)
    assert [c[0].W for c in calls] == [pytest.approx(0.3)], calls
    assert wait_for(lambda: app.panel.params is r.params)  # the scene's mechanism, rebuilt
    # the sliders drawn on rails 300 mm off centre (float32 in the scene)
    assert wait_for(lambda: np.allclose(
        _cross_rail(np.asarray(app.panel.view.sliders.batched_positions)), 0.3, atol=1e-6))
    sim = primary_sim(r)
    assert sim.nominal.W == pytest.approx(0.3) and sim.controller.nominal.W == pytest.approx(0.3)
    page.get_by_text("Running on W = 300").first.wait_for(timeout=30_000)
    assert _shows(w_box, 300.0)
    # L = 200 mm: the arms cannot reach their rails at home; refused once it has stood
    good = r.params
    l_box = ui.slider_box(page, g.inputs["L"])
    ui.type_slowly(page, l_box, "200")
    page.get_by_text("outside the workspace of this geometry").first.wait_for(timeout=90_000)
    assert r.params is good and len(calls) == 1  # nothing changed
    assert _shows(l_box, good.L * 1e3) and _shows(w_box, 300.0)  # the fields put back
    page.get_by_role("button", name="Reset to the spec's geometry").click()
    assert wait_for(lambda: r.params.W == MechanismParams().W)
    assert _shows(w_box, MechanismParams().W * 1e3)


def test_camera_preset_moves_the_pages_camera(page, app) -> None:
    client = next(iter(app.server.get_clients().values()))
    seen: list[np.ndarray] = []
    client.camera.on_update(lambda cam: seen.append(np.asarray(cam.position, float)))
    ui.open_tab(page, "View")
    for preset in ("Top", "Iso"):
        seen.clear()
        page.get_by_role("button", name=preset, exact=True).click()
        # the page reports its camera back: it went where the preset puts it, slid right
        # (along the view's horizontal) by a share of the distance for the panel
        want = CENTRE + np.asarray(CAMERAS[preset][0])
        dist = float(np.linalg.norm(CAMERAS[preset][0]))

        def placed(p, want=want, dist=dist) -> bool:
            off = np.asarray(p) - want
            return bool(0.05 * dist < np.linalg.norm(off) < 0.5 * dist and abs(off[2]) < 0.01
                        and abs(np.dot(off[:2], want[:2] - CENTRE[:2])) < 0.01)

        assert wait_for(lambda: any(placed(p) for p in seen), timeout=60, period=0.1), (
            preset, seen[-3:])
    ui.open_tab(page, "Run")
