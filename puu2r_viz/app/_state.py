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
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control import CONTROLLERS, Controller, Gains, make_controller
from ..model import MechanismParams, WorkspaceError, workspace_margins
from ..sim import (
    DisturbanceConfig,
    Hold,
    PlantConfig,
    RunResult,
    SimConfig,
    Simulator,
    StopReason,
    Trajectory,
    Waypoints,
    check_trajectory,
    named_trajectory,
    paper_disturbance,
    point_to_point,
)

Array = NDArray[np.float64]
log = logging.getLogger("puu2r_viz.app")

COMPARE_CONTROLLERS: tuple[str, ...] = ("pid", "smc", "aftsmco")
"""The controllers compare mode runs side by side (the paper's comparison)."""

TRAJECTORIES: dict[str, str] = {
    "experiment1": "Experiment 1 (circle, pi rad/s)",
    "experiment2": "Experiment 2 (circle, 4 pi rad/s)",
    "pick_and_place": "Pick and place (loop)",
    "hold": "Hold the current pose",
    "target": "Drag a target",
}
"""Trajectory ids the app offers, with labels."""

SPEED_RANGE = (0.1, 4.0)
"""Allowed speed factors (simulated time per wall time)."""

# Warning thresholds (MECHANISM.md: condition ~1.3 at home, > 20 near the edges; constraint
# margin 0.32 at home, > 0.08 over the working box).
COND_WARN = 20.0
CONSTRAINT_WARN = 0.08
STROKE_WARN = 0.02  # m
STOP_KINDS = {"diverged": "diverged", "nonfinite": "diverged", "workspace": "out of workspace",
              "stroke": "out of workspace", "singular": "singular pose",
              "controller": "controller failed"}


@dataclass
class Metrics:
    """Running figures of one scenario since its reset (not limited by the ring buffer).

    Jc = sqrt(mean(ex^2 + ey^2 + ez^2 + ealpha^2)) in SI units (MECHANISM.md), also after
    the first second; max |e| per axis; chattering = mean |tau(k) - tau(k-1)| per step (N).
    """

    n: int = 0
    sum_sq: float = 0.0
    n_after: int = 0
    sum_sq_after: float = 0.0
    max_abs: Array = field(default_factory=lambda: np.zeros(4))
    n_chatter: int = 0
    chatter_sum: float = 0.0
    last_tau: Array | None = None
    settle_time: float = 1.0

    def update(self, t: Array, error: Array, tau: Array) -> None:
        """Add steps at times t (n,) with errors (n, 4) (m, rad) and forces tau (n, 4) (N)."""
        if len(t) == 0:
            return
        sq = np.sum(error**2, axis=1)
        self.n += len(t)
        self.sum_sq += float(sq.sum())
        late = t >= self.settle_time
        self.n_after += int(late.sum())
        self.sum_sq_after += float(sq[late].sum())
        self.max_abs = np.maximum(self.max_abs, np.abs(error).max(axis=0))
        taus = tau if self.last_tau is None else np.concatenate([self.last_tau[None], tau])
        d = np.abs(np.diff(taus, axis=0))
        self.n_chatter += len(d)
        self.chatter_sum += float(d.mean(axis=1).sum()) if len(d) else 0.0
        self.last_tau = tau[-1].copy()

    def figures(self) -> dict[str, Any]:
        """JSON-ready figures: jc, jc_after_1s (SI), max_error_mm (x, y, z mm; alpha mrad),
        chattering (N per step)."""
        return {
            "jc": math.sqrt(self.sum_sq / self.n) if self.n else 0.0,
            "jc_after_1s": math.sqrt(self.sum_sq_after / self.n_after) if self.n_after else None,
            "max_error_mm": [float(v) * 1e3 for v in self.max_abs],
            "chattering": self.chatter_sum / self.n_chatter if self.n_chatter else 0.0,
            "steps": self.n,
        }


@dataclass
class _Scenario:
    name: str
    sim: Simulator
    metrics: Metrics = field(default_factory=Metrics)
    counted: int = 0


