"""What a newcomer meets in the app, without a browser: the compare mode runs the
controllers the person picks, the live plots lose the old run's curves on Reset and when
compare mode restarts, and each controller has one colour in the figures table, the
compare plot, the 3-D view's path and the View legend (the colour table's)."""

from __future__ import annotations

import re

import pytest
from app_support import wait_for

from puu2r_viz.colors import controller_color, hex_color


@pytest.fixture(scope="module")
def app(app_server):
    return app_server(fps=20.0, controller="aftsmco", trajectory="pick_and_place")


def _plot_len(plot) -> int:
    return len(plot.handle.data[0])


def test_compare_runs_the_picked_controllers(app) -> None:
    r, run = app.runner, app.panel["run"]
    run.compare_with["smc"].value = False  # viser runs the callback (a programmatic pick)
    run.compare_with["ctc"].value = True
    assert r.compare_controllers == ("pid", "ctc", "aftsmco")
    run.compare.value = True
    assert wait_for(lambda: r.scenario_names() == ["aftsmco", "pid", "ctc"])
    assert wait_for(lambda: set(app.panel.ghosts) >= {"pid", "ctc"})
    with pytest.raises(ValueError, match="nosuch"):
        r.set_compare_controllers(["pid", "nosuch"])
    assert r.compare_controllers == ("pid", "ctc", "aftsmco")  # nothing changed
    run.compare.value = False
    assert wait_for(lambda: r.scenario_names() == ["aftsmco"])


def test_reset_and_compare_restart_clear_the_plots(app) -> None:
    r, p = app.runner, app.panel
    r.play()
    err = p["run"].err_plot
    assert wait_for(lambda: _plot_len(err) > 50)
    r.pause()
    p["run"].run_buttons.value = "Reset"  # the button (viser runs the callback)
    assert wait_for(lambda: _plot_len(err) < 2 and _plot_len(p["plots"].force_plot) < 2)
    r.play()
    assert wait_for(lambda: _plot_len(err) > 50)
    r.pause()
    p["run"].compare.value = True  # restarts at t = 0, paused
    assert wait_for(lambda: _plot_len(err) < 2)
    p["run"].compare.value = False
    r.play()


def test_one_colour_per_controller_everywhere(app) -> None:
    r, p = app.runner, app.panel
    p["run"].compare.value = True
    try:
        assert wait_for(lambda: p["run"].cmp_plot is not None, timeout=60)
        names = r.scenario_names()
        want = {n: hex_color(controller_color(n)) for n in names}
        strokes = [s["stroke"] for s in p["run"].cmp_plot.handle.series[1:]]
        assert strokes == [want[n] for n in names]  # the primary too, not black
        r.step(50)
        table = p["run"].figures.content
        assert wait_for(lambda: p["run"].figures.content.count("rgb(") >= len(names))
        table = p["run"].figures.content
        for n in names:
            rgb = "rgb({},{},{})".format(*controller_color(n))
            label = next(s.label for s in r.snapshot().scenarios if s.name == n)
            row = next(line for line in table.splitlines() if label in line)
            assert rgb in row, (n, row)
        assert wait_for(lambda: tuple(p.view.trace.colors.reshape(-1)[:3])
                        == controller_color(names[0]))
        legend = p["view"].legend.content
        for n in names:
            assert re.search(r"rgb\({},{},{}\)[^<]*</span> \w*".format(*controller_color(n)),
                             legend), n
    finally:
        p["run"].compare.value = False
