"""The pick-and-place study and its command: what is measured at each end, what is written,
and a bad cycle refused before anything is written."""

from __future__ import annotations

import csv
import math

import numpy as np

from puu2r_viz.cli import main
from puu2r_viz.cycle import CycleSpec, plan_cycle
from puu2r_viz.experiments import arrivals
from puu2r_viz.model import MechanismParams
from puu2r_viz.sim import HISTORY_FIELDS, PickPlaceCycle, RunResult

P = MechanismParams()


def _result(t: np.ndarray, err_norm: np.ndarray) -> RunResult:
    sig = {k: np.zeros((len(t), 1, 4)) for k in HISTORY_FIELDS}
    sig["error"][:, 0, 0] = err_norm
    sig["saturated"] = np.zeros((len(t), 1, 4), dtype=bool)
    return RunResult(t, sig, [None])


def test_arrival_figures_follow_their_definitions() -> None:
    """A made-up error history: 1 mm decaying with 10 ms time constant after the place
    arrival: on arrival 1 mm, settled (inside 0.1 mm for good) at 10 ln 10 ms."""
    traj = PickPlaceCycle(plan_cycle(P, CycleSpec(), 0.0), cycles=1)
    t = np.arange(0.0, traj.duration, 1e-3)
    (_, ta, td), (_, tb, _) = traj.arrivals()
    e = np.where(t >= ta, 1e-3 * np.exp(-(t - ta) / 0.01), 0.0)
    e = np.where(t >= tb, 5e-4, e)  # the pick: never settles within its dwell
    place, pick = arrivals(_result(t, e), traj)
    k = int(np.searchsorted(t, ta - 1e-9))
    assert place.end == "place" and abs(place.error_mm - 1e3 * e[k]) < 1e-12
    expect = (math.ceil((ta + 0.01 * math.log(10)) / 1e-3) * 1e-3 - ta) * 1e3
    assert abs(place.settle_ms - expect) < 1e-6, (place.settle_ms, expect)
    kd = int(np.searchsorted(t, td - 1e-9))
    assert abs(place.after_dwell_mm - 1e3 * e[kd]) < 1e-12
    assert pick.end == "pick" and math.isinf(pick.settle_ms) and pick.error_mm == 0.5


def test_cycle_command_writes_its_files(tmp_path) -> None:
    out = tmp_path / "c"
    rc = main(["cycle", "--payload", "0:1:2", "--controller", "aftsmco,pid", "--out", str(out),
               "--quiet"])
    assert rc == 0
    for name in ("cycle.csv", "cycle.md", "cycle_timing.png", "cycle_forces.png",
                 "cycle_errors.png"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader(open(out / "cycle.csv")))
    assert [(r["payload_kg"], r["controller"]) for r in rows] == [
        ("0", "aftsmco"), ("0", "pid"), ("1", "aftsmco"), ("1", "pid")]
    for r in rows:  # the planned figures are the planner's, not a copy of a constant
        plan = plan_cycle(P, CycleSpec(), float(r["payload_kg"]))
        assert abs(float(r["cycle_time_s"]) - plan.cycle_time) < 1e-9
        assert abs(float(r["cycles_per_min"]) * plan.cycle_time - 60.0) < 1e-6
        assert float(r["peak_tau_2_N"]) <= float(r["force_budget_N"]) + 1e-9
    md = (out / "cycle.md").read_text()
    assert "Verdict" in md and "ABB IRB 360" in md and "smoothed 10 ms" in md


def test_cycle_command_refuses_a_bad_cycle_before_writing(tmp_path, capsys) -> None:
    out = tmp_path / "bad"
    assert main(["cycle", "--payload", "2:2:1", "--margin", "0.05", "--out", str(out)]) == 2
    assert "margin" in capsys.readouterr().err and not out.exists()
    assert main(["cycle", "--length", "600", "--out", str(out)]) == 2
    assert "leaves the workspace at x=" in capsys.readouterr().err and not out.exists()
    assert main(["cycle", "--dwell", "35.5", "--out", str(out)]) == 2
    assert "dwell" in capsys.readouterr().err and not out.exists()
