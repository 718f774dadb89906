"""The Design tab without a browser: the front of a design study, a pick runs its design
(plant, controllers, scene), a design the reference cannot run is refused, ``--design``."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest
from app_support import DESIGN_DIMS as DIMS
from app_support import primary_sim, three_designs, wait_for

from puu2r_viz.app import app_options
from puu2r_viz.app.panel._design import NONE, design_label
from puu2r_viz.cli import main
from puu2r_viz.config import load_config
from puu2r_viz.design import DesignResult, WorkspaceSpec, design_study, read_design
from puu2r_viz.studies import open_storage


@pytest.fixture(scope="module")
def result() -> DesignResult:
    return three_designs()


@pytest.fixture(scope="module")
def app(app_server, result):
    return app_server(design=result, playing=False)


def test_the_tab_offers_the_front_and_marks_the_running_design(app, result) -> None:
    d = app.panel["design"]
    front = [r["number"] for r in result.pareto()]
    assert front == [1, 2]  # 1 dominates the paper's design: larger R and GCI, shorter T
    labels = list(d.choice.options)
    assert labels == [NONE, *(design_label(result.record(n)) for n in (1, 2, 0))]
    assert d.running() == 0 and d.choice.value == design_label(result.record(0))
    assert d.image.image.ndim == 3 and d.image.image.shape[2] == 3


def test_picking_a_design_runs_it_in_the_plant_the_controllers_and_the_scene(app,
                                                                               result) -> None:
    p, r, d = app.panel, app.runner, app.panel["design"]
    first = d.image.image.copy()
    d.choice.value = design_label(result.record(1))
    assert r.params.L == pytest.approx(DIMS[1]["L"]) and r.params.W == pytest.approx(DIMS[1]["W"])
    assert r.params.e == pytest.approx(DIMS[1]["e"])
    assert r.params.home[2] == pytest.approx(-0.6 * DIMS[1]["L"])  # the design rule's home
    assert p.params is r.params  # the scene was rebuilt on it
    np.testing.assert_allclose(p.view.rails.batched_positions, r.params.chains.c, atol=1e-6)
    sim = primary_sim(r)
    assert sim.nominal.L == pytest.approx(0.55) and sim.controller.nominal.L == pytest.approx(0.55)
    assert d.running() == 1 and not np.array_equal(d.image.image, first)  # the pick marked
    assert "Design 1" in d.info.content
    # the View tab's workspace overlay is the design's: its reachable grid, not the paper's
    from puu2r_viz.app.panel._view import workspace_grid
    from puu2r_viz.model import MechanismParams, workspace_margins

    v = p["view"]
    v.workspace.value = True
    X = np.asarray(r.snapshot().lanes[0].X)  # paused at the design's home
    grid = workspace_grid(X)

    def reachable(params: MechanismParams) -> np.ndarray:
        m = workspace_margins(params, grid)
        return grid[m.reachable & np.all(m.stroke >= 0, axis=-1), :3].astype(np.float32)

    mine, papers = reachable(r.params), reachable(MechanismParams())
    assert mine.shape != papers.shape or not np.array_equal(mine, papers)
    assert wait_for(lambda: v.computed > 0 and v.cloud.visible and v.cloud.points.shape
                    == mine.shape and np.allclose(v.cloud.points, mine, atol=1e-3))
    v.workspace.value = False
    r.play()
    assert wait_for(lambda: r.snapshot().t > 0.05)  # it runs
    r.pause()
    # The Geometry tab takes another geometry: the Design tab says none of its designs runs.
    p["geometry"].inputs["e"].value = 90.0
    assert d.running() is None and wait_for(lambda: d.choice.value == NONE)
    d.choice.value = design_label(result.record(0))
    assert d.running() == 0 and r.params.L == pytest.approx(0.5)


def test_a_design_the_reference_cannot_run_is_refused_and_changes_nothing(app, result) -> None:
    p, r, d = app.panel, app.runner, app.panel["design"]
    d.choice.value = design_label(result.record(0))
    before = r.params
    assert r.snapshot().trajectory == "experiment1"  # around the paper's home, z = -0.30 m
    d.choice.value = design_label(result.record(2))
    assert r.params is before and p.params is before
    assert d.choice.value == design_label(result.record(0))  # put back
    assert "Refused" in d.info.content and "stroke" in d.info.content


def _star_centre(img: np.ndarray, near: tuple[float, float]) -> tuple[float, float]:
    """The centroid of the pixels in the paper's star colour within 20 px of ``near``."""
    from puu2r_viz.colors import STUDY_COLORS
    want = np.array(STUDY_COLORS["preset"], dtype=float)
    rows, cols = np.nonzero(np.all(np.abs(img.astype(float) - want) <= 1, axis=2))
    keep = np.hypot(cols - near[0], rows - near[1]) <= 20
    assert keep.sum() > 10, "no star drawn there"
    return float(cols[keep].mean()), float(rows[keep].mean())


