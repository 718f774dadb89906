"""Arbitrary input to the public functions: a clear error or a finite answer, never NaN."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import puu2r_viz as pv
from puu2r_viz.config import ConfigError, config_from_dict
from puu2r_viz.control import CONTROLLERS, make_controller
from puu2r_viz.sim import DisturbanceConfig, Hold, PlantConfig, SimConfig, Simulator, experiment1

P = pv.MechanismParams()
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
pose = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1.5, 0.5), st.floats(-4, 4))


@settings(max_examples=300, deadline=None)
@given(st.tuples(anything, anything, anything, anything))
def test_model_functions_raise_clearly_or_return_finite(X):
    for f in (pv.inverse_kinematics, pv.jacobian, pv.hessian, pv.mass_matrix, pv.gravity_vector,
              pv.jacobian6):
        try:
            out = f(P, np.array(X))
        except ValueError as exc:  # WorkspaceError is a ValueError
            assert str(exc)
        else:
            assert np.all(np.isfinite(out))


@settings(max_examples=200, deadline=None)
@given(pose)
def test_margins_and_forward_dynamics_never_nan(X):
    m = pv.workspace_margins(P, np.array(X))
    for v in (m.stroke, m.discriminant, m.condition, m.constraint):
        assert not np.any(np.isnan(v))
    try:
        a = pv.forward_dynamics(P, np.array(X), np.zeros(4), np.zeros(4))
    except pv.WorkspaceError:
        assert not m.reachable
    else:
        assert np.all(np.isfinite(a))


@settings(max_examples=100, deadline=None)
@given(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)))
def test_forward_kinematics_solves_or_raises(q):
    try:
        X = pv.forward_kinematics(P, np.array(q))
    except pv.ForwardKinematicsError as exc:
        assert "no pose" in str(exc)
    else:
        np.testing.assert_allclose(pv.inverse_kinematics(P, X), q, atol=1e-8)


scalar = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10),
                   st.text(max_size=3), st.booleans(), st.none(),
                   st.lists(st.floats(-10, 10), max_size=5))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["mechanism", "plant", "disturbance", "run", "gains.pid",
                        "gains.aftsmco"]),
       st.sampled_from(["L", "W", "payload", "mass_mismatch", "amplitude", "frequency",
                        "noise_std", "dt", "seed", "controller", "experiment", "duration",
                        "kp", "k1", "g2", "lambda_o", "unknown_key", "substeps"]),
       scalar)
def test_config_either_valid_or_a_config_error(section, key, value):
    data: dict = {}
    if section.startswith("gains."):
        data["gains"] = {section.split(".")[1]: {key: value}}
    else:
        data[section] = {key: value}
    try:
        cfg = config_from_dict(data)
    except ConfigError as exc:
        assert section.split(".")[0] in str(exc) or "section" in str(exc)
    else:
        # an accepted config builds a simulator whose first steps are finite
        ctrl = make_controller(cfg.controller, cfg.mechanism, cfg.preset(cfg.controller).gains)
        try:
            sim = Simulator(cfg.mechanism, ctrl, cfg.trajectory(), cfg.plant, cfg.disturbance,
                            cfg.sim)
        except ValueError as exc:  # unreachable reference or an oversized history
            assert str(exc)
            return
        sim.run(min(0.02, cfg.duration or 0.02))
        assert np.all(np.isfinite(sim.X))


def _gain_sets(name):
    gtype = CONTROLLERS[name].gains_type
    fields = [f for f in dataclasses.fields(gtype) if f.type != "bool"]
    return st.fixed_dictionaries({f.name: st.floats(1e-3, 1e5) for f in fields})


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_arbitrary_gains_never_write_nan(name):
    @settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(_gain_sets(name))
    def check(values):
        gtype = CONTROLLERS[name].gains_type
        try:
            gains = gtype(**values)
        except ValueError:
            return
        sim = Simulator(P, make_controller(name, P, gains), experiment1(), PlantConfig(payload=1),
                        DisturbanceConfig(amplitude=(5, 5, 5, 0.2)))
        res = sim.run(0.3)
        for k, v in res.signals.items():
            assert np.all(np.isfinite(v.astype(float))), k
        if res.stops[0] is not None:
            assert res.stops[0].message and math.isfinite(res.stops[0].time)

    check()


def test_extreme_plant_and_disturbance_stop_cleanly():
    sim = Simulator(P, make_controller("pid", P), Hold(),
                    PlantConfig(payload=1e4, mass_mismatch=10.0, viscous=1e6, coulomb=1e6,
                                noise_pos=(1.0, 1.0, 1.0, 1.0)),
                    DisturbanceConfig(amplitude=(1e9, 1e9, 1e9, 1e9), frequency=(1e4,) * 4),
                    SimConfig())
    res = sim.run(0.5)
    assert res.stops[0] is not None
    for v in res.signals.values():
        assert np.all(np.isfinite(v.astype(float)))
    sim.reset()
    assert sim.alive.all()


def test_a_long_held_move_is_checked_to_its_end() -> None:
    """Found here: a held move longer than the 10 s check horizon was checked only for
    10 s, so a far target was accepted and a later reset failed (sim fix)."""
    from puu2r_viz.model import MechanismParams, WorkspaceError
    from puu2r_viz.sim import check_trajectory, point_to_point

    P = MechanismParams()
    far = point_to_point(P.home_pose, np.array([3.0, 0.0, 2.0, 0.0]), start_time=0.02,
                         hold=True)
    assert sum(far.durations) > 10
    with pytest.raises(WorkspaceError):
        check_trajectory(P, far)
    huge = point_to_point(P.home_pose, np.array([1e6, 1e6, 1e6, 0.0]), hold=True)
    with pytest.raises(WorkspaceError):  # bounded samples, not 25 GiB
        check_trajectory(P, huge)
