"""The one resolver of a controller spec (control/_resolve.py): a family id, a preset, a run
configuration (a tuning's best.toml), a user file.py:Class; no registry changes."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from puu2r_viz.cli import main
from puu2r_viz.config import Config, ConfigError, config_from_dict
from puu2r_viz.control import (
    CONTROLLERS,
    PRESETS,
    SMCGains,
    get_preset,
    make_controller,
)
from puu2r_viz.model import MechanismParams

MECH = MechanismParams()
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "my_controller.py"


def _pid_file(tmp_path: Path, stem: str, kp: float | None) -> Path:
    cfg = Config(controller="pid")
    if kp is not None:
        cfg = cfg.with_gains("pid", dataclasses.replace(PRESETS["pid"].gains, kp=kp))
    f = tmp_path / f"{stem}.toml"
    f.write_text(cfg.to_toml())
    return f


def test_names_resolve_to_their_family_and_gains() -> None:
    assert get_preset("smc_bl").gains.boundary == (0.01, 0.01, 0.01, 0.025)
    assert get_preset(" SMC ").is_family and get_preset("smc").gains == SMCGains()
    assert isinstance(make_controller("smc_robust", MECH).gains, SMCGains)
    assert make_controller("smc_robust", MECH).gains.k == PRESETS["smc_robust"].gains.k
    mine = SMCGains(k=1.0)
    assert get_preset("smc_robust", gains={"smc_robust": mine}).gains == mine
    with pytest.raises(ValueError, match="unknown controller or preset 'lqr'.*smc_robust"):
        get_preset("lqr")


def test_config_reads_presets_through_the_resolver() -> None:
    cfg = config_from_dict({"run": {"controller": "smc_bl"}})
    pr = cfg.preset()
    assert pr.controller == "smc" and pr.gains == PRESETS["smc_bl"].gains
    cfg = config_from_dict({"run": {"controller": "smc_bl"}, "gains": {"smc_bl": {"lam": 30.0}}})
    assert cfg.preset().gains.lam == (30.0,) * 4
    assert cfg.preset().gains.boundary == PRESETS["smc_bl"].gains.boundary
    with pytest.raises(ConfigError, match=r"\[gains.nope\]: unknown controller or preset"):
        config_from_dict({"gains": {"nope": {"kp": 1.0}}})


def test_a_tuning_file_is_a_preset_named_after_it(tmp_path: Path) -> None:
    before = (dict(CONTROLLERS), dict(PRESETS))
    best = get_preset(str(_pid_file(tmp_path, "best", 1000.0)))
    assert (best.name, best.controller, best.gains.kp) == ("best", "pid", (1000.0,) * 4)
    # a stem naming a preset or a controller is kept apart from it
    assert get_preset(str(_pid_file(tmp_path, "smc_robust", 1000.0))).name == "smc_robust.toml"
    # the preset's own gains: the preset's own name
    assert get_preset(str(_pid_file(tmp_path, "plain", None))) == PRESETS["pid"]
    assert (dict(CONTROLLERS), dict(PRESETS)) == before  # nothing registered
    with pytest.raises(ValueError, match=r"broken\.toml: not valid TOML"):
        (tmp_path / "broken.toml").write_text("[run\n")
        get_preset(str(tmp_path / "broken.toml"))
    with pytest.raises(ValueError, match=r"bad\.toml: \[gains.pid\] "):
        (tmp_path / "bad.toml").write_text("[run]\ncontroller = 'pid'\n[gains.pid]\nkp = -1\n")
        get_preset(str(tmp_path / "bad.toml"))


def test_run_takes_a_tuning_file_as_its_controller(tmp_path: Path) -> None:
    f = _pid_file(tmp_path, "best", 1234.0)
    out = tmp_path / "r"
    assert main(["run", "--controller", str(f), "--duration", "0.05", "--no-figures",
                 "--quiet", "--out", str(out)]) == 0
    run = json.loads((out / "settings.json").read_text())["run"]
    assert run["controller"] == "pid" and run["gains"]["kp"] == [1234.0] * 4


def test_a_config_naming_a_user_file_registers_nothing(tmp_path: Path) -> None:
    (tmp_path / "mine.py").write_text(EXAMPLE.read_text().replace('"pd_gravity"', '"mine_r"'))
    cfg = Config(controller="nothere.py:X")  # the form is checked, nothing imported
    with pytest.raises(ConfigError, match="no such file"):
        cfg.preset()
    with pytest.raises(ConfigError, match="expected path/to/file.py:ClassName"):
        Config(controller="mine.py:")
    cfg = config_from_dict({"run": {"controller": f"{tmp_path / 'mine.py'}:PDGravity"},
                            "gains": {"mine_r": {"kp": 7000.0}}})
    assert cfg.preset().name == "mine_r" and cfg.preset("mine_r").gains.kp[0] == 7000.0
    assert "mine_r" not in CONTROLLERS and "mine_r" not in PRESETS
