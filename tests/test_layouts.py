"""Layouts as data: the pinwheel is MECHANISM.md's table, the registry, the refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from model_support import LAYOUT_PARAMS

import puu2r_viz as pv
from puu2r_viz.model import LayoutKind, layout_kind
from puu2r_viz.model._layout import N_PARAMS, P_CHAINS, P_L, P_W

P = pv.MechanismParams()


def test_pinwheel_is_the_mechanism_md_table():
    W, r, s = P.W, P.r, P.s
    ch = P.chains
    assert P.layout == "pinwheel" and ch.name == "pinwheel"
    np.testing.assert_array_equal(ch.c, [[0, W, 0], [W, 0, 0], [0, -W, 0], [-W, 0, 0]])
    np.testing.assert_array_equal(ch.u, [[1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(ch.attachment, [[-r, s, 0], [r, s, 0], [r, -s, 0],
                                                  [-r, -s, 0]])
    np.testing.assert_array_equal(ch.sigma, [-1, 1, 1, -1])
    np.testing.assert_array_equal(ch.a, [[1, 0, 0], [0, 1, 0], [0, 1, 0], [1, 0, 0]])
    np.testing.assert_array_equal(ch.L, [P.L] * 4)


def test_vector_keeps_the_scalar_indices_and_appends_the_layout():
    v = P.vector
    assert v.shape == (N_PARAMS,) and N_PARAMS == P_CHAINS + 60
    assert v[P_W] == P.W and v[P_L] == P.L
    np.testing.assert_array_equal(v[P_CHAINS:], P.chains.vector())


@pytest.mark.parametrize("name", list(LAYOUT_PARAMS))
def test_every_layout_is_valid_at_home(name):
    p = LAYOUT_PARAMS[name]
    u = np.array(p.chains.rail_direction)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-15)
    m = pv.workspace_margins(p, p.home_pose)
    assert m.reachable and m.constraint > 0.1 and m.condition < 5.0
    assert p == pv.MechanismParams.from_dict(p.to_dict())


def test_the_roof_tilts_its_rails_down_outwards():
    p = LAYOUT_PARAMS["roof"]
    pts = pv.mechanism_points(p, p.home_pose)
    # the slider on the working side of each rail sits below the rail's zero point, at
    # |q| sin(tilt) (the angle between each rail and the base plane)
    np.testing.assert_allclose(pts.A[:, 2], -np.abs(pts.q) * np.sin(p.rail_tilt), atol=1e-15)
    assert np.all(pts.A[:, 2] < -0.1)


def test_parallel_rails_all_along_x():
    p = LAYOUT_PARAMS["parallel"]
    np.testing.assert_array_equal(p.chains.u, np.tile([1.0, 0, 0], (4, 1)))
    pts = pv.mechanism_points(p, p.home_pose)
    np.testing.assert_allclose(pts.A[:, 1], [p.W, p.W, -p.W, -p.W], atol=0)


def test_unknown_layout_lists_the_known_ones():
    with pytest.raises(ValueError, match="layout: unknown layout 'delta'; known: parallel, "
                                         "pinwheel, roof"):
        dataclasses.replace(P, layout="delta")
    with pytest.raises(ValueError, match="known: parallel"):
        layout_kind(3)


def _custom(monkeypatch, **changes):
    """A layout kind 'custom': the pinwheel with some fields changed."""
    def build(p):
        return dataclasses.replace(LAYOUT_PARAMS["pinwheel"].chains, name="custom", **changes)
    monkeypatch.setitem(pv.LAYOUTS, "custom", LayoutKind("custom", "test", build))


def test_bars_that_could_turn_are_refused(monkeypatch):
    _custom(monkeypatch, first_axis=((0.0, 0.0, 1.0),) * 4)  # vertical: the count gives 6
    with pytest.raises(ValueError, match="layout: the bars of layout 'custom' cannot translate"):
        dataclasses.replace(P, layout="custom")
    _custom(monkeypatch, first_axis=((1.0, 0.0, 0.0),) * 4)  # all along X
    with pytest.raises(ValueError, match="cannot translate.*singular at home"):
        dataclasses.replace(P, layout="custom")


def test_assembly_mode_without_solution_at_home_is_refused(monkeypatch):
    _custom(monkeypatch, sigma=(1.0, 1.0, 1.0, -1.0))
    with pytest.raises(ValueError, match=r"assembly mode sigma = \+1 of chain 1 .* no solution "
                                         r"at home inside the stroke.*other mode gives "
                                         r"q = -0.4416 m"):
        dataclasses.replace(P, layout="custom")


def test_unreachable_home_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="home: .* outside the workspace.*mm short"):
        dataclasses.replace(P, layout="roof", L=0.3)
    with pytest.raises(ValueError, match="home: .*beyond its stroke"):
        dataclasses.replace(P, layout="roof", stroke_max=0.5)
    with pytest.raises(ValueError, match="rail_tilt"):
        dataclasses.replace(P, rail_tilt=2.0)


@pytest.mark.parametrize("field,value,msg", [
    ("rail_direction", ((1.0, 1.0, 0.0),) * 4, "rail_direction: chain 1's vector .* not a unit"),
    ("first_axis", ((0.0, 0.0, 0.0),) * 4, "first_axis"),
    ("arm_length", (0.5, 0.5, -0.5, 0.5), "arm_length"),
    ("sigma", (1.0, 0.0, 1.0, -1.0), "sigma"),
    ("stroke_side", (1.0, 1.0, 1.0), "stroke_side"),
    ("rail_zero", ((0.0, np.nan, 0.0),) * 4, "rail_zero"),
    ("name", "", "name"),
])
def test_layout_fields_are_checked_by_name(field, value, msg):
    with pytest.raises(ValueError, match=msg):
        dataclasses.replace(P.chains, **{field: value})


@pytest.mark.parametrize("name", list(LAYOUT_PARAMS))
def test_the_simulator_and_a_model_based_controller_run_on_every_layout(name):
    """The plant (RK4 of the forward dynamics) and the controllers' nominal model (the
    compiled control laws) read the same layout: computed torque tracks Experiment 1."""
    from puu2r_viz.control import make_controller
    from puu2r_viz.sim import PlantConfig, Simulator, experiment1

    p = LAYOUT_PARAMS[name]
    res = Simulator(p, make_controller("ctc", p), experiment1(), PlantConfig()).run(1.0)
    assert res.stops[0] is None
    late = res.t > 0.5
    assert np.abs(res["error"][late, 0, :3]).max() < 2e-5  # m (about 2 um seen)


def test_layout_and_tilt_round_trip_through_toml(tmp_path):
    p = dataclasses.replace(P, layout="roof", rail_tilt=0.2)
    f = tmp_path / "m.toml"
    p.save_toml(f)
    assert 'layout = "roof"' in f.read_text()
    q = pv.MechanismParams.load_toml(f)
    assert q == p
    np.testing.assert_array_equal(q.vector, p.vector)
