"""Max |tau| per actuator along Experiments 1 and 2 (inverse dynamics on the reference).

Run: python scripts/force_envelope.py   (numbers quoted in README "Model")
"""

import dataclasses

import numpy as np

import puu2r_viz as pv
from puu2r_viz.sim import experiment1, experiment2

P = pv.MechanismParams()
print("| experiment | payload (kg) | max |tau_1..4| (N) | limit (N) |")
print("|---|---|---|---|")
for traj in (experiment1(), experiment2()):
    t = np.arange(0.0, traj.duration, 1e-3)
    X, Xd, Xdd = traj.sample_many(t)
    for payload in (0.0, 1.0):
        p = dataclasses.replace(P, payload=payload)
        tau = np.abs(pv.inverse_dynamics(p, X, Xd, Xdd)).max(axis=0)
        print(f"| {traj.name} | {payload:g} | {', '.join(f'{v:.1f}' for v in tau)} | "
              f"{p.force_limit:g} |")
