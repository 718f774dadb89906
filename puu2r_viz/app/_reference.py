"""The reference every scenario of the app follows: which trajectory (by app id), the
dragged target, and how each selection or drag becomes a checked ``Trajectory``."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..model import MechanismParams
from ..sim import TRAJECTORIES as SIM_TRAJECTORIES
from ..sim import (
    Hold,
    PlantConfig,
    SimConfig,
    Trajectory,
    Waypoints,
    check_trajectory,
    named_trajectory,
    point_to_point,
)

Array = NDArray[np.float64]

TRAJECTORIES: dict[str, str] = {**{name: e.label for name, e in SIM_TRAJECTORIES.items()},
                                 "target": "Drag a target"}
"""Trajectory ids the app offers, with labels: the sim registry's (one home for the names
and labels; those registered before the app is imported) and the app's own dragged target."""


def _hold(pose: Array) -> Trajectory:
    return Hold(tuple(float(v) for v in pose))  # type: ignore[arg-type]


def check_name(name: str) -> None:
    if name not in TRAJECTORIES:
        raise ValueError(f"unknown trajectory {name!r}; known: {', '.join(TRAJECTORIES)}")


class Reference:
    """The current reference (not thread-safe: the runner holds its lock).

    Attributes:
        traj: the trajectory. name: its id in ``TRAJECTORIES``. target: the last dragged
            target (4,) (m, rad) or None. id: changes with every new trajectory.
        plant, sim: the plant and timing a planned reference (the pick-and-place cycle)
            is planned for when selected (None: a run's defaults, 1 kg picked at 1 ms).
    """

    def __init__(self, params: MechanismParams, name: str, plant: PlantConfig | None = None,
                 sim: SimConfig | None = None):
        self.params = params
        self.name = name
        self.plant, self.sim = plant, sim
        self.target: Array | None = None
        self.id = 0
        if name == "target":
            self.traj = _hold(params.home_pose)
        else:
            check_name(name)
            self.traj = named_trajectory(name, params, plant, sim)

    def set(self, traj: Trajectory, name: str) -> None:
        self.traj, self.name = traj, name
        self.id += 1

    def pose(self, t: float) -> Array:
        """X_d (4,) at time t (s)."""
        return self.traj.sample(t)[0]

    def select(self, name: str, t: float) -> tuple[Trajectory, bool]:
        """The checked trajectory of id ``name`` selected at time ``t`` and whether the run
        restarts: 'hold' and 'target' hold the pose at ``t``, the others start at 0."""
        check_name(name)
        if name in ("hold", "target"):
            traj, restart = _hold(self.pose(t)), False
        else:
            traj, restart = named_trajectory(name, self.params, self.plant, self.sim), True
        check_trajectory(self.params, traj)
        return traj, restart

    def move(self, target: Array, t: float) -> Trajectory:
        """The checked quintic move from the reference at ``t`` to ``target`` (4,), held."""
        traj = point_to_point(self.pose(t), target, start_time=t, hold=True)
        check_trajectory(self.params, traj)
        return traj

    def settled(self) -> Trajectory | None:
        """For a reset: a held move restarts as holding its end (None: keep as is)."""
        if self.name in ("hold", "target") and isinstance(self.traj, Waypoints):
            return _hold(self.traj.poses[-1])
        return None

    def path(self, t: float, n: int) -> Array:
        """(N, 3) points of the desired tool path (see ``SimulationRunner.reference_path``)."""
        traj = self.traj
        if math.isfinite(traj.duration):
            t0, t1 = 0.0, traj.duration
        elif isinstance(traj, Waypoints):
            t0 = traj.start_time
            t1 = t0 + sum(traj.durations)
        else:
            t0, t1 = t, t
        return traj.sample_many(np.linspace(t0, t1, n if t1 > t0 else 1))[0][:, :3].copy()


__all__ = ["TRAJECTORIES", "Reference"]
