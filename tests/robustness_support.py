"""Shared pieces of the robustness tests: hostile-value strategies (hypothesis), a
notification recorder, a fake click, the finite-history check."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from app_support import wait_for  # noqa: F401  (re-exported)
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from puu2r_viz.app._state import SimulationRunner
from puu2r_viz.control import CONTROLLERS
from puu2r_viz.sim import HISTORY_FIELDS

ROOT = Path(__file__).resolve().parents[1]
NAMES = list(CONTROLLERS)
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
extreme = st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e-12, 1e6, 1e12, 1e300, -1e300,
                           math.nan, math.inf, -math.inf])
value = st.one_of(anything, extreme)
# plausible and hostile poses (m, rad): inside the box, just outside, far outside, NaN
pose = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.6, 0.0),
                 st.floats(-4, 4)) | st.tuples(value, value, value, value)
FAST = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def assert_history_finite(r: SimulationRunner) -> None:
    for res in r.results():
        for f in HISTORY_FIELDS:
            a = res[f]
            assert np.all(np.isfinite(a)), f"{res.settings.get('controller')}: NaN/inf in {f}"
        assert np.all(np.isfinite(res.t))


class Recorder:
    """Collects the panel's notifications (there is no client in these tests)."""

    def __init__(self, panel):
        self.notes: list[tuple[str, str]] = []
        self._orig = panel.ctx.notify
        panel.ctx.notify = self

    def __call__(self, event, title, body, color=None):
        self.notes.append((title, body))
        self._orig(event, title, body, color)

    def take(self) -> list[tuple[str, str]]:
        out, self.notes = self.notes, []
        return out


class Click:
    client = None


def play_fresh(app) -> None:
    """Put the shared app into a known, endless run (AFTSMCO on Experiment 1, looping, 1x,
    from t = 0) and play it until something is recorded: earlier tests leave arbitrary
    controllers, trajectories, speeds and loop settings behind, a finite run that ends
    mid-test looks like a stall, and an export of an empty history is refused."""
    p, r = app.panel, app.runner
    p["export"].replay.value = False
    r.set_compare(False)
    r.set_controller("aftsmco")
    r.set_trajectory("experiment1")
    r.set_speed(1.0)
    r.set_loop(True)
    r.reset()
    r.play()
    assert wait_for(lambda: r.snapshot().state == "running" and r.snapshot().steps > 50)
