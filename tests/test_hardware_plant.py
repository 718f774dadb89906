"""The hardware plant in the closed loop (PlantConfig's encoder, estimator, delay and
actuator options), each against a route of its own: the applied force is the command of k
periods before, recomputed from the history with the model's Jacobian; the current loop's
force follows the first-order recursion; the pose a controller reads from the encoders is
within the bound cond(J) gives; both loop paths agree; bad options are refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import puu2r_viz as pv
from puu2r_viz.control import Controller, make_controller
from puu2r_viz.sim import (
    PLANT_PRESETS,
    PlantConfig,
    SimConfig,
    Simulator,
    experiment1,
    paper_disturbance,
    plant_preset,
)

P = pv.MechanismParams()


def _run(plant: PlantConfig, name: str = "pid", seconds: float = 0.3, python: bool = False,
         ctrl: Controller | None = None):
    ctrl = ctrl or make_controller(name, P)
    if python:
        ctrl.step = ctrl.step  # an instance attribute: the Python path
        assert ctrl.loop_spec() is None
    return Simulator(P, ctrl, experiment1(), plant, paper_disturbance()).run(seconds)


def _commands(res) -> np.ndarray:
    """The saturated command of each step, J(X)^-T F from the history (F is J^T of it)."""
    J = pv.jacobian(P, res["X"][:, 0])
    return np.linalg.solve(np.swapaxes(J, -1, -2), res["F"][:, 0][..., None])[..., 0]


@pytest.mark.parametrize("python", [False, True])
@pytest.mark.parametrize("k", [1, 3])
def test_a_delay_of_k_periods_shifts_the_applied_force_by_k_steps(k: int, python: bool) -> None:
    res = _run(PlantConfig(payload=1.0, delay_steps=k), python=python)
    assert res.stops[0] is None
    cmd, tau = _commands(res), res["tau"][:, 0]
    assert np.all(tau[:k] == 0.0)  # nothing has arrived yet
    np.testing.assert_allclose(tau[k:], cmd[:-k], rtol=0, atol=1e-9 * np.abs(cmd).max())
    assert np.abs(tau[k:] - cmd[k:]).max() > 1e-3  # it is a shift, not the same force


def test_the_current_loop_follows_the_first_order_recursion() -> None:
    bw = 200.0
    res = _run(PlantConfig(payload=1.0, actuator_bandwidth=bw))
    cmd, tau = _commands(res), res["tau"][:, 0]
    a = np.exp(-2 * np.pi * bw * 1e-3)
    prev = np.vstack([np.zeros((1, 4)), tau[:-1]])
    np.testing.assert_allclose(tau, cmd + (prev - cmd) * a, rtol=0, atol=1e-9)
    assert np.abs(tau - cmd).max() > 1.0  # the lag is visible at 200 Hz


def _recording(name: str = "pid") -> tuple[Controller, list]:
    """A built-in controller on the Python path that keeps what it reads (Xm, Xdm)."""
    ctrl, seen = make_controller(name, P), []
    step = ctrl.step

    def recorded(t, X, Xdot, ref, dt):  # noqa: ANN001, ANN202
        seen.append((X.copy(), Xdot.copy()))
        return step(t, X, Xdot, ref, dt)
    ctrl.step = recorded
    return ctrl, seen


def test_the_encoders_pose_is_within_the_jacobian_bound() -> None:
    res_m = 1e-5
    ctrl, seen = _recording()
    res = _run(PlantConfig(payload=1.0, encoder_resolution=res_m), ctrl=ctrl)
    X = res["X"][:, 0]
    Xm = np.array([x[0] for x, _ in seen])
    assert len(Xm) == len(X)
    Jinv = np.linalg.inv(pv.jacobian(P, X))
    dq_bound = res_m  # |dq|_2 <= sqrt(4) * res / 2
    bound = np.linalg.norm(Jinv, 2, axis=(1, 2)) * dq_bound
    err = np.linalg.norm(Xm - X, axis=1)
    assert np.all(err <= bound * 1.01 + 1e-12)
    assert err.max() > 0.05 * bound.max()  # the quantisation is there
    assert np.all(np.isfinite(np.array([v for _, v in seen])))
    assert np.array_equal(res["X_meas"][:, 0], Xm)  # the history keeps what it read
    ideal = _run(PlantConfig(payload=1.0))
    assert np.array_equal(ideal["X_meas"], ideal["X"])


@pytest.mark.parametrize("name", ["pid", "aftsmco"])
def test_compiled_and_python_paths_agree_on_the_hardware_plant(name: str) -> None:
    plant = dataclasses.replace(PLANT_PRESETS["hardware"], payload=1.0,
                                velocity_estimator="alpha_beta")
    a, b = _run(plant, name), _run(plant, name, python=True)
    for key in ("X", "Xdot", "tau", "F"):
        np.testing.assert_allclose(a[key], b[key], rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(a[key]).max()), err_msg=key)


def test_the_hardware_preset_runs_every_builtin_family_to_the_end() -> None:
    for name in ("pid", "smc", "ctc", "aftsmco"):
        res = _run(dataclasses.replace(plant_preset("hardware"), payload=1.0), name, 1.0)
        assert res.stops[0] is None, (name, res.stops[0])
        assert np.all(np.isfinite(res["X"]))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"encoder_resolution": -1e-6}, "encoder_resolution: must be >= 0"),
    ({"delay_steps": 2.5}, "delay_steps: expected a whole number"),
    ({"delay_steps": 100}, "delay_steps: must be a whole number in"),
    ({"velocity_estimator": "kalman"}, "velocity_estimator: expected one of ideal, difference"),
    ({"actuator_bandwidth": -1.0}, "actuator_bandwidth: must be >= 0"),
])
def test_bad_hardware_options_are_refused_with_the_reason(kwargs, match) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match=match):
        PlantConfig(**kwargs)


def test_a_cutoff_above_nyquist_is_refused_and_changes_nothing() -> None:
    bad = PlantConfig(velocity_estimator="difference", velocity_bandwidth=600.0)
    with pytest.raises(ValueError, match=r"velocity_bandwidth: 600 Hz is not below the "
                                         r"Nyquist rate 500 Hz"):
        Simulator(P, make_controller("pid", P), experiment1(), bad)
    sim = Simulator(P, make_controller("pid", P), experiment1(), PlantConfig(payload=1.0))
    with pytest.raises(ValueError, match="Nyquist"):
        sim.set_plant(bad)
    assert sim.plants == [PlantConfig(payload=1.0)]
    assert Simulator(P, make_controller("pid", P), experiment1(), bad,
                     config=SimConfig(dt=5e-4)).plants == [bad]  # 1 kHz Nyquist at 0.5 ms
    with pytest.raises(ValueError, match="unknown plant preset 'hw'; known: ideal, hardware"):
        plant_preset("hw")


def test_a_preset_in_toml_and_on_the_command_line_records_every_field(tmp_path) -> None:
    import json

    from puu2r_viz.cli import main
    from puu2r_viz.config import ConfigError, config_from_dict

    cfg = config_from_dict({"plant": {"preset": "hardware", "delay_steps": 2}})
    hw = plant_preset("hardware")
    assert cfg.plant == dataclasses.replace(hw, payload=1.0, delay_steps=2)  # payload kept
    with pytest.raises(ConfigError, match=r"\[plant\] unknown plant preset 'x'"):
        config_from_dict({"plant": {"preset": "x"}})
    assert main(["run", "--plant", "hardware", "--duration", "0.05", "--no-figures",
                 "--quiet", "--out", str(tmp_path)]) == 0
    plant = json.loads((tmp_path / "settings.json").read_text())["config"]["plant"]
    assert set(plant) == {f.name for f in dataclasses.fields(PlantConfig)}
    assert plant["encoder_resolution"] == [1e-6] * 4 and plant["delay_steps"] == 1
