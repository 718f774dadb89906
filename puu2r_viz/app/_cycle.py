"""The pick-and-place cycle of the app: planned from the Cycle tab's parameters
(``planned_cycle``, then ``SimulationRunner.set_trajectory(CYCLE, planned)``) and written
into the export's settings."""

from __future__ import annotations

import dataclasses
from typing import Any

from ..cycle import CycleSpec, PlanLimits
from ..model import MechanismParams
from ..sim import PickPlaceCycle, PlantConfig, check_trajectory, pick_place_cycle


def plan_limits(limits: PlanLimits, plant: PlantConfig) -> PlanLimits:
    """``limits`` with the plant's rail friction reserved: the planner knows the friction
    the plant has (not its fixed payload, which the registered cycle ignores too)."""
    return dataclasses.replace(limits, viscous=float(plant.viscous),
                               coulomb=float(plant.coulomb))


def planned_cycle(params: MechanismParams, plant: PlantConfig, spec: CycleSpec,
                  payload: float, limits: PlanLimits) -> PickPlaceCycle:
    """The cycle planned at ``payload`` (kg) picked, with ``plant``'s friction reserved,
    as a checked reference (about 0.1 s: call it outside the runner's lock).

    Raises:
        ValueError, WorkspaceError: the cycle leaves the workspace, nears a singularity
            or cannot meet the limits (the message gives the point and the limit).
    """
    traj = pick_place_cycle(params, payload=payload, spec=spec,
                            limits=plan_limits(limits, plant))
    check_trajectory(params, traj)
    return traj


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


__all__ = ["cycle_settings", "plan_limits", "planned_cycle"]
