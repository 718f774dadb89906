"""The app's state: simulators, a pacing thread, commands from the GUI and snapshots for it.

``SimulationRunner`` owns one ``Simulator`` per scenario (one, or PID, SMC and AFTSMCO side
by side in compare mode, stepped in lockstep in one thread on the same reference and
disturbance). A background thread paces simulated time to wall time times a speed factor.
Every command (play, gains, plant, trajectory, ...) and every read takes the one lock, so
changes land whole between two control steps and snapshots are consistent copies. No
kinematics or control logic lives here: it calls the model, control and sim layers.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import threading
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control import CONTROLLERS, Controller, Gains, make_controller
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
from ._pacing import Pacer
from ._reference import TRAJECTORIES, Reference
from ._scenarios import Metrics, Scenario, Scenarios
from ._snapshot import RunFlags, ScenarioState, Snapshot, make_snapshot

Array = NDArray[np.float64]
log = logging.getLogger("puu2r_viz.app")

COMPARE_CONTROLLERS: tuple[str, ...] = ("pid", "smc", "aftsmco")
"""The controllers compare mode runs side by side (the paper's comparison)."""


SPEED_RANGE = (0.1, 4.0)
"""Allowed speed factors (simulated time per wall time)."""

class SimulationRunner:
    """Simulators plus the thread that runs them in (scaled) real time.

    Args:
        params: the nominal mechanism (the controllers' model; the plant adds ``plant``).
        controller: id in ``CONTROLLERS``. trajectory: id in ``TRAJECTORIES``.
        plant, disturbance: the true plant and the external disturbance.
        gains: per controller id, gains replacing the defaults.
        sim_config: timing, seed, stopping rules. speed: 0.1-4 (simulated s per wall s).
        history_seconds: ring-buffer length per scenario (bounded memory on endless runs).
        loop: restart a finished finite trajectory instead of pausing at its end.
        playing: start playing as soon as ``start()`` is called.
    """

    def __init__(self, params: MechanismParams | None = None, *, controller: str = "aftsmco",
                 trajectory: str = "experiment1", plant: PlantConfig | None = None,
                 disturbance: DisturbanceConfig | None = None,
                 gains: Mapping[str, Gains] | None = None, sim_config: SimConfig | None = None,
                 speed: float = 1.0, history_seconds: float = 30.0, loop: bool = True,
                 playing: bool = True):
        self.params = params or MechanismParams()
        self.sim_config = sim_config or SimConfig()
        self._lock = threading.RLock()
        self._events: collections.deque[tuple[str, str]] = collections.deque(maxlen=50)
        self._gains: dict[str, Gains] = {n: c.gains_type() for n, c in CONTROLLERS.items()}
        for name, g in (gains or {}).items():
            self._check_gains(name, g)
            self._gains[name] = g
        self._plant = plant or PlantConfig()
        self._disturbance = disturbance if disturbance is not None else paper_disturbance()
        self._capacity = int(round(history_seconds / self.sim_config.dt)) + 2
        self._metrics_every = max(1, min(500, self._capacity // 2))
        self._speed = self._clamp_speed(speed)
        self._pacer = Pacer(self.sim_config.dt, self._runnable, self._advance_chunk,
                            lambda: self._speed, self._thread_failed)
        self.loop = loop
        self._playing = playing
        self._finished = False
        self._fault: str | None = None
        self._compare = False
        self._run_id = 0
        self._controller = self._check_name(controller)
        self._ref = Reference(self.params, trajectory)
        self._sc = Scenarios(self.params, self.sim_config, self._capacity)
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
    @staticmethod
    def _clamp_speed(speed: float) -> float:
        s = float(speed)
        if not math.isfinite(s):
            raise ValueError(f"speed: must be finite, got {speed!r}")
        return min(max(s, SPEED_RANGE[0]), SPEED_RANGE[1])

    @staticmethod
    def _check_name(name: str) -> str:
        key = name.strip().lower()
        if key not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")
        return key

    def _check_gains(self, name: str, gains: Gains) -> None:
        cls = CONTROLLERS[self._check_name(name)]
        if not isinstance(gains, cls.gains_type):
            raise TypeError(f"{name}: expected {cls.gains_type.__name__}, "
                            f"got {type(gains).__name__}")

    def _make_controller(self, name: str) -> Controller:
        return make_controller(name, self.params, self._gains[name])

    def _new_scenario(self, name: str) -> Scenario:
        return self._sc.make(name, self._make_controller(name), self._ref.traj, self._plant,
                             self._disturbance)

    @property
    def _primary(self) -> Scenario:
        return self._sc.primary

    def _time(self) -> float:
        return self._sc.time()

    def _event(self, level: str, text: str) -> None:
        self._events.append((level, text))
        getattr(log, "warning" if level == "error" else "info")(text)

    def _reset_locked(self) -> None:
        self._sc.reset()
        self._finished = False
        self._fault = None
        self._run_id += 1

    # ------------------------------------------------------------------ run commands
    def play(self) -> None:
        """Run; after a finished run, start it again from t = 0."""
        with self._lock:
            if self._finished:
                self._reset_locked()
            self._playing = True
        self._pacer.wake()

    def pause(self) -> None:
        with self._lock:
            self._playing = False

    @property
    def playing(self) -> bool:
        return self._playing

    def step(self, n: int = 1) -> int:
        """Advance ``n`` control steps now (paused or not); returns the steps done."""
        with self._lock:
            return self._advance(int(n))

    def reset(self) -> None:
        """Back to t = 0 with the current reference, settings and gains (also after a stop)."""
        with self._lock:
            held = self._ref.settled()  # a move that started late: hold its target
            if held is not None:
                self._sc.set_trajectory(held, restart_time=True)
                self._ref.set(held, self._ref.name)
            self._reset_locked()

    def set_speed(self, speed: float) -> float:
        """Speed factor, clamped to SPEED_RANGE; returns the value used."""
        with self._lock:
            self._speed = self._clamp_speed(speed)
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
                self._reset_locked()
            elif self._finished:
                self._finished = False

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
            self._finished = False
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

    # ------------------------------------------------------------------ controllers
    @property
    def controller(self) -> str:
        return self._controller

    def controller_names(self) -> list[str]:
        """Every controller id of the registry."""
        return list(CONTROLLERS)

    def set_controller(self, name: str) -> None:
        """Switch the primary controller mid-run; the run goes on from the current state.

        In compare mode a controller of the compared set becomes the primary one; another
        one joins the comparison, which restarts at t = 0.
        """
        name = self._check_name(name)
        with self._lock:
            if self._compare:
                names = self._sc.names()
                if name in names:
                    k = names.index(name)
                    self._sc.items.insert(0, self._sc.items.pop(k))
                else:
                    self._controller = name
                    self._build_compare()
                    return
            else:
                self._primary.sim.set_controller(self._make_controller(name))
                self._primary.name = name
            self._controller = name

    def gains(self, name: str | None = None) -> Gains:
        """The gains in use for a controller (default: the primary one)."""
        with self._lock:
            return self._gains[self._check_name(name or self._controller)]

    def default_gains(self, name: str | None = None) -> Gains:
        return CONTROLLERS[self._check_name(name or self._controller)].gains_type()

    def set_gains(self, gains: Gains, name: str | None = None) -> None:
        """Replace a controller's gains whole; every scenario running it takes them at its
        next control step (its internal state is kept)."""
        name = self._check_name(name or self._controller)
        self._check_gains(name, gains)
        with self._lock:
            self._sc.set_gains(name, gains)
            self._gains[name] = gains

    def reset_gains(self, name: str | None = None) -> Gains:
        """Back to the controller's default gains; returns them."""
        g = self.default_gains(name)
        self.set_gains(g, name)
        return g

    def running_gains(self, name: str | None = None) -> Gains | list[Gains]:
        """The gains the running controller object holds (for checks)."""
        name = self._check_name(name or self._controller)
        with self._lock:
            for sc in self._sc.items:
                if sc.name == name:
                    return sc.sim.controller.gains
        raise KeyError(f"no scenario runs {name}")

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
        imp = np.asarray(impulse, dtype=float)
        w = float(width)
        if imp.shape != (4,) or not np.all(np.isfinite(imp)):
            raise ValueError(f"impulse: expected 4 finite numbers, got {impulse!r}")
        if not 1e-3 <= w <= 1.0:
            raise ValueError(f"impulse width: must be in [0.001, 1] s, got {width!r}")
        with self._lock:
            self._sc.impulse(imp, w)

    # ------------------------------------------------------------------ compare mode
    @property
    def compare(self) -> bool:
        return self._compare

    def set_params(self, params: MechanismParams) -> None:
        """Run on another mechanism (W, L, e, r, s, strokes): the plant and every
        controller's nominal model take it, the run restarts at t = 0 with the same
        reference name, controllers, gains and settings.

        Raises:
            WorkspaceError: the reference is not reachable on it (nothing changed).
            TypeError: not a MechanismParams.
        """
        if not isinstance(params, MechanismParams):
            raise TypeError(f"expected MechanismParams, got {type(params).__name__}")
        with self._lock:
            old = (self.params, self._ref, self._sc)
            try:
                self.params = params
                self._ref = Reference(params, self._ref.name)
                self._ref.id = old[1].id + 1  # the view redraws the path
                names = self._sc.names()
                self._sc = Scenarios(params, self.sim_config, self._capacity)
                self._sc.items = [self._new_scenario(n) for n in names]
            except Exception:
                self.params, self._ref, self._sc = old
                raise
            self._reset_locked()

    def set_compare(self, on: bool) -> None:
        """Compare mode: PID, SMC and AFTSMCO (plus the selected controller) side by side on
        the same reference and disturbance, restarted together at t = 0. Off: the primary
        scenario goes on alone."""
        with self._lock:
            if bool(on) == self._compare:
                return
            self._compare = bool(on)
            if on:
                self._build_compare()
            else:
                self._sc.items = self._sc.items[:1]
                self._controller = self._primary.name

    def _build_compare(self) -> None:
        names = [self._controller] + [n for n in COMPARE_CONTROLLERS if n != self._controller]
        self._sc.items = [self._new_scenario(n) for n in names]
        self._reset_locked()

    # ------------------------------------------------------------------ stepping
    def _advance(self, n: int) -> int:
        """Step every live scenario n times (lock held); returns the steps done."""
        if self._fault is not None or self._finished or not self._sc.alive():
            return 0
        done = 0
        try:
            T = self._ref.traj.duration
            for _ in range(n):
                self._sc.step()
                done += 1
                if done % self._metrics_every == 0:
                    self._sc.update_metrics()  # before the ring buffer wraps
                if not self._sc.alive():
                    self._playing = False
                    stop = self._sc.first_stop()
                    self._event("error", f"run stopped: {stop.message if stop else '?'}")
                    break
                if self._time() >= T - 1e-9:
                    break
            self._sc.update_metrics()
            if self._time() >= T - 1e-9:
                if self.loop:
                    self._reset_locked()
                else:
                    self._finished = True
                    self._playing = False
        except Exception as exc:  # noqa: BLE001  the thread must survive any step failure
            log.exception("simulation step failed")
            self._fault = f"simulation step failed at t = {self._time():.3f} s: {exc!r}"
            self._playing = False
            self._event("error", self._fault)
        return done

    def _runnable(self) -> bool:
        return self._playing and self._fault is None and not self._finished

    def _advance_chunk(self, n: int) -> int:
        """The pacing thread's steps: under the lock, none once paused."""
        with self._lock:
            return self._advance(n) if self._playing else 0

    def _thread_failed(self, exc: Exception) -> None:
        with self._lock:
            self._fault = f"simulation thread error: {exc!r}"
            self._playing = False

    # ------------------------------------------------------------------ reads
    def pop_events(self) -> list[tuple[str, str]]:
        """Messages (level, text) since the last call: stops, loop restarts, failures."""
        with self._lock:
            out = list(self._events)
            self._events.clear()
        return out

    def snapshot(self) -> Snapshot:
        """A consistent copy of what the GUI shows (cheap: call it per frame)."""
        with self._lock:
            scs = self._sc.states(self._ref.traj)
            flags = RunFlags(self._playing, self._finished, self._fault, self._speed,
                             self._pacer.achieved)
            settings = dict(controller=self._controller, trajectory=self._ref.name,
                            compare=self._compare, run_id=self._run_id, traj_id=self._ref.id,
                            steps=self._sc.steps(), loop=self.loop, plant=self._plant,
                            disturbance=self._disturbance,
                            gains=self._gains[self._controller])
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
                        "target": None if self._ref.target is None else self._ref.target.tolist(),
                        "time": self._time()},
                "gains": {n: g.to_dict() for n, g in self._gains.items()},
                "scenarios": [sc.sim.settings() for sc in self._sc.items],
                "figures": {sc.name: sc.metrics.figures() for sc in self._sc.items},
            }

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


def replace_gain(gains: Gains, field_name: str, axis: int | None, value: float) -> Gains:
    """A new gain set with one field (one axis of it, or the scalar) replaced; validated by
    the dataclass (ValueError naming the field when invalid)."""
    old = getattr(gains, field_name)
    if isinstance(old, tuple):
        new: Any = list(old)
        if axis is None:
            new = [float(value)] * len(old)
        else:
            new[axis] = float(value)
        new = tuple(new)
    elif isinstance(old, bool):
        new = bool(value)
    else:
        new = float(value)
    return dataclasses.replace(gains, **{field_name: new})


__all__ = ["COMPARE_CONTROLLERS", "TRAJECTORIES", "Metrics", "ScenarioState", "SimulationRunner",
           "Snapshot", "WorkspaceError", "replace_gain"]
