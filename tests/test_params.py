"""MechanismParams: defaults, validation naming the field, TOML round trip."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import puu2r_viz as pv


def test_defaults_are_mechanism_md():
    p = pv.MechanismParams()
    assert (p.W, p.L, p.e, p.r, p.s) == (0.25, 0.5, 0.08, 0.06, 0.05)
    np.testing.assert_array_equal(p.stroke_limits(), [[-0.8, -0.05], [0.05, 0.8], [0.05, 0.8],
                                                     [-0.8, -0.05]])
    assert p.home == (0.0, 0.0, -0.3, 0.0) and p.force_limit == 150.0


@pytest.mark.parametrize("field,value,msg", [
    ("m_arm", -0.1, "m_arm"), ("L", 0.0, "L"), ("stroke_min", 0.9, "stroke_min"),
    ("payload", float("nan"), "payload"), ("W", "abc", "W"), ("home", (0, 0), "home"),
    ("gravity", True, "gravity"),
])
def test_invalid_values_name_the_field(field, value, msg):
    with pytest.raises(ValueError, match=msg):
        dataclasses.replace(pv.MechanismParams(), **{field: value})


def test_toml_round_trip(tmp_path):
    p = dataclasses.replace(pv.MechanismParams(), payload=1.5, L=0.52, home=(0.01, 0, -0.3, 0.1))
    f = tmp_path / "m.toml"
    p.save_toml(f)
    assert pv.MechanismParams.load_toml(f) == p


def test_unknown_key_and_bad_toml(tmp_path):
    with pytest.raises(ValueError, match="unknown mechanism parameter.*lenght"):
        pv.MechanismParams.from_dict({"lenght": 0.5})
    f = tmp_path / "bad.toml"
    f.write_text("[mechanism\nL = ")
    with pytest.raises(ValueError, match="not valid TOML"):
        pv.MechanismParams.load_toml(f)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        pv.MechanismParams().L = 1.0  # type: ignore[misc]
