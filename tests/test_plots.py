"""puu2r_viz.plots: the one plotting module (exports and paper figures), matplotlib loaded
only when a figure is drawn; the XZ/YZ path where the motion needs it; the view's legend."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from puu2r_viz import plots
from puu2r_viz.app._export import plot_files, with_overlay
from puu2r_viz.control import make_controller
from puu2r_viz.model import MechanismParams
from puu2r_viz.sim import Simulator, experiment1, pick_and_place


def _run(traj, name="pid", seconds=0.6):
    p = MechanismParams()
    return Simulator(p, make_controller(name, p), traj).run(seconds)


@pytest.fixture(scope="module")
def runs():
    return {"pid": _run(pick_and_place(), seconds=3.0), "smc": _run(pick_and_place(), "smc", 3.0)}


def test_matplotlib_is_not_imported_until_a_figure_is_drawn():
    code = ("import sys, puu2r_viz, puu2r_viz.plots, puu2r_viz.app, puu2r_viz.experiments, "
            "puu2r_viz.cli; print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_side_view_only_where_the_xy_path_hides_the_motion(runs):
    assert plots.side_planes(runs) == ("xz", "yz")  # pick-and-place: x and z
    assert plots.side_planes({"pid": _run(experiment1(), seconds=5.0)}) == ()  # helix: XY shows it
    files = plot_files(list(runs.values()), list(runs))
    assert set(files) == {"errors.png", "forces.png", "xy_path.png", "xz_yz_path.png"}
    for blob in files.values():
        assert blob[:8] == b"\x89PNG\r\n\x1a\n"


def test_path_panel_draws_the_recorded_points(runs):
    fig = plots.path_figure(runs, ("xz",))
    ax = fig.axes[0]
    desired, pid = ax.lines[0], ax.lines[1]
    np.testing.assert_allclose(desired.get_xdata(), runs["pid"]["ref"][:, 0, 0] * 1e3)
    np.testing.assert_allclose(pid.get_ydata(), runs["pid"]["X"][:, 0, 2] * 1e3)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["desired", "pid", "smc"]


def test_view_png_gets_a_legend_and_replay_an_overlay(runs):
    view = plots.encode_png(np.full((300, 400, 3), 200, dtype=np.uint8))
    out = plots.with_legend(view, ["pid", "smc"])
    import io

    import matplotlib.image
    img = matplotlib.image.imread(io.BytesIO(out), format="png")
    assert img.shape[0] > 300 and img.shape[1] == 400  # the legend strip below the view
    assert plots.with_legend(b"not a png", ["pid"]) == b"not a png"
    page = with_overlay("<html><body><div id=root></div></body></html>",
                        list(runs.values()), list(runs))
    assert page.index("puu2r-legend") < page.index("</body>")
    for text in ("pid: the mechanism", "smc (ghost)", "desired pose and path", "data:image/png"):
        assert text in page


def _map_result():
    from puu2r_viz.studies import MapAxis, MapResult

    P, A = MapAxis("payload", (0.0, 1.0)), MapAxis("disturbance_scale", (0.0, 5.0, 10.0))
    cost = np.array([[[1, 2, 3], [2, 3, 4]], [[1, 1, 2], [1, 2, 9]]], dtype=float) * 1e-3
    kinds = [[["", "", ""], ["", "", "diverged"]], [["", "", ""], ["", "", ""]]]
    stop_t = np.where(np.array([[[bool(k) for k in r] for r in c] for c in kinds]), 0.5, np.nan)
    return MapResult(["pid", "aftsmco"], "experiment1", A, P, cost, cost / 2, cost * 0,
                     cost * 0, kinds, stop_t, [[[""] * 3] * 2] * 2)


def test_study_figures_draw_without_pyplot_from_threads():
    """The studies' figures (the app's Study tab draws in a background thread): no pyplot
    figure is created, two threads at once give the same PNG, a stopped map cell gets its
    letter and hatch, each sweep experiment its colour from the colour table."""
    import types
    from concurrent.futures import ThreadPoolExecutor

    from puu2r_viz.colors import EXPERIMENT_COLORS, hex_color
    from puu2r_viz.studies import Trial

    def pyplot_figures() -> list[int]:
        pyplot = sys.modules.get("matplotlib.pyplot")
        return [] if pyplot is None else pyplot.get_fignums()

    before = pyplot_figures()
    res = _map_result()
    with ThreadPoolExecutor(2) as pool:
        a, b = pool.map(lambda _: plots.png(plots.map_figure(res)), range(2))
    assert a[:8] == b"\x89PNG\r\n\x1a\n" and a == b
    assert pyplot_figures() == before
    ax = plots.map_figure(res).axes[0]
    assert [t.get_text() for t in ax.texts] == ["D"]
    assert [p.get_hatch() for p in ax.patches] == ["///"]
    curves = {"exp1": [1e-3, 2e-3], "exp2": [3e-3, 1e-3], "mean": [2e-3, 1.5e-3]}
    sweep = types.SimpleNamespace(values=[1.0, 2.0], log=True, feasible=np.array([True, False]),
                                  centre_value=1.0, field="kp", axis_note="all axes",
                                  preset="pid", curves=lambda key: curves)
    lines = plots.sweep_figure(sweep).axes[0].lines
    assert {ln.get_label(): ln.get_color() for ln in lines[:2]} == {
        k: hex_color(EXPERIMENT_COLORS[k]) for k in ("exp1", "exp2")}
    trials = [Trial(v, v < 1, v, v, 0.1, "", number=i, costs=[], costs_after_1s=[], gains={})
              for i, v in enumerate([0.5, 9, 0.2])]
    tune = types.SimpleNamespace(trials=trials, preset="pid", controller="pid", budget=3, seed=0)
    best = [ln for ln in plots.convergence_figure(tune).axes[0].lines
            if ln.get_label() == "best so far"][0]
    np.testing.assert_allclose(best.get_ydata(), [500, 500, 200])
