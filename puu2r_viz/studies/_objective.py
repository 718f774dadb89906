"""The one objective every family is tuned against (MECHANISM.md "Fair comparison").

Mean whole-run Jc over the paper's experiments (``sim.EXPERIMENTS``: Experiments 1 and 2)
at payloads 0, 1 and 2 kg (unknown to the
controller), the paper's disturbance and a small measurement noise (10 um and 0.1 mrad on
the pose, 1 mm/s and 10 mrad/s on the velocity). A candidate is infeasible when a run stops
or when its mean chattering index exceeds 1 N per step; infeasible candidates get
``PENALTY + lost fraction + (1 - 1/chattering if chattering > 1)`` (at least 1, far above
any feasible Jc: a run stops at 5 cm), so CMA-ES still sees a slope towards feasibility.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..control import Gains
from ..model import MechanismParams
from ..sim import EXPERIMENTS, PlantConfig, SimConfig, paper_disturbance
from ._batch import Job, Outcome, ProgressFn, Scenario, evaluate

PAYLOADS = (0.0, 1.0, 2.0)
"""Payloads of the objective (kg)."""
NOISE_POS = (1e-5, 1e-5, 1e-5, 1e-4)
"""Pose measurement noise std (m, m, m, rad)."""
NOISE_VEL = (1e-3, 1e-3, 1e-3, 1e-2)
"""Velocity measurement noise std (m/s, ..., rad/s)."""
MAX_CHATTERING = 1.0
"""Largest feasible mean chattering index (N per step)."""
PENALTY = 1.0
"""Base objective of an infeasible candidate (above any feasible Jc)."""


def objective_scenarios(duration_scale: float = 1.0,
                        plant: PlantConfig | None = None) -> list[Scenario]:
    """The scenarios of the objective, every experiment x every payload (6), labelled
    'exp1 0kg' (``duration_scale`` < 1 shortens them: tests). ``plant``: the plant they
    run on (default the ideal one; e.g. ``PlantConfig().with_preset('hardware')``), its
    payload and noise set by the objective."""
    base = plant or PlantConfig()
    out = []
    for exp in EXPERIMENTS.values():
        for p in PAYLOADS:
            out.append(Scenario(exp.trajectory, dataclasses.replace(
                                    base, payload=p, noise_pos=NOISE_POS, noise_vel=NOISE_VEL),
                                paper_disturbance(),
                                None if duration_scale == 1.0 else exp.duration * duration_scale,
                                f"{exp.short} {p:g}kg"))
    return out


@dataclass(frozen=True)
class Score:
    """A candidate's score on the objective.

    Attributes:
        value: the objective minimised (mean Jc, or the penalty when infeasible).
        feasible: every run completed and mean chattering <= MAX_CHATTERING.
        cost: mean whole-run Jc over the scenarios (also when infeasible).
        cost_after_1s: mean Jc after 1 s. chattering: mean chattering index (N/step).
        reason: why infeasible ('' when feasible).
    """

    value: float
    feasible: bool
    cost: float
    cost_after_1s: float
    chattering: float
    reason: str


@dataclass(frozen=True)
class Evaluation(Score):
    """A candidate's score with its runs. outcomes: per scenario (objective_scenarios
    order)."""

    outcomes: tuple[Outcome, ...]


def score(outcomes: Sequence[Outcome], labels: Sequence[str] = ()) -> Evaluation:
    """The objective of one candidate from its per-scenario outcomes."""
    cost = float(np.mean([o.metrics.cost for o in outcomes]))
    late = float(np.mean([o.metrics.cost_after_1s for o in outcomes]))
    chat = float(np.mean([o.metrics.chattering_N for o in outcomes]))
    stopped = [(labels[i] if i < len(labels) else str(i), o.stop)
               for i, o in enumerate(outcomes) if o.stop is not None]
    reasons = [f"{lab}: {s.kind} at {s.time:.2f} s" for lab, s in stopped]
    if chat > MAX_CHATTERING:
        reasons.append(f"chattering {chat:.3g} N/step > {MAX_CHATTERING:g}")
    feasible = not reasons and np.isfinite(cost)
    if feasible:
        value = cost
    else:
        lost = float(np.mean([o.lost_fraction for o in outcomes]))
        value = PENALTY + lost + (1.0 - 1.0 / chat if chat > MAX_CHATTERING else 0.0)
    return Evaluation(float(value), bool(feasible), cost, late, chat, "; ".join(reasons),
                      tuple(outcomes))


def evaluate_candidates(controller: str, candidates: Sequence[Gains],
                        scenarios: Sequence[Scenario] | None = None,
                        mechanism: MechanismParams | None = None, sim: SimConfig | None = None,
                        executor=None, chunk_size: int = 64, threads: int | None = None,  # noqa: ANN001
                        progress: ProgressFn | None = None,
                        cancel: Callable[[], bool] | None = None) -> list[Evaluation]:
    """Score gain sets of one family on the objective's scenarios, all in one batch."""
    scen = list(scenarios or objective_scenarios())
    jobs = [Job(controller, g, s) for g in candidates for s in scen]
    outs = evaluate(jobs, mechanism, sim, executor, chunk_size, threads, progress, cancel)
    labels = [s.label for s in scen]
    n = len(scen)
    return [score(outs[i * n:(i + 1) * n], labels) for i in range(len(candidates))]