def test_a_click_on_a_design_in_the_figure_runs_it(app, result) -> None:
    """Where the tab says a design is drawn is where the figure draws it (the star's own
    pixels), and a click there, as the page reports it, runs that design; a click on no
    design or on another image changes nothing."""
    r, d = app.runner, app.panel["design"]
    d.choice.value = design_label(result.record(0))
    img = d.image.image
    h, w = img.shape[:2]
    star = [(x, y) for n, x, y in d.marks if n == 0][0]  # the first panel's (GCI)
    cx, cy = _star_centre(img, star)
    assert abs(cx - star[0]) < 1.5 and abs(cy - star[1]) < 1.5
    typing = d.ctx.typing
    before = r.params
    typing.report("page", f"i {w}x{h} 0.001 0.001")  # the figure's corner: no design
    for bad in ("i", f"i {w}x{h}", f"i {w}x 0.5 0.5", f"i {w}x{h} nan-ish 0.5"):
        typing.report("page", bad)  # malformed: ignored
    typing.report("page", f"i {w + 1}x{h} {star[0] / w:.5f} {star[1] / h:.5f}")  # another image
    x1, y1 = [(x, y) for n, x, y in d.marks if n == 1][-1]  # design 1 in the last panel
    typing.report("page", f"i {w}x{h} {(x1 + 3) / w:.5f} {(y1 - 3) / h:.5f}")  # 4 px off
    assert wait_for(lambda: r.params.W == pytest.approx(DIMS[1]["W"]), timeout=30)
    assert before.W != pytest.approx(DIMS[1]["W"])
    assert wait_for(lambda: d.choice.value == design_label(result.record(1)))
    assert wait_for(lambda: "Running Design 1" in d.info.content) and d.running() == 1
    d.choice.value = design_label(result.record(0))


def test_the_pointer_over_a_design_names_it_and_runs_nothing(app, result) -> None:
    """The page's hover reports ('m'): over design 1's mark the text below the figure
    names design 1 with its dimensions (from the study's record, in mm); off every mark,
    or off the image, it says nothing; the running design does not change."""
    r, d = app.runner, app.panel["design"]
    d.choice.value = design_label(result.record(0))
    assert wait_for(lambda: d.running() == 0)
    h, w = d.image.image.shape[:2]
    typing, before = d.ctx.typing, r.params
    x1, y1 = [(x, y) for n, x, y in d.marks if n == 1][-1]
    typing.report("page", f"m {w}x{h} {(x1 + 2) / w:.5f} {y1 / h:.5f}")
    want = f"W = {DIMS[1]['W'] * 1e3:.1f} mm"
    assert wait_for(lambda: "Design 1 " in d.hover.content and want in d.hover.content)
    typing.report("page", f"m {w}x{h} 0.001 0.001")  # the figure's corner
    assert wait_for(lambda: d.hover.content == "")
    typing.report("page", f"m {w}x{h} {(x1 + 2) / w:.5f} {y1 / h:.5f}")
    assert wait_for(lambda: "Design 1 " in d.hover.content)
    typing.report("page", "m")  # the pointer left the image
    assert wait_for(lambda: d.hover.content == "")
    assert r.params is before and d.running() == 0


@pytest.mark.slow
def test_read_design_gives_back_what_the_study_wrote(tmp_path, app_server) -> None:
    out = tmp_path / "study"
    out.mkdir()
    url = f"sqlite:///{out / 'study.db'}"
    res = design_study("pinwheel", 3, open_storage(url), max_envelope=2.0)
    res.storage = url
    res.write(out)
    back = read_design(out)
    assert back.layout == "pinwheel" and back.max_envelope == 2.0 and back.spec == res.spec
    assert [r["number"] for r in back.pareto()] == [r["number"] for r in res.pareto()]
    with open(out / "pareto.csv") as f:  # the CSV's dimensions are the params a pick runs
        rows = list(csv.DictReader(f))
    for row in rows:
        rec = back.record(int(row["number"]))
        params = back.params(rec)
        assert all(getattr(params, n) == pytest.approx(float(row[n]), rel=1e-12)
                   for n in back.space.names)
        toml = out / "designs" / f"design_{int(row['number']):04d}.toml"
        assert dataclasses.replace(load_config(toml).mechanism, payload=0.0) == params
    # app.py --config of a design's TOML with --design of its study: the tab marks it
    a = app_server(design=out, config=toml, playing=False)
    assert a.panel["design"].running() == int(rows[-1]["number"])


def test_design_option_refuses_a_folder_that_is_no_study(tmp_path, capsys) -> None:
    msg = app_options(design=tmp_path)
    assert isinstance(msg, str) and "--design" in msg and "summary.json" in msg
    assert main(["app", "--design", str(tmp_path), "--port", "0", "--run-for", "0"]) == 2
    assert "summary.json" in capsys.readouterr().err