@dataclass(frozen=True)
class ScenarioState:
    """One scenario at one instant (copies). X, ref (4,) (m, rad); tau (4,) (N)."""

    name: str
    label: str
    t: float
    X: Array
    ref: Array
    tau: Array
    saturated: NDArray[np.bool_]
    alive: bool
    stop: StopReason | None
    figures: dict[str, Any]


@dataclass(frozen=True)
class Snapshot:
    """What the GUI shows, copied under the lock.

    Attributes:
        t: simulated time (s). state: 'running', 'paused', 'finished', 'stopped', 'error'.
        headline: what the state means for people (e.g. 'running at 0.52x (asked 1x)', a
            stop reason with 'press Reset', the fault).
        warnings: e.g. ('saturated', 'near singularity', 'near stroke limit').
        scenarios: the primary scenario first. speed: asked factor; achieved: measured.
        run_id: changes on every reset (clear traces). traj_id: changes with the reference.
        steps: control steps so far (changes while running). margins: of the primary pose.
        loop, plant, disturbance: the settings in use; gains: of the primary controller
            (the frozen objects the runner holds, not copies).
    """

    t: float
    state: str
    headline: str
    warnings: tuple[str, ...]
    scenarios: tuple[ScenarioState, ...]
    controller: str
    trajectory: str
    compare: bool
    speed: float
    achieved: float
    run_id: int
    traj_id: int
    steps: int
    condition: float
    constraint: float
    min_stroke: float
    fault: str | None
    loop: bool
    plant: PlantConfig
    disturbance: DisturbanceConfig
    gains: Gains

    @property
    def status(self) -> str:
        """One line for logs and messages: the headline, then the warnings."""
        return " | ".join([self.headline, *self.warnings])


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
        self._wake = threading.Event()
        self._stop_evt = threading.Event()
        self._thread: threading.Thread | None = None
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
        self._achieved = 0.0
        self.loop = loop
        self._playing = playing
        self._finished = False
        self._fault: str | None = None
        self._compare = False
        self._run_id = 0
        self._traj_id = 0
        self._controller = self._check_name(controller)
        self._traj_name = trajectory
        self._target: Array | None = None
        self._traj = self._make_trajectory(trajectory)
        self._scenarios = [self._new_scenario(self._controller)]

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> SimulationRunner:
        """Start the pacing thread (idempotent)."""
        if self._thread is None or not self._thread.is_alive():
            self._stop_evt.clear()
            self._thread = threading.Thread(target=self._run, name="puu2r-sim", daemon=True)
            self._thread.start()
        return self

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread and join it."""
        self._stop_evt.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def thread_alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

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

    def _new_scenario(self, name: str) -> _Scenario:
        sim = Simulator(self.params, self._make_controller(name), self._traj, plant=self._plant,
                        disturbance=self._disturbance, config=self.sim_config,
                        capacity=self._capacity)
        return _Scenario(name, sim)

    def _make_trajectory(self, name: str, target: Array | None = None) -> Trajectory:
        if name == "target":
            target = self.params.home_pose if target is None else target
            return Hold(tuple(float(v) for v in target))  # type: ignore[arg-type]
        if name not in TRAJECTORIES:
            raise ValueError(f"unknown trajectory {name!r}; known: {', '.join(TRAJECTORIES)}")
        return named_trajectory(name, self.params)

    @property
    def _primary(self) -> _Scenario:
        return self._scenarios[0]

    def _time(self) -> float:
        return max(sc.sim.t for sc in self._scenarios)

    def _event(self, level: str, text: str) -> None:
        self._events.append((level, text))
        getattr(log, "warning" if level == "error" else "info")(text)

    def _reset_locked(self) -> None:
        for sc in self._scenarios:
            sc.sim.reset()
            sc.metrics = Metrics()
            sc.counted = 0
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
        self._wake.set()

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
            if self._traj_name in ("hold", "target") and isinstance(self._traj, Waypoints):
                # a move that started late: restart as holding its target
                self._traj = Hold(tuple(float(v) for v in self._traj.poses[-1]))
                for sc in self._scenarios:
                    sc.sim.set_trajectory(self._traj, restart_time=True)
                self._traj_id += 1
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
            return self._traj.sample(self._primary.sim.t)[0].copy()

    def set_trajectory(self, name: str) -> None:
        """Select a trajectory by id. The experiments and pick-and-place restart the run at
        t = 0; 'hold' holds the current reference pose and 'target' starts holding it too
        (then ``set_target`` moves it), without a restart.

        Raises:
            WorkspaceError: the reference is not reachable (nothing changed).
            ValueError: unknown id.
        """
        if name not in TRAJECTORIES:
            raise ValueError(f"unknown trajectory {name!r}; known: {', '.join(TRAJECTORIES)}")
        with self._lock:
            if name in ("hold", "target"):
                pose = self._traj.sample(self._primary.sim.t)[0]
                traj: Trajectory = Hold(tuple(float(v) for v in pose))  # type: ignore[arg-type]
                restart = False
            else:
                traj = self._make_trajectory(name)
                restart = True
            check_trajectory(self.params, traj)
            for sc in self._scenarios:
                sc.sim.set_trajectory(traj, restart_time=restart)
            self._traj, self._traj_name = traj, name
            self._traj_id += 1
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
            t = self._primary.sim.t
            start = self._traj.sample(t)[0]
            traj = point_to_point(start, target, start_time=t, hold=True)
            check_trajectory(self.params, traj)
            for sc in self._scenarios:
                sc.sim.set_trajectory(traj)
            self._traj, self._traj_name, self._target = traj, "target", target.copy()
            self._traj_id += 1
            self._finished = False
            return traj

    def reference_path(self, n: int = 400) -> Array:
        """(N, 3) points of the desired tool path to draw: the whole finite reference, one
        loop of a looping one, the move of a held one (a single point for a hold)."""
        with self._lock:
            traj, t = self._traj, self._primary.sim.t
        if math.isfinite(traj.duration):
            t0, t1 = 0.0, traj.duration
        elif isinstance(traj, Waypoints):
            t0 = traj.start_time
            t1 = t0 + sum(traj.durations)
        else:
            t0, t1 = t, t
        return traj.sample_many(np.linspace(t0, t1, n if t1 > t0 else 1))[0][:, :3].copy()

    @property
    def trajectory_name(self) -> str:
        return self._traj_name

    @property
    def trajectory(self) -> Trajectory:
        return self._traj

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
                names = [sc.name for sc in self._scenarios]
                if name in names:
                    k = names.index(name)
                    self._scenarios.insert(0, self._scenarios.pop(k))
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
            for sc in self._scenarios:  # one scenario per controller: whole or not at all
                if sc.name == name:
                    sc.sim.controller.set_gains(gains)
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
            for sc in self._scenarios:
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
            for sc in self._scenarios:
                sc.sim.set_plant(plant)
            self._plant = plant

    @property
    def disturbance(self) -> DisturbanceConfig:
        return self._disturbance

    def set_disturbance(self, config: DisturbanceConfig) -> None:
        """Replace the disturbance of every scenario (the same for all)."""
        if not isinstance(config, DisturbanceConfig):
            raise TypeError(f"expected DisturbanceConfig, got {type(config).__name__}")
        with self._lock:
            for sc in self._scenarios:
                sc.sim.set_disturbance(config)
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
            for sc in self._scenarios:
                sc.sim.disturbance.add_impulse(sc.sim.t, imp, w)

    # ------------------------------------------------------------------ compare mode
    @property
    def compare(self) -> bool:
        return self._compare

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
                self._scenarios = self._scenarios[:1]
                self._controller = self._primary.name

    def _build_compare(self) -> None:
        names = [self._controller] + [n for n in COMPARE_CONTROLLERS if n != self._controller]
        self._scenarios = [self._new_scenario(n) for n in names]
        self._reset_locked()

    # ------------------------------------------------------------------ stepping
    def _alive(self) -> bool:
        return any(bool(sc.sim.alive.all()) for sc in self._scenarios)

    def _advance(self, n: int) -> int:
        """Step every live scenario n times (lock held); returns the steps done."""
        if self._fault is not None or self._finished or not self._alive():
            return 0
        done = 0
        try:
            T = self._traj.duration
            for _ in range(n):
                for sc in self._scenarios:
                    if sc.sim.alive.all():
                        sc.sim.step()
                done += 1
                if done % self._metrics_every == 0:
                    self._update_metrics()  # before the ring buffer wraps
                if not self._alive():
                    self._playing = False
                    stop = next((sc.sim.stops[0] for sc in self._scenarios if sc.sim.stops[0]),
                                None)
                    self._event("error", f"run stopped: {stop.message if stop else '?'}")
                    break
                if self._time() >= T - 1e-9:
                    break
            self._update_metrics()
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

    def _update_metrics(self) -> None:
        for sc in self._scenarios:
            h = sc.sim.history
            new = min(sc.sim.step_count - sc.counted, len(h))
            if new > 0:
                sc.metrics.update(h.times(new), h.get("error", new)[:, 0], h.get("tau", new)[:, 0])
            sc.counted = sc.sim.step_count

    def _run(self) -> None:
        """Pacing loop: owe simulated time at speed x wall time, pay it in short locked
        chunks (commands get in between), never more than ~70 % of a core."""
        dt = self.sim_config.dt
        tick, budget, max_owed = 1 / 240, 0.012, 0.1
        owed = 0.0
        last = time.monotonic()
        win_t0, win_sim = last, 0.0
        while not self._stop_evt.is_set():
            try:
                now = time.monotonic()
                wall, last = now - last, now
                if not (self._playing and self._fault is None and not self._finished):
                    owed, self._achieved = 0.0, 0.0
                    win_t0, win_sim = now, 0.0
                    self._wake.wait(0.02)
                    self._wake.clear()
                    last = time.monotonic()
                    continue
                owed = min(owed + wall * self._speed, max_owed)
                need = int(owed / dt + 1e-9)
                done = 0
                while done < need and time.monotonic() - now < budget:
                    with self._lock:
                        if not self._playing:
                            break
                        k = self._advance(min(need - done, 10))
                    if k == 0:
                        break
                    done += k
                owed -= done * dt
                win_sim += done * dt
                if now - win_t0 >= 0.5:
                    self._achieved = win_sim / (now - win_t0)
                    win_t0, win_sim = now, 0.0
                rest = tick - (time.monotonic() - now)
                if rest > 0:
                    self._stop_evt.wait(rest)
            except Exception as exc:  # noqa: BLE001  never let the thread die
                log.exception("simulation thread error")
                with self._lock:
                    self._fault = f"simulation thread error: {exc!r}"
                    self._playing = False
                time.sleep(0.05)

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
            scs = []
            for sc in self._scenarios:
                sim = sc.sim
                scs.append(ScenarioState(
                    sc.name, CONTROLLERS[sc.name].label, sim.t, sim.X[0].copy(),
                    self._traj.sample(sim.t)[0], sim.tau[0].copy(), sim.saturated[0].copy(),
                    bool(sim.alive[0]), sim.stops[0], sc.metrics.figures()))
            playing, finished, fault = self._playing, self._finished, self._fault
            common = dict(controller=self._controller, trajectory=self._traj_name,
                          compare=self._compare, speed=self._speed, achieved=self._achieved,
                          run_id=self._run_id, traj_id=self._traj_id,
                          steps=sum(sc.sim.step_count for sc in self._scenarios),
                          loop=self.loop, plant=self._plant, disturbance=self._disturbance,
                          gains=self._gains[self._controller])
        p = scs[0]
        m = workspace_margins(self.params, p.X)
        cond, cons = float(m.condition), float(m.constraint)
        min_stroke = float(np.min(m.stroke))
        warnings = []
        if p.saturated.any():
            warnings.append("saturated")
        if cond > COND_WARN or cons < CONSTRAINT_WARN:
            warnings.append("near singularity")
        if min_stroke < STROKE_WARN:
            warnings.append("near stroke limit")
        if fault is not None:
            state, head = "error", fault
        elif not any(s.alive for s in scs):
            stop = p.stop or next(s.stop for s in scs if s.stop)
            state = "stopped"
            head = f"{STOP_KINDS.get(stop.kind, stop.kind)}: {stop.message} (press Reset)"
        elif finished:
            state, head = "finished", f"finished at t = {p.t:.2f} s"
        elif playing:
            state, head = "running", "running"
            if common["achieved"] and common["achieved"] < 0.8 * common["speed"]:
                head += f" at {common['achieved']:.2f}x (asked {common['speed']:g}x)"
        else:
            state, head = "paused", "paused"
        if state in ("running", "paused"):
            dead = [f"{s.label} {STOP_KINDS.get(s.stop.kind, s.stop.kind)}"
                    for s in scs if s.stop is not None]
            if dead:
                head += " (" + ", ".join(dead) + ")"
        return Snapshot(t=max(s.t for s in scs), state=state, headline=head,
                        warnings=tuple(warnings), scenarios=tuple(scs), condition=cond,
                        constraint=cons, min_stroke=min_stroke, fault=fault, **common)

    def plot_data(self, seconds: float = 5.0, points: int = 500) -> dict[str, Any]:
        """The last ``seconds`` of history, decimated to about ``points`` samples.

        Returns:
            dict with 't' (n,) and per scenario name a dict of (n, 4) arrays
            'error', 'tau', 'F_d', 'dhat', 'switching' (SI units), plus 'order' (names,
            primary first).
        """
        with self._lock:
            sims = [(sc.name, sc.sim) for sc in self._scenarios]
            N = int(seconds / self.sim_config.dt)
            h0 = sims[0][1].history
            n = min(N, len(h0))
            stride = max(1, n // max(points, 1))
            out: dict[str, Any] = {"t": h0.times(n)[::stride].copy(), "order": []}
            for name, sim in sims:
                h = sim.history
                k = min(n, len(h))
                d = {f: h.get(f, k)[::stride, 0] for f in ("error", "tau", "F_d", "dhat",
                                                           "switching")}
                if k < n:  # a stopped scenario has a shorter history: pad with NaN
                    m = len(out["t"]) - len(d["error"])
                    d = {f: np.concatenate([v, np.full((m, 4), np.nan)]) for f, v in d.items()}
                out[name] = d
                out["order"].append(name)
        return out

    def results(self) -> list[RunResult]:
        """Every scenario's recorded history (the ring buffer) and settings, primary first."""
        with self._lock:
            return [sc.sim.result() for sc in self._scenarios]

    def scenario_names(self) -> list[str]:
        with self._lock:
            return [sc.name for sc in self._scenarios]

    def settings(self) -> dict[str, Any]:
        """Everything needed to reproduce what is running, JSON-ready."""
        with self._lock:
            return {
                "app": {"speed": self._speed, "loop": self.loop, "compare": self._compare,
                        "trajectory": self._traj_name, "controller": self._controller,
                        "target": None if self._target is None else self._target.tolist(),
                        "time": self._time()},
                "gains": {n: g.to_dict() for n, g in self._gains.items()},
                "scenarios": [sc.sim.settings() for sc in self._scenarios],
                "figures": {sc.name: sc.metrics.figures() for sc in self._scenarios},
            }

    def history_span(self) -> tuple[float, float]:
        """(first, last) recorded time (s) of the primary scenario; (0, 0) if empty."""
        with self._lock:
            h = self._primary.sim.history
            if len(h) == 0:
                return 0.0, 0.0
            t = h.times()
            return float(t[0]), float(t[-1])

    def recorded_poses(self, t: float) -> list[tuple[str, Array, Array, NDArray[np.bool_]]]:
        """For the replay scrubber: per scenario (name, X, X_d, saturated) recorded nearest
        to time t (s)."""
        out = []
        with self._lock:
            for sc in self._scenarios:
                h = sc.sim.history
                if len(h) == 0:
                    continue
                times = h.times()
                k = int(np.clip(np.searchsorted(times, t), 0, len(times) - 1))
                n = len(times) - k
                out.append((sc.name, h.get("X", n)[0, 0].copy(), h.get("ref", n)[0, 0].copy(),
                            h.get("saturated", n)[0, 0].copy()))
        return out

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
