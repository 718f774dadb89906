"""The Design tab and the Geometry tab's layouts in headless Chromium, used as a person
would: pick a design of the front and see the mechanism rebuilt on it and run; pick one the
reference cannot run and read why; switch the layout to the roof and type its tilt at a
person's pace."""

from __future__ import annotations

import browser_support as ui
import numpy as np
import pytest
from app_support import DESIGN_DIMS, primary_sim, three_designs, wait_for
from browser_support import app_page  # noqa: F401  (the page fixture)

from puu2r_viz.app.panel._design import design_label

pytestmark = pytest.mark.browser

VIEWPORT = {"width": 1000, "height": 860}
"""Tall enough for the front's figure and the Geometry tab."""


@pytest.fixture(scope="module")
def result():
    return three_designs()


@pytest.fixture(scope="module")
def app(app_server, result):
    return app_server(design=result, fps=20, trajectory="pick_and_place")


def _canvas(page) -> np.ndarray:
    return ui.png_to_array(page.locator("canvas").first.screenshot(timeout=120_000))


def test_a_design_picked_on_the_front_runs_and_a_refused_one_says_why(page, app,
                                                                      result) -> None:
    d, r = app.panel["design"], app.runner
    ui.open_tab(page, "Design")
    ui.by_handle(page, d.choice).wait_for(timeout=30_000)
    figure = page.locator("img[src^='blob:']").first  # the front's figure
    figure.wait_for(timeout=30_000)
    assert figure.evaluate("i => i.naturalWidth") == d.image.image.shape[1]
    before = _canvas(page)
    ui.select(page, d.choice, design_label(result.record(1)))
    assert wait_for(lambda: r.params.W == pytest.approx(DESIGN_DIMS[1]["W"]), timeout=60)
    assert wait_for(lambda: app.panel.params is r.params)  # the scene rebuilt on it
    sim = primary_sim(r)
    assert sim.controller.nominal.L == pytest.approx(DESIGN_DIMS[1]["L"])
    page.get_by_text("Running Design 1").first.wait_for(timeout=30_000)
    t0 = r.snapshot().t
    assert wait_for(lambda: r.snapshot().t > t0 + 0.2, timeout=60)  # and runs
    # the rails 300 mm off centre instead of 250: the page's view changed
    assert wait_for(lambda: np.abs(_canvas(page) - before).mean() > 1e-3, timeout=60)
    r.set_trajectory("experiment1")  # at the paper's height: design 2's stroke ends above it
    good = r.params
    box = ui.by_handle(page, d.choice)
    box.click(timeout=30_000)
    page.get_by_role("option", name=design_label(result.record(2)), exact=True).click()
    page.get_by_text("beyond its stroke").first.wait_for(timeout=60_000)  # the reason
    assert r.params is good  # nothing changed
    assert wait_for(lambda: box.input_value() == design_label(result.record(1)), timeout=30)


def test_the_layout_switches_to_the_roof_and_its_tilt_is_typed(page, app) -> None:
    g, r = app.panel["geometry"], app.runner
    ui.open_tab(page, "Geometry")
    ui.select(page, g.layout, "roof")
    assert wait_for(lambda: r.params.layout == "roof", timeout=60)
    assert wait_for(lambda: app.panel.params is r.params)
    tilt = ui.slider_box(page, g.own["rail_tilt"])
    tilt.wait_for(timeout=30_000)  # shown for the roof only
    ui.type_slowly(page, tilt, "22")
    assert wait_for(lambda: r.params.rail_tilt == pytest.approx(np.radians(22.0)), timeout=60)
    page.get_by_text("rail tilt 22.0 deg").first.wait_for(timeout=30_000)
    ui.select(page, g.layout, "parallel")
    assert wait_for(lambda: r.params.layout == "parallel", timeout=60)
    assert wait_for(lambda: not tilt.is_visible(), timeout=30)


def test_a_click_on_a_design_in_the_figure_runs_it(page, app, result) -> None:
    """The pointer over the paper's star in the front's figure names its design, and a
    click there runs it (the layout test before left the parallel layout running, no
    design of the study)."""
    d, r = app.panel["design"], app.runner
    ui.open_tab(page, "Design")
    figure = page.locator("img[src^='blob:']").first
    h, w = d.image.image.shape[:2]
    assert wait_for(lambda: figure.evaluate("i => i.naturalWidth") == w, timeout=60)
    x, y = [(x, y) for n, x, y in d.marks if n == 0][0]  # the star of the GCI panel
    box = figure.bounding_box()
    page.mouse.move(box["x"] + 5, box["y"] + 5)
    page.mouse.move(box["x"] + x / w * box["width"], box["y"] + y / h * box["height"],
                    steps=4)
    page.get_by_text("Under the pointer: Design 0 ").first.wait_for(timeout=60_000)
    assert r.params.layout != "pinwheel"  # hovering runs nothing
    figure.click(position={"x": x / w * box["width"], "y": y / h * box["height"]},
                 timeout=60_000)
    assert wait_for(lambda: r.params.layout == "pinwheel"
                    and r.params.W == pytest.approx(DESIGN_DIMS[0]["W"]), timeout=60)
    page.get_by_text("Running Design 0").first.wait_for(timeout=60_000)


def test_a_small_design_study_run_from_the_page(page, app) -> None:
    d = app.panel["design"]
    ui.open_tab(page, "Design")
    folder = page.get_by_text("Run a design study").first
    box = ui.slider_box(page, d.budget)
    if not box.is_visible():
        folder.click()  # collapsed when a study was loaded at start
    ui.type_slowly(page, box, "4")
    assert wait_for(lambda: d.budget.value == 4, timeout=60)
    page.get_by_role("button", name="Run the design study").click()
    page.get_by_text("Done in").first.wait_for(timeout=240_000)
    assert len(d.result.records) == 4 and d.result.layout == d.study_layout.value
    page.get_by_text("4 trials").first.wait_for(timeout=30_000)  # the new front's summary
