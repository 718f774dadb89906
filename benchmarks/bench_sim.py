"""Simulation speed: one closed-loop run of Experiment 1, and 256 scenarios in lockstep.

Run: python benchmarks/bench_sim.py [--profile]   (numbers go into README "Speed")
Setting: AFTSMCO (and the others), payload 1 kg, the paper's disturbance, 1 kHz control,
RK4 at 1 ms, 10 s simulated.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np
from bench_model import machine

import puu2r_viz as pv
from puu2r_viz.control import CONTROLLERS, make_controller
from puu2r_viz.sim import PlantConfig, Simulator, experiment1, paper_disturbance


def single(name: str, P: pv.MechanismParams, repeat: int = 3) -> float:
    """Best wall time (s) of a 10 s Experiment 1 run of controller ``name``."""
    best = np.inf
    for _ in range(repeat):
        sim = Simulator(P, make_controller(name, P), experiment1(), PlantConfig(payload=1.0),
                        paper_disturbance())
        t0 = time.perf_counter()
        sim.run()
        best = min(best, time.perf_counter() - t0)
    return best


def batch(P: pv.MechanismParams, n: int = 256, seconds: float = 2.0) -> float:
    """Scenario-steps per second of n AFTSMCO scenarios (payloads 0-3 kg) in lockstep."""
    gains = CONTROLLERS["aftsmco"].gains_type()
    plants = [PlantConfig(payload=3.0 * k / (n - 1)) for k in range(n)]
    sim = Simulator(P, make_controller("aftsmco", P, gains, batch=n), experiment1(), plants,
                    paper_disturbance())
    sim.run(0.05)
    t0 = time.perf_counter()
    sim.run(seconds)
    return n * round(seconds / sim.config.dt) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one run")
    args = ap.parse_args()
    P = pv.MechanismParams()
    print(f"# puu2r-viz simulation benchmark, {time.strftime('%Y-%m-%d')}, {machine()}")
    single("aftsmco", P, 1)  # compile / warm the caches
    print(f"{'controller':10s} {'10 s run (s)':>13s} {'x real time':>12s} {'us/step':>9s}")
    for name in ("aftsmco", "pid", "smc", "ctc", "tsmo"):
        t = single(name, P)
        print(f"{name:10s} {t:13.3f} {10.0 / t:12.1f} {t / 1e4 * 1e6:9.1f}")
    rate = batch(P)
    print(f"batch: 256 AFTSMCO scenarios of Experiment 1 in lockstep: {rate:,.0f} scenario-steps/s")
    if args.profile:
        sim = Simulator(P, make_controller("aftsmco", P), experiment1(), PlantConfig(payload=1.0),
                        paper_disturbance())
        cProfile.runctx("sim.run(3.0)", globals(), {"sim": sim}, "/tmp/puu2r_bench.prof")
        pstats.Stats("/tmp/puu2r_bench.prof").sort_stats("tottime").print_stats(12)


if __name__ == "__main__":
    main()
