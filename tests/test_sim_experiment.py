"""The experiment registry (sim/_experiment.py): the paper's experiments as data, read by
the objective, reproduce, the CLI and the Study tab."""

from __future__ import annotations

import math

import numpy as np
import pytest

from puu2r_viz.sim import EXPERIMENTS, TRAJECTORIES, Experiment, register_experiment
from puu2r_viz.studies import objective_scenarios


def test_the_paper_experiments_as_mechanism_md_states_them() -> None:
    """MECHANISM.md "Experiments": a circle at w = pi rad/s for 10 s, the same at 4 pi for 5 s."""
    assert list(EXPERIMENTS) == ["experiment1", "experiment2"]
    for name, w, T in (("experiment1", math.pi, 10.0), ("experiment2", 4 * math.pi, 5.0)):
        e = EXPERIMENTS[name]
        assert e.duration == T and e.label == TRAJECTORIES[e.trajectory].label
        traj = e.make()
        # one period of the circle later the pose repeats; a quarter period later it does not
        period = 2 * math.pi / w
        X0, X1, Xq = (traj.sample(t)[0] for t in (0.3, 0.3 + period, 0.3 + period / 4))
        np.testing.assert_allclose(X1, X0, atol=1e-12)
        assert np.abs(Xq - X0).max() > 1e-3


def test_a_registered_experiment_joins_the_objective() -> None:
    before = len(objective_scenarios())
    register_experiment(Experiment("hold_still", "hold", "Holding still", "pick_and_place"))
    try:
        scen = objective_scenarios(0.5)
        assert len(scen) == before + 3  # its three payloads
        mine = [s for s in scen if s.label.startswith("hold ")]
        assert [s.label for s in mine] == ["hold 0kg", "hold 1kg", "hold 2kg"]
        assert all(s.experiment == "pick_and_place" for s in mine)
    finally:
        del EXPERIMENTS["hold_still"]
    assert len(objective_scenarios()) == before


def test_an_experiment_of_an_unknown_trajectory_is_refused() -> None:
    with pytest.raises(ValueError, match="trajectory: unknown 'nope'"):
        Experiment("x", "x", "X", "nope")
    assert "x" not in EXPERIMENTS
