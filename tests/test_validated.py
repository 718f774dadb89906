"""puu2r_viz.validated (the configuration base) and puu2r_viz.tomlio (the TOML writer)."""

from __future__ import annotations

import dataclasses

import pytest

from puu2r_viz.config import Config, ConfigError
from puu2r_viz.control import Gains, PIDGains
from puu2r_viz.model import MechanismParams
from puu2r_viz.sim import DisturbanceConfig, PlantConfig, SimConfig
from puu2r_viz.tomlio import dumps_toml, tomllib
from puu2r_viz.validated import Validated


def test_every_config_shares_the_neutral_base_not_the_gains():
    for cls in (PlantConfig, SimConfig, DisturbanceConfig, Gains):
        assert issubclass(cls, Validated)
    for cls in (PlantConfig, SimConfig, DisturbanceConfig):
        assert not issubclass(cls, Gains)


def test_integer_fields_are_int():
    s = SimConfig(substeps=3.0, seed=7)
    assert type(s.substeps) is int and type(s.seed) is int and (s.substeps, s.seed) == (3, 7)
    assert type(SimConfig().substeps) is int
    for bad in (2.5, True, "2"):
        with pytest.raises(ValueError, match="substeps"):
            SimConfig(substeps=bad)
    assert type(PIDGains(kp=1).kp[0]) is float


def test_payload_only_in_the_plant():
    with pytest.raises(ConfigError, match=r"belongs in \[plant\]"):
        Config(mechanism=dataclasses.replace(MechanismParams(), payload=1.0))
    assert "payload" not in Config().to_dict()["mechanism"]
    assert Config().to_dict()["plant"]["payload"] == 1.0


def test_toml_writer_round_trips_through_tomllib():
    data = {"a": 1, "b": 2.5, "c": True, "d": "x\"y", "e": [1.0, 2.0],
            "t": {"u": [0.0], "v": {"w": -1e-9}}}
    assert tomllib.loads(dumps_toml(data)) == data
    cfg = Config().with_gains("pid", PIDGains(kp=2.0))
    assert tomllib.loads(cfg.to_toml()) == cfg.to_dict()
    assert "gains" not in tomllib.loads(Config().to_toml())  # an empty table is left out
    p = dataclasses.replace(MechanismParams(), L=0.52)
    assert tomllib.loads(p.to_toml())["mechanism"] == p.to_dict()
