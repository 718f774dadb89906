"""The app's state: simulators, a pacing thread, commands from the GUI and snapshots for it.

``SimulationRunner`` owns one ``Simulator`` per scenario (one, or PID, SMC and AFTSMCO side
by side in compare mode, stepped in lockstep in one thread on the same reference and
disturbance). A background thread paces simulated time to wall time times a speed factor.
Every command (play, gains, plant, trajectory, ...) and every read takes the one lock, so
changes land whole between two control steps and snapshots are consistent copies. No
kinematics or control logic lives here: it calls the model, control and sim layers.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control import Gains, Preset
from ..model import MechanismParams, WorkspaceError
from ..sim import (
    DisturbanceConfig,
    Hold,
    PlantConfig,
    RunResult,
    SimConfig,
    Trajectory,
    check_trajectory,
    paper_disturbance,
)
from ._cycle import CycleCommands, cycle_settings
from ._gains import COMPARE_CONTROLLERS, ControllerCommands, GainBook, replace_gain
from ._geometry import GeometryCommands
from ._pacing import Pacer
from ._reference import TRAJECTORIES, Reference
from ._runstate import RunState
from ._scenarios import Scenario, Scenarios
from ._snapshot import RunFlags, ScenarioState, Snapshot, make_snapshot

Array = NDArray[np.float64]
log = logging.getLogger("puu2r_viz.app")

SPEED_RANGE = (0.1, 4.0)
"""Allowed speed factors (simulated time per wall time)."""

def clamp_speed(speed: float) -> float:
    """A speed factor clamped to SPEED_RANGE; ValueError if not finite."""
    s = float(speed)
    if not math.isfinite(s):
        raise ValueError(f"speed: must be finite, got {speed!r}")
    return min(max(s, SPEED_RANGE[0]), SPEED_RANGE[1])


def checked_impulse(impulse: Array, width: float) -> tuple[Array, float]:
    """(impulse (4,), width) checked: 4 finite numbers (N s, N m s), width in 1 ms to 1 s."""
    imp = np.asarray(impulse, dtype=float)
    w = float(width)
    if imp.shape != (4,) or not np.all(np.isfinite(imp)):
        raise ValueError(f"impulse: expected 4 finite numbers, got {impulse!r}")
    if not 1e-3 <= w <= 1.0:
        raise ValueError(f"impulse width: must be in [0.001, 1] s, got {width!r}")
    return imp, w


class SimulationRunner(ControllerCommands, GeometryCommands, CycleCommands):
    """Simulators plus the thread that runs them in (scaled) real time. The run state machine
    is a ``RunState``, the gains a ``GainBook``; the controller, gain and compare commands
    come from ``ControllerCommands``.

    Args:
        params: the nominal mechanism (the controllers' model; the plant adds ``plant``).
        controller: id in ``CONTROLLERS`` or a preset of ``PRESETS`` or ``presets`` (its
            family, with the preset's gains over ``gains``). trajectory: id in ``TRAJECTORIES``.
        plant, disturbance: the true plant and the external disturbance.
        gains: per controller id, gains replacing the defaults. presets: named presets the
            menu offers beyond ``control.PRESETS`` (a config's ``best``).
        sim_config: timing, seed, stopping rules. speed: 0.1-4 (simulated s per wall s).
        history_seconds: ring-buffer length per scenario (bounded memory on endless runs).
        loop: restart a finished finite trajectory (else pause). playing: play on ``start()``.
    """

    def __init__(self, params: MechanismParams | None = None, *, controller: str = "aftsmco",
                 trajectory: str = "experiment1", plant: PlantConfig | None = None,
                 disturbance: DisturbanceConfig | None = None,
                 gains: Mapping[str, Gains] | None = None,
                 presets: Mapping[str, Preset] | None = None,
                 sim_config: SimConfig | None = None, speed: float = 1.0,
                 history_seconds: float = 30.0, loop: bool = True, playing: bool = True):
        self.params = params or MechanismParams()
        self.sim_config = sim_config or SimConfig()
        self._lock = threading.RLock()
        self._book = GainBook(self.params, gains, presets)
        self._plant = plant or PlantConfig()
        self._disturbance = disturbance if disturbance is not None else paper_disturbance()
        self._capacity = int(round(history_seconds / self.sim_config.dt)) + 2
        self._speed = clamp_speed(speed)
        self._pacer = Pacer(self.sim_config.dt, self._runnable, self._advance_chunk,
                            lambda: self._speed, self._thread_failed)
        self._compare, self._compare_set = False, COMPARE_CONTROLLERS
        self._preset, self._controller = self._book.choose(controller)
        self._ref = Reference(self.params, trajectory)
        self._sc = Scenarios(self.params, self.sim_config, self._capacity)
        self._run = RunState(self._sc, self._ref, max(1, min(500, self._capacity // 2)), loop,
                             playing)
        self._sc.items = [self._new_scenario(self._controller)]

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> SimulationRunner:
        """Start the pacing thread (idempotent)."""
        self._pacer.start()
        return self

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread and join it."""
        self._pacer.close(timeout)

    @property
    def thread_alive(self) -> bool:
        return self._pacer.alive

    def __enter__(self) -> SimulationRunner:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ helpers
    def _new_scenario(self, name: str) -> Scenario:
        return self._sc.make(name, self._book.controller(name), self._ref.traj, self._plant,
                             self._disturbance)

    @property
    def _primary(self) -> Scenario:
        return self._sc.primary

    def _time(self) -> float:
        return self._sc.time()

    # ------------------------------------------------------------------ run commands
    def play(self) -> None:
        """Run; after a finished run, start it again from t = 0."""
        with self._lock:
            if self._run.finished:
                self._run.reset()
            self._run.playing = True
        self._pacer.wake()

    def pause(self) -> None:
        with self._lock:
            self._run.playing = False

    @property
    def playing(self) -> bool:
        return self._run.playing

    def step(self, n: int = 1) -> int:
        """Advance ``n`` control steps now (paused or not); returns the steps done."""
        with self._lock:
            return self._run.advance(int(n))

    def reset(self) -> None:
        """Back to t = 0 with the current reference, settings and gains (also after a stop)."""
        with self._lock:
            held = self._ref.settled()  # a move that started late: hold its target
            if held is not None:
                self._sc.set_trajectory(held, restart_time=True)
                self._ref.set(held, self._ref.name)
            self._run.reset()

    def set_speed(self, speed: float) -> float:
        """Speed factor, clamped to SPEED_RANGE; returns the value used."""
        with self._lock:
            self._speed = clamp_speed(speed)
            return self._speed

    @property
    def speed(self) -> float:
        return self._speed

    # ------------------------------------------------------------------ trajectories
    def current_reference(self) -> Array:
        """The primary scenario's reference pose X_d (4,) at the current time."""
        with self._lock:
            return self._ref.pose(self._primary.sim.t).copy()

    def set_trajectory(self, name: str) -> None:
        """Select a trajectory by id. The experiments and pick-and-place restart the run at
        t = 0; 'hold' holds the current reference pose and 'target' starts holding it too
        (then ``set_target`` moves it), without a restart.

        Raises:
            WorkspaceError: the reference is not reachable (nothing changed).
            ValueError: unknown id.
        """
        with self._lock:
            traj, restart = self._ref.select(name, self._primary.sim.t)
            self._sc.set_trajectory(traj, restart_time=restart)
            self._ref.set(traj, name)
            if restart:
                self._run.reset()
            else:
                self._run.finished = False

    def set_target(self, target: Array) -> Trajectory:
        """Move smoothly (quintic point-to-point) from the current reference to ``target``
        (4,) (m, rad) and hold it; selects the 'target' trajectory.

        Raises:
            WorkspaceError: the target or the straight move to it is unreachable; the old
                reference is kept.
        """
        target = np.asarray(target, dtype=float).reshape(4)
        if not np.all(np.isfinite(target)):
            raise ValueError(f"target: expected 4 finite numbers, got {target!r}")
        # the target itself first: cheap, and a far one would make a very long move
        check_trajectory(self.params, Hold(tuple(target.tolist())))  # type: ignore[arg-type]
        with self._lock:
            traj = self._ref.move(target, self._primary.sim.t)
            self._sc.set_trajectory(traj)
            self._ref.set(traj, "target")
            self._ref.target = target.copy()
            self._run.finished = False
            return traj

    def reference_path(self, n: int = 400) -> Array:
        """(N, 3) points of the desired tool path to draw: the whole finite reference, one
        loop of a looping one, the move of a held one (a single point for a hold)."""
        with self._lock:
            return self._ref.path(self._primary.sim.t, n)

    @property
    def trajectory_name(self) -> str:
        return self._ref.name

    @property
    def trajectory(self) -> Trajectory:
        return self._ref.traj

    # ------------------------------------------------------------------ plant, disturbance
    @property
    def plant(self) -> PlantConfig:
        return self._plant

    def set_plant(self, plant: PlantConfig) -> None:
        """Replace the true plant (payload, mass mismatch, noise) of every scenario."""
        if not isinstance(plant, PlantConfig):
            raise TypeError(f"expected PlantConfig, got {type(plant).__name__}")
        with self._lock:
            self._sc.set_plant(plant)
            self._plant = plant

    @property
    def disturbance(self) -> DisturbanceConfig:
        return self._disturbance

    def set_disturbance(self, config: DisturbanceConfig) -> None:
        """Replace the disturbance of every scenario (the same for all)."""
        if not isinstance(config, DisturbanceConfig):
            raise TypeError(f"expected DisturbanceConfig, got {type(config).__name__}")
        with self._lock:
            self._sc.set_disturbance(config)
            self._disturbance = config

    def impulse(self, impulse: Array, width: float = 0.02) -> None:
        """A rectangular force pulse carrying ``impulse`` (4,) (N s, N m s) now, on every
        scenario (all or none).

        Raises:
            ValueError: not 4 finite numbers, or ``width`` outside 1 ms to 1 s.
        """
        imp, w = checked_impulse(impulse, width)
        with self._lock:
            self._sc.impulse(imp, w)

    # ------------------------------------------------------------------ stepping
    def _runnable(self) -> bool:
        return self._run.runnable()

    def _advance_chunk(self, n: int) -> int:
        """The pacing thread's steps: under the lock, none once paused."""
        with self._lock:
            return self._run.advance(n) if self._run.playing else 0

    def _thread_failed(self, exc: Exception) -> None:
        with self._lock:
            self._run.failed(f"simulation thread error: {exc!r}")

    @property
    def loop(self) -> bool:
        """Restart a finished finite trajectory instead of pausing at its end."""
        return self._run.loop

    @loop.setter
    def loop(self, on: bool) -> None:
        self._run.loop = bool(on)

    # ------------------------------------------------------------------ reads
    def pop_events(self) -> list[tuple[str, str]]:
        """Messages (level, text) since the last call: stops, loop restarts, failures."""
        with self._lock:
            return self._run.pop_events()

    def snapshot(self) -> Snapshot:
        """A consistent copy of what the GUI shows (cheap: call it per frame)."""
        with self._lock:
            scs = self._sc.states(self._ref.traj)
            run = self._run
            flags = RunFlags(run.playing, run.finished, run.fault, self._speed,
                             self._pacer.achieved)
            settings = dict(controller=self._controller, preset=self.preset,
                            trajectory=self._ref.name, compare=self._compare,
                            run_id=run.run_id, traj_id=self._ref.id, steps=self._sc.steps(),
                            loop=self.loop, plant=self._plant, disturbance=self._disturbance,
                            gains=self._book[self._controller], cycle=self.cycle_plan)
        return make_snapshot(self.params, scs, flags, **settings)

    def plot_data(self, seconds: float = 5.0, points: int = 500) -> dict[str, Any]:
        """The last ``seconds`` of history, decimated to about ``points`` samples.

        Returns:
            dict with 't' (n,) and per scenario name a dict of (n, 4) arrays
            'error', 'tau', 'F_d', 'dhat', 'switching' (SI units), plus 'order' (names,
            primary first).
        """
        with self._lock:
            return self._sc.plot_data(seconds, points)

    def results(self) -> list[RunResult]:
        """Every scenario's recorded history (the ring buffer) and settings, primary first."""
        with self._lock:
            return self._sc.results()

    def scenario_names(self) -> list[str]:
        with self._lock:
            return self._sc.names()

    def settings(self) -> dict[str, Any]:
        """Everything needed to reproduce what is running, JSON-ready."""
        with self._lock:
            return {
                "app": {"speed": self._speed, "loop": self.loop, "compare": self._compare,
                        "trajectory": self._ref.name, "controller": self._controller,
                        "preset": self.preset, "time": self._time(),
                        "target": None if self._ref.target is None else self._ref.target.tolist()},
                "gains": self._book.to_dict(),
                "scenarios": [sc.sim.settings() for sc in self._sc.items],
                "figures": {sc.name: sc.metrics.figures() for sc in self._sc.items},
                **cycle_settings(self._ref.traj, self._sc.items)}

    def history_span(self) -> tuple[float, float]:
        """(first, last) recorded time (s) of the primary scenario; (0, 0) if empty."""
        with self._lock:
            return self._sc.history_span()

    def recorded_poses(self, t: float) -> list[tuple[str, Array, Array, NDArray[np.bool_]]]:
        """For the replay scrubber: per scenario (name, X, X_d, saturated) recorded nearest
        to time t (s)."""
        with self._lock:
            return self._sc.recorded_poses(t)

    def call_locked(self, fn: Callable[[], Any]) -> Any:
        """Run ``fn`` under the runner's lock (between two control steps); for tests."""
        with self._lock:
            return fn()


__all__ = ["COMPARE_CONTROLLERS", "TRAJECTORIES", "ScenarioState", "SimulationRunner",
           "Snapshot", "WorkspaceError", "replace_gain"]
