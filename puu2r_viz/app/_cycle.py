"""The cycle command of ``SimulationRunner``: plan a pick-and-place cycle and run it."""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

from ..cycle import CyclePlan, CycleSpec, PlanLimits
from ..model import MechanismParams
from ..sim import PickPlaceCycle, PlantConfig, check_trajectory, pick_place_cycle
from ._reference import CYCLE, Reference
from ._runstate import RunState
from ._scenarios import Scenarios


def plan_limits(limits: PlanLimits, plant: PlantConfig) -> PlanLimits:
    """``limits`` with the plant's rail friction reserved: the planner knows the friction
    the plant has (not its fixed payload, which the registered cycle ignores too)."""
    return dataclasses.replace(limits, viscous=float(plant.viscous),
                               coulomb=float(plant.coulomb))


class CycleCommands:
    """``set_cycle`` and ``cycle_plan`` of ``SimulationRunner`` (mixed into it: it uses its
    lock, scenarios, reference and plant, and lands between two control steps)."""

    _lock: threading.RLock
    _sc: Scenarios
    _ref: Reference
    _run: RunState
    _plant: PlantConfig
    params: MechanismParams

    def set_cycle(self, spec: CycleSpec, payload: float, limits: PlanLimits) -> PickPlaceCycle:
        """Plan the cycle (``payload`` kg picked, ``limits`` with the plant's friction
        reserved) and run it from t = 0 as 'pick_and_place_cycle'; the menu's cycle is this
        plan from then on (on this mechanism). Planning (about 0.1 s) runs outside the
        lock: the simulation goes on meanwhile.

        Raises:
            ValueError, WorkspaceError: the cycle leaves the workspace, nears a
                singularity or cannot meet the limits (the message gives the point and the
                limit); nothing changed.
        """
        params, plant = self.params, self._plant
        traj = pick_place_cycle(params, payload=payload, spec=spec,
                                limits=plan_limits(limits, plant))
        check_trajectory(params, traj)
        with self._lock:
            if self.params is not params:
                raise ValueError("the mechanism changed while the cycle was planned; "
                                 "nothing changed (try again)")
            self._ref.cycle = traj
            self._sc.set_trajectory(traj, restart_time=True)
            self._ref.set(traj, CYCLE)
            self._run.reset()
        return traj

    @property
    def cycle_plan(self) -> CyclePlan | None:
        """The plan of the cycle that runs (None: the reference is no cycle)."""
        traj: Any = self._ref.traj
        return traj.plan if isinstance(traj, PickPlaceCycle) else None




def cycle_settings(traj: Any, scenarios: Any) -> dict[str, Any]:
    """For ``settings()`` (the export's settings.json): the running cycle (its spec, limits,
    payload, figures, arrival windows) and per scenario its place-point figures; {} for
    another reference."""
    if not isinstance(traj, PickPlaceCycle):
        return {}
    plan = traj.plan
    return {"cycle": {"spec": plan.spec.to_dict(), "limits": plan.limits.to_dict(),
                      "payload_kg": plan.payload, "summary": plan.summary(),
                      "force_limit_N": plan.params.force_limit,
                      "arrivals": [list(w) for w in traj.arrivals()]},
            "arrivals": {sc.name: [dataclasses.asdict(a) for a in sc.arrivals(traj)]
                         for sc in scenarios}}


__all__ = ["CycleCommands", "cycle_settings", "plan_limits"]
