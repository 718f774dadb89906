"""puu2r_viz.metrics: the running accumulator (fed in chunks) == the batch function == an
independent numpy computation from the recorded history of a real run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from puu2r_viz.control import make_controller
from puu2r_viz.metrics import RunningMetrics, metrics, result_metrics
from puu2r_viz.model import MechanismParams
from puu2r_viz.sim import PlantConfig, SimConfig, Simulator, experiment2, paper_disturbance


@pytest.fixture(scope="module")
def run():
    p = MechanismParams()
    sim = Simulator(p, make_controller("smc", p), experiment2(), PlantConfig(payload=1.0),
                    paper_disturbance(), SimConfig())
    return sim.run(1.6)


def _by_hand(t, e, tau):
    """The figures of README / MECHANISM.md written out directly."""
    late = t >= 1.0 - 1e-9
    pos = np.sqrt(e[:, 0] ** 2 + e[:, 1] ** 2 + e[:, 2] ** 2)
    return {
        "cost": math.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2 + e[:, 2] ** 2 + e[:, 3] ** 2)),
        "cost_after_1s": math.sqrt(np.mean((e[late] ** 2).sum(axis=1))),
        "rms_x_mm": 1e3 * math.sqrt(np.mean(e[:, 0] ** 2)),
        "rms_alpha_mrad": 1e3 * math.sqrt(np.mean(e[:, 3] ** 2)),
        "max_y_mm": 1e3 * np.max(np.abs(e[:, 1])),
        "max_alpha_mrad": 1e3 * np.max(np.abs(e[:, 3])),
        "max_pos_error_mm": 1e3 * pos.max(),
        "max_pos_error_after_1s_mm": 1e3 * pos[late].max(),
        "chattering_N": sum(abs(tau[k, j] - tau[k - 1, j]) for k in range(1, len(tau))
                            for j in range(4)) / (4 * (len(tau) - 1)),
    }


@pytest.mark.parametrize("chunk", [1, 137, 1000, 10**6])
def test_accumulator_in_chunks_equals_batch_and_numpy(run, chunk):
    t, e, tau = run.t, run["error"][:, 0], run["tau"][:, 0]
    acc = RunningMetrics()
    for k in range(0, len(t), chunk):
        acc.update(t[k:k + chunk], e[k:k + chunk], tau[k:k + chunk])
    batch, running = result_metrics(run), acc.result()
    for name, value in _by_hand(t, e, tau).items():
        assert getattr(batch, name) == pytest.approx(value, rel=1e-9), name
    assert running.as_dict() == pytest.approx(batch.as_dict(), rel=1e-9)
    fig = acc.figures()
    assert fig["jc"] == pytest.approx(batch.cost, rel=1e-12)
    assert fig["max_error_mm"] == pytest.approx([batch.max_x_mm, batch.max_y_mm, batch.max_z_mm,
                                                 batch.max_alpha_mrad])
    assert fig["max_pos_error_mm"] == pytest.approx(batch.max_pos_error_mm)
    assert fig["steps"] == len(t)


def test_max_error_per_axis_and_norm_are_distinct_figures():
    t = np.array([0.0, 1.0])
    e = np.array([[3e-3, 4e-3, 0.0, 0.0], [0.0, 0.0, 0.0, 2e-3]])
    m = metrics(t, e, np.zeros((2, 4)))
    assert (m.max_x_mm, m.max_y_mm, m.max_alpha_mrad) == pytest.approx((3.0, 4.0, 2.0))
    assert m.max_pos_error_mm == pytest.approx(5.0)  # the norm, not the largest axis
    assert m.max_pos_error_after_1s_mm == pytest.approx(0.0)


def test_no_samples_is_nan_and_none_in_the_figures():
    m = metrics(np.zeros(0), np.zeros((0, 4)), np.zeros((0, 4)))
    assert math.isnan(m.cost) and math.isnan(m.max_pos_error_mm) and m.chattering_N == 0.0
    fig = RunningMetrics().figures()
    assert fig["jc"] is None and fig["jc_after_1s"] is None and fig["steps"] == 0


def test_batched_accumulator_equals_one_per_scenario(run):
    """RunningMetrics(batch=B) fed pieces of B histories, each counted up to its own stop,
    equals B single accumulators fed only their counted rows (the studies' two routes)."""
    t, e, tau = run.t, run["error"][:, 0], run["tau"][:, 0]
    n = len(t)
    E = np.stack([e, 0.5 * e, e[::-1], 2 * e], 1)
    F = np.stack([tau, tau[::-1], 3 * tau, tau], 1)
    ends = [n, 700, 1, 0]  # rows counted per scenario: all, a stop mid-run, one row, none
    acc = RunningMetrics(batch=4)
    singles = [RunningMetrics() for _ in ends]
    for k in range(0, n, 137):
        rows = np.arange(k, min(n, k + 137))
        valid = rows[:, None] < np.array(ends)[None, :]
        acc.update(t[rows], E[rows], F[rows], valid)
        for b, one in enumerate(singles):
            r = rows[valid[:, b]]
            one.update(t[r], E[r, b], F[r, b])
    for b, one in enumerate(singles):
        assert acc.result(b).as_dict() == pytest.approx(one.result().as_dict(), rel=1e-12,
                                                        nan_ok=True), b
    assert math.isnan(acc.result(3).cost) and acc.result(2).chattering_N == 0.0
