"""Store the engine reference: poses and metrics of every built-in controller on every
named trajectory, made with the simulator path of the day this file was written (the
Python-stepped loop of commit 3813239), so that a rewritten engine can be held to it.

Run from the repository root:  PYTHONPATH=. python tests/data/make_engine_reference.py
Writes tests/data/engine_reference.npz (test: tests/test_engine_reference.py).

Setting: the paper's (payload 1 kg unknown to the controllers, the sinusoidal disturbance,
1 ms control, RK4 at 1 ms), noise-free; plus a batch of three plants (payloads 0, 1, 3 kg,
one with rail friction) for the batched path. Poses X, Xdot are kept every SUB-th step.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from puu2r_viz.control import PRESETS, make_controller
from puu2r_viz.experiments._reproduce import Variant
from puu2r_viz.metrics import result_metrics
from puu2r_viz.model import MechanismParams
from puu2r_viz.sim import PlantConfig, SimConfig, Simulator, named_trajectory, paper_disturbance

SUB = 5
"""Keep every SUB-th control step of the pose histories."""

TRAJECTORIES = {"experiment1": 10.0, "experiment2": 5.0, "pick_and_place": 4.0, "hold": 2.0}
"""Named trajectory -> simulated duration (s)."""

BATCH_PLANTS = (PlantConfig(payload=0.0), PlantConfig(payload=1.0),
                PlantConfig(payload=3.0, viscous=5.0, coulomb=1.0))
BATCH_CONTROLLERS = ("pid", "smc_bl", "aftsmco", "tsmo")

OUT = Path(__file__).with_name("engine_reference.npz")

REFERENCE_PRESETS = {"pid": "pid", "smc": "smc_disturbance", "smc_robust": "smc_robust",
                     "smc_bl": "smc_bl", "aftsmco": "aftsmco", "tsm": "tsm", "tsmo": "tsmo",
                     "ctc": "ctc"}
"""The stored rows and the gains they were made with, fixed here (not the reproduction's
table, whose rows may change meaning: its tsm/tsmo rows now use a sized switching gain):
'smc' had the disturbance-sized switching gain, 'tsm'/'tsmo' their family defaults."""


def default_variants() -> list[Variant]:
    """The variants of the stored reference (see REFERENCE_PRESETS)."""
    return [Variant(row, PRESETS[p].controller, PRESETS[p].gains)
            for row, p in REFERENCE_PRESETS.items()]


def run(variant, traj_name: str, duration: float, plants) -> tuple[dict, list]:
    P = MechanismParams()
    batch = len(plants) if isinstance(plants, (list, tuple)) else 1
    ctrl = make_controller(variant.controller, P, variant.gains, batch=batch)
    sim = Simulator(P, ctrl, named_trajectory(traj_name, P), plants, paper_disturbance(),
                    SimConfig())
    res = sim.run(duration)
    metrics = [dataclasses.asdict(result_metrics(res, b)) for b in range(batch)]
    stops = [None if s is None else [s.kind, s.time] for s in res.stops]
    return {"t": res.t[::SUB], "X": res["X"][::SUB], "Xdot": res["Xdot"][::SUB],
            "tau": res["tau"][::SUB]}, [metrics, stops, len(res.t)]


def main() -> None:
    arrays, meta = {}, {}
    variants = {v.name: v for v in default_variants()}
    for vname, v in variants.items():
        for tname, T in TRAJECTORIES.items():
            key = f"{vname}/{tname}"
            a, m = run(v, tname, T, PlantConfig(payload=1.0))
            arrays.update({f"{key}/{k}": x for k, x in a.items()})
            meta[key] = m
            print(key, m[0][0]["cost"], m[1])
    for vname in BATCH_CONTROLLERS:
        key = f"batch/{vname}/experiment1"
        a, m = run(variants[vname], "experiment1", 3.0, list(BATCH_PLANTS))
        arrays.update({f"{key}/{k}": x for k, x in a.items()})
        meta[key] = m
        print(key, [x["cost"] for x in m[0]], m[1])
    np.savez_compressed(OUT, meta=np.array(json.dumps(meta)), sub=np.array(SUB), **arrays)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
