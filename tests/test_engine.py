"""The compiled loop against the Python-stepped one, per-scenario seeds, user controllers."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from puu2r_viz.config import ConfigError, load_config
from puu2r_viz.control import (
    CONTROLLERS,
    PIDGains,
    UserControllerError,
    load_controller,
    make_controller,
    register_controller,
)
from puu2r_viz.model import MechanismParams
from puu2r_viz.sim import (
    DisturbanceConfig,
    PlantConfig,
    SimConfig,
    Simulator,
    experiment1,
    paper_disturbance,
)

P = MechanismParams()
ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "my_controller.py"
NOISY = PlantConfig(payload=1.0, noise_pos=(1e-5,) * 3 + (1e-4,),
                    noise_vel=(1e-3,) * 3 + (1e-2,))
NOISY_DIST = dataclasses.replace(paper_disturbance(), noise_std=(1.0, 1.0, 1.0, 0.02))


def _python_path(ctrl):
    """The same controller, forced onto the Python path (an instance-level step wrapper)."""
    ctrl.step = ctrl.step  # an instance attribute: loop_spec() is None from now on
    assert ctrl.loop_spec() is None
    return ctrl


@pytest.mark.parametrize("name", ["pid", "smc", "ctc", "tsm", "tsmo", "aftsmco", "sta", "adrc"])
def test_compiled_equals_python_path_with_noise_and_gain_change(name: str) -> None:
    """Both paths, same per-scenario streams: measurement and disturbance noise, a mid-run
    gain change (it takes effect at the next control step on both)."""
    runs = []
    for python in (False, True):
        ctrl = make_controller(name, P, batch=2)
        if python:
            _python_path(ctrl)
        plants = [NOISY, dataclasses.replace(NOISY, payload=2.0, seed=7)]
        sim = Simulator(P, ctrl, experiment1(), plants, NOISY_DIST)
        assert sim.compiled is not python
        for _ in range(3):
            sim.step()
        sim.advance(40)
        g = ctrl.gains_type()
        first = dataclasses.fields(g)[0].name
        bigger = tuple(1.2 * np.asarray(getattr(g, first)))
        ctrl.set_gains(dataclasses.replace(g, **{first: bigger}))
        sim.run(0.3)
        runs.append(sim.result())
    a, b = runs
    for key in ("X", "Xdot", "tau", "F_d", "q"):
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-9, err_msg=key)
    np.testing.assert_array_equal(a.t, b.t)


def test_scenario_alone_equals_scenario_in_a_batch() -> None:
    """Issue 10: a noisy PID scenario (1 kg, 10 um / 1 mm/s) run alone and run second in a
    batch of two (with another neighbour) gives the same history."""
    plant = PlantConfig(payload=1.0, noise_pos=(1e-5,) * 4, noise_vel=(1e-3,) * 4, seed=3)
    other = PlantConfig(payload=0.0, noise_pos=(2e-5,) * 4, noise_vel=(1e-3,) * 4, seed=11)
    for dist in (paper_disturbance(), NOISY_DIST):
        alone = Simulator(P, make_controller("pid", P), experiment1(), plant, dist).run(1.0)
        batch = Simulator(P, make_controller("pid", P, batch=2), experiment1(), [other, plant],
                          dist).run(1.0)
        big = Simulator(P, make_controller("pid", P, batch=20), experiment1(),
                        [other] * 13 + [plant] + [other] * 6, dist).run(1.0)  # the parallel loop
        np.testing.assert_array_equal(alone["X"][:, 0], batch["X"][:, 1])
        np.testing.assert_array_equal(alone["X"][:, 0], big["X"][:, 13])
        assert np.abs(batch["X"][:, 0] - batch["X"][:, 1]).max() > 1e-6  # neighbours differ


def test_seed_changes_the_noise_and_reset_repeats_it() -> None:
    runs = [Simulator(P, make_controller("pid", P), experiment1(),
                      dataclasses.replace(NOISY, seed=s)).run(0.2)["X"] for s in (0, 0, 1)]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.abs(runs[0] - runs[2]).max() > 1e-7
    with pytest.raises(ValueError, match="seed"):
        PlantConfig(seed=1.5)


def test_stop_mid_chunk_freezes_only_that_scenario() -> None:
    plants = [PlantConfig(payload=0.0), PlantConfig(payload=40.0)]  # the heavy one diverges
    res = Simulator(P, make_controller("pid", P, batch=2), experiment1(), plants,
                    paper_disturbance(), SimConfig(max_position_error=0.005)).run(1.0)
    assert res.stops[0] is None and res.stops[1] is not None
    k = int(round(res.stops[1].time / 1e-3))
    assert np.all(res["X"][k + 1:, 1] == res["X"][k + 1, 1])
    assert np.all(res["tau"][k + 1:, 1] == 0.0) and len(res.t) == 1000


def _scaled_runs(name: str, scales: list[float], python: bool, duration: float = 0.6):
    """Scenario b with PlantConfig.disturbance_scale = scales[b] in one batch, and each
    alone with its DisturbanceConfig ``.scaled``: (batch result, [alone results])."""
    plants = [dataclasses.replace(NOISY, disturbance_scale=a, seed=b)
              for b, a in enumerate(scales)]

    def run(batch_plants, dist):
        ctrl = make_controller(name, P, batch=len(batch_plants))
        if python:
            _python_path(ctrl)
        return Simulator(P, ctrl, experiment1(), batch_plants, dist,
                         SimConfig(max_position_error=0.01)).run(duration)
    alone = [run([dataclasses.replace(p, disturbance_scale=1.0)], NOISY_DIST.scaled(a))
             for p, a in zip(plants, scales, strict=True)]
    return run(plants, NOISY_DIST), alone


@pytest.mark.parametrize(("name", "python"), [("aftsmco", False), ("pid", False),
                                              ("pid", True)])
def test_disturbance_scale_equals_the_scaled_disturbance(name: str, python: bool) -> None:
    """A scenario with disturbance_scale = a runs as one whose DisturbanceConfig is
    ``.scaled(a)`` (sinusoids, noise), alone and in a batch, on both paths; 16 scenarios
    take the parallel loop, and the 40x one diverges (its frozen rows keep its scaled F_d)."""
    scales = [0.0, 1.0, 2.5, 40.0] + [0.5 * k for k in range(12 if not python else 0)]
    batch, alone = _scaled_runs(name, scales, python)
    assert batch.stops[3] is not None and all(s is None for s in batch.stops[:3])
    for b, one in enumerate(alone):
        assert (one.stops[0] is None) == (batch.stops[b] is None)
        if one.stops[0] is not None:  # a run alone ends at its stop
            assert one.stops[0].time == batch.stops[b].time
        n = len(one.t)
        for key in ("X", "Xdot", "error", "tau", "F_d"):
            # 1e-12 in SI, of the signal's size for the forces (tens of N): (a A) sin and
            # (A sin) a round differently
            tol = 1e-12 * max(1.0, np.abs(one[key]).max())
            np.testing.assert_allclose(batch[key][:n, b], one[key][:, 0], rtol=0, atol=tol,
                                       err_msg=f"{key} of scale {scales[b]}")
    assert np.all(batch["F_d"][:, 0] == 0.0)
    k = len(alone[3].t)  # the frozen rows after the stop still carry 40 x F_d
    assert np.abs(batch["F_d"][k:, 3]).max() > 40 * 4.0


def test_disturbance_scale_is_validated() -> None:
    for bad in (-1.0, float("nan"), 1e7, "2"):
        with pytest.raises(ValueError, match="disturbance_scale"):
            PlantConfig(disturbance_scale=bad)


# --- controllers users write ---------------------------------------------------------------

def _write(tmp_path: Path, body: str, name: str = "ctrl.py") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


_GOOD = '''
    from dataclasses import dataclass
    from typing import ClassVar
    import numpy as np
    from puu2r_viz.control import Axis, Controller, Gains

    @dataclass(frozen=True)
    class G(Gains):
        kp: Axis = (9000.0, 9000.0, 9000.0, 50.0)
        kd: Axis = (300.0, 300.0, 300.0, 1.5)

    class {cls}(Controller):
        name: ClassVar[str] = "{name}"
        label: ClassVar[str] = "user PD"
        gains_type: ClassVar[type] = G

        def reset(self, X, Xdot):
            self.calls = 0

        def step(self, t, X, Xdot, ref, dt):
            self.calls += 1
            {body}
            return self._g["kp"] * (ref.X - X) + self._g["kd"] * (ref.Xdot - Xdot)
'''


def test_example_controller_runs_and_tracks() -> None:
    cls = load_controller(f"{EXAMPLE}:PDGravity")
    assert "pd_gravity" not in CONTROLLERS  # loading registers nothing
    assert load_controller(f"{EXAMPLE}:PDGravity") is cls  # the file is imported once
    sim = Simulator(P, make_controller(f"{EXAMPLE}:PDGravity", P), experiment1(),
                    PlantConfig(payload=1.0), paper_disturbance())
    assert not sim.compiled
    res = sim.run(2.0)
    assert res.stops[0] is None
    assert np.abs(res["error"][1000:, 0, :3]).max() < 5e-3


def test_user_file_errors_name_the_file(tmp_path: Path) -> None:
    bad = _write(tmp_path, "def broken(:\n    pass\n", "syntax.py")
    with pytest.raises(UserControllerError, match=r"syntax\.py:1: syntax error"):
        load_controller(f"{bad}:X")
    good = _write(tmp_path, _GOOD.format(cls="U", name="user_a", body="pass"), "good.py")
    with pytest.raises(UserControllerError, match=r"good\.py: no class 'Nope'; controllers "
                                                  r"there: U"):
        load_controller(f"{good}:Nope")
    with pytest.raises(UserControllerError, match=r"good\.py: 'G' is not a subclass"):
        load_controller(f"{good}:G")
    with pytest.raises(UserControllerError, match="no such file"):
        load_controller(f"{tmp_path}/missing.py:U")
    raising = _write(tmp_path, "raise RuntimeError('boom')\n", "raising.py")
    with pytest.raises(UserControllerError, match=r"raising\.py: importing it failed: "
                                                  r"RuntimeError: boom"):
        load_controller(f"{raising}:U")
    taken = _write(tmp_path, _GOOD.format(cls="V", name="pid", body="pass"), "v.py")
    with pytest.raises(UserControllerError, match="taken by"):
        make_controller(f"{taken}:V", P)
    with pytest.raises(UserControllerError, match="taken by"):
        register_controller(load_controller(f"{taken}:V"))
    assert CONTROLLERS["pid"].__module__ == "puu2r_viz.control._pid"


@pytest.mark.parametrize(("body", "kind", "text", "rows"), [
    ("if self.calls > 5: raise RuntimeError('bad step')", "controller", "bad step", 5),
    ("X = X * (np.nan if self.calls > 5 else 1.0)", "nonfinite", "non-finite force", 6),
])
def test_user_step_that_fails_stops_the_run_with_the_file(tmp_path: Path, body: str, kind: str,
                                                          text: str, rows: int) -> None:
    f = _write(tmp_path, _GOOD.format(cls="W", name=f"user_{kind}", body=body), f"{kind}.py")
    sim = Simulator(P, make_controller(f"{f}:W", P), experiment1(), PlantConfig(payload=1.0))
    res = sim.run(0.1)
    assert res.stops[0] is not None and res.stops[0].kind == kind
    assert text in res.stops[0].message and str(f) in res.stops[0].message
    assert np.all(np.isfinite(res["X"])) and len(res.t) == rows


def test_user_controller_from_cli_and_config(tmp_path: Path) -> None:
    cfg_file = tmp_path / "run.toml"
    (tmp_path / "mine.py").write_text(EXAMPLE.read_text().replace('"pd_gravity"', '"mine"'))
    cfg_file.write_text('[run]\ncontroller = "mine.py:PDGravity"\nduration = 0.2\n\n'
                        '[gains.mine]\nkp = [8000.0, 8000.0, 8000.0, 40.0]\n')
    cfg = load_config(cfg_file)  # the path is relative to the config's folder
    assert cfg.preset().name == "mine" and cfg.preset(cfg.controller).gains.kp[0] == 8000.0
    assert "mine" not in CONTROLLERS  # reading a config registers nothing
    out = tmp_path / "out"
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, "-m", "puu2r_viz", "run", "--config", str(cfg_file),
                        "--out", str(out), "--no-figures", "--quiet"], capture_output=True,
                       text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    settings = json.loads((out / "settings.json").read_text())
    assert settings["run"]["controller"] == "mine"
    assert settings["run"]["gains"]["kp"][0] == 8000.0
    r = subprocess.run([sys.executable, "-m", "puu2r_viz", "run", "--controller",
                        f"{EXAMPLE}:Missing", "--out", str(tmp_path / "o2"), "--quiet"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 2 and "no class 'Missing'" in r.stderr and "my_controller.py" in r.stderr
    assert not (tmp_path / "o2").exists()
    with pytest.raises(ConfigError, match="no such file"):
        cfg_file.write_text('[run]\ncontroller = "nothere.py:X"\n')
        load_config(cfg_file)


def test_user_controller_in_the_app_runner(tmp_path: Path) -> None:
    """app.py --controller registers the class before the runner starts (the entry point
    does, with ``register_controller``): the runner offers
    it with its gains, steps it, and a failing step is a stopped run, not a dead thread."""
    from app_support import poll

    from puu2r_viz.app import build_parser
    from puu2r_viz.app._state import SimulationRunner

    assert build_parser().parse_args(["--controller", "x.py:Y"]).controller == "x.py:Y"
    f = _write(tmp_path, _GOOD.format(cls="A", name="user_app",
                                      body="if self.calls > 50: raise ValueError('oops')"),
               "app_ctrl.py")
    name = register_controller(load_controller(f"{f}:A")).name
    r = SimulationRunner(controller=name, playing=False).start()
    try:
        assert name in r.preset_names() and r.gains().kp[0] == 9000.0
        r.set_gains(dataclasses.replace(r.gains(), kp=(8000.0,) * 4))
        r.step(60)
        assert poll(lambda: r.snapshot().state == "stopped", 10.0, 0.02)
        snap = r.snapshot()
        assert "oops" in snap.status and r.thread_alive
        r.set_controller("pid")
        r.reset()
        assert r.step(5) == 5
    finally:
        r.close()


def test_pid_gains_type_still_checked() -> None:
    with pytest.raises(TypeError):
        make_controller("pid", P, gains=DisturbanceConfig())
    assert isinstance(make_controller("pid", P).gains, PIDGains)


def test_trajectory_registry_and_active_span() -> None:
    from puu2r_viz.sim import (
        TRAJECTORIES,
        Hold,
        named_trajectory,
        pick_and_place,
        point_to_point,
        register_trajectory,
    )

    assert set(TRAJECTORIES) >= {"experiment1", "experiment2", "pick_and_place", "hold"}
    assert TRAJECTORIES["experiment1"].label.startswith("Experiment 1")
    assert experiment1().active_span() == (0.0, 10.0)
    assert pick_and_place().active_span() == (0.0, pytest.approx(3.4))
    move = point_to_point(np.array([0, 0, -0.3, 0]), np.array([0.02, 0, -0.3, 0]), 2.0,
                          hold=True)
    assert move.active_span() == (2.0, pytest.approx(2.0 + move.durations[0]))
    assert Hold().active_span() == (0.0, 0.0)
    register_trajectory("slow_circle", "Slow circle", lambda p: dataclasses.replace(
        experiment1(), omega=1.0, name="slow_circle"))
    try:
        assert named_trajectory("slow_circle").omega == 1.0
        from puu2r_viz.config import Config
        assert Config(experiment="slow_circle").trajectory().name == "slow_circle"
    finally:
        del TRAJECTORIES["slow_circle"]
    with pytest.raises(ValueError, match="known: experiment1"):
        named_trajectory("nope")