@pytest.mark.slow
def test_a_design_study_run_from_the_tab_replaces_the_front(app, result) -> None:
    d, r = app.panel["design"], app.runner
    d.study_layout.value = "roof"
    d.budget.value = 3
    d.envelope.value = 1500.0  # mm: the roof's paper dimensions reach wider than the pinwheel
    d.mass_objective.value = True
    d.start_button.value = True  # a click
    assert d.background.busy and d.start_button.disabled
    d.start_button.value = True  # a second one while it runs: refused, the study goes on
    assert d.background.busy
    assert wait_for(lambda: not d.background.busy, timeout=240)
    assert d.result is not result and d.result.layout == "roof" and len(d.result.records) == 3
    assert d.result.paper()["W"] == pytest.approx(0.25)  # trial 0: the paper's dimensions
    assert [k for k, _ in d.result.objectives][-1] == "moving_mass_kg"
    want = [design_label(x, d.result.objectives) for x in d.result.pareto()]
    assert all(" kg" in w for w in want)
    assert list(d.choice.options)[1:len(want) + 1] == want
    assert "Done" in d.study_status.content and not d.start_button.disabled
    # its designs run like the loaded ones: the first of its front
    d.choice.value = want[0]
    assert r.params.layout == "roof" and d.running() == d.result.pareto()[0]["number"]
    assert app.panel["geometry"].layout.value == "roof"  # the Geometry tab follows
    # a long one cancelled: the front shown stays
    shown = d.result
    d.budget.value = 300
    d.start_button.value = True
    assert wait_for(lambda: d.progress.value > 0, timeout=120)  # trials are finishing
    d.cancel_button.value = True
    assert wait_for(lambda: not d.background.busy, timeout=120)
    assert "Cancelled" in d.study_status.content and d.result is shown


@pytest.mark.parametrize("bad", ["", "design 99: R 1 mm", "roof; rm -rf", "\u00e9", "0"])
def test_odd_input_from_the_wire_is_refused_and_changes_nothing(app, bad) -> None:
    """What a page (or a forged message) may send to the Design and Geometry tabs' controls:
    unknown menu entries, out-of-range and non-finite numbers. Each is refused (or ignored)
    whole: the mechanism, the study and the controls stay as they were."""
    p, r, d, g = app.panel, app.runner, app.panel["design"], app.panel["geometry"]
    g.reset.value = True  # the spec's geometry (the paper's pinwheel), whatever ran before
    assert r.params.layout == "pinwheel"
    n = d.running()
    shown = NONE if n is None else design_label(d.result.record(n), d.result.objectives)
    assert wait_for(lambda: d.choice.value == shown)  # the tab follows (at 5 Hz at most)
    before = r.params
    d.choice.value = bad  # not an entry: nothing runs, the menu shows the running design
    assert r.params is before and d.choice.value == shown
    g.layout.value = bad  # not a layout: refused, put back
    assert r.params is before and g.layout.value == "pinwheel"
    d.study_layout.value = bad
    d.start_button.value = True  # refused (unknown layout): no study starts
    assert not d.background.busy
    d.study_layout.value = "pinwheel"
    for v in (float("nan"), float("inf"), -5.0, 2.5, 1e9):
        d.budget.value = v
        d.start_button.value = True  # refused: not a whole number of trials in range
        assert not d.background.busy
        g.own["rail_tilt"].value = v  # hidden on the pinwheel: refused, whatever the value
        assert r.params is before
    g.layout.value = "roof"
    roof = r.params
    for v in (float("nan"), float("inf"), -5.0, 1e9):
        g.own["rail_tilt"].value = v  # outside its limits or not finite: refused
        shown = g.own["rail_tilt"].value
        assert r.params is roof and shown == pytest.approx(np.degrees(roof.rail_tilt))
    g.layout.value = "pinwheel"
    assert p.params is r.params and r.params.layout == "pinwheel"


@pytest.mark.slow
def test_read_design_finds_a_storage_elsewhere_and_no_password_is_written(tmp_path) -> None:
    other = tmp_path / "elsewhere"
    other.mkdir()
    url = f"sqlite:///{other / 's.db'}"
    spec = WorkspaceSpec(max_cond=18.5, heights=7)  # read back as numbers, not evaluated
    res = design_study("pinwheel", 2, open_storage(url), max_envelope=2.0, spec=spec)
    res.storage = url
    out = tmp_path / "out"
    res.write(out)
    assert not (out / "study.db").exists()
    back = read_design(out)  # via summary.json
    assert [r["number"] for r in back.records] == [0, 1] and back.spec == spec
    res.storage = "postgresql://user:secret@db.example/designs"
    assert res.summary()["storage"] == ""  # a server's URL may hold a password
    (other / "s.db").unlink()
    with pytest.raises(ValueError, match="missing"):
        read_design(out)
