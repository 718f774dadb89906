"""Simulation speed: the three figures of README "Speed".

1. one 10 s closed-loop run of Experiment 1 in-process (x real time), per controller;
2. 256 AFTSMCO scenarios (payloads 0-3 kg) in lockstep on every core (scenario-steps/s);
3. the same single run from the CLI, warm, ``--no-figures``, whole process (wall s);
plus the Python path of a user controller (examples/my_controller.py) for scale.

Run: PYTHONPATH=. python benchmarks/bench_sim.py [--profile]
Setting: payload 1 kg, the paper's disturbance, 1 kHz control, RK4 at 1 ms. The machine is
shared: each figure is the best of a few repeats, with CPU time beside wall time (under
load, the CPU time of this process is the closer measure of the engine itself).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_model import machine

import puu2r_viz as pv
from puu2r_viz.control import CONTROLLERS, make_controller
from puu2r_viz.sim import PlantConfig, Simulator, experiment1, paper_disturbance

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def single(name: str, P: pv.MechanismParams, repeat: int = 3,
           plant: str = "ideal") -> tuple[float, float]:
    """Best (wall, cpu) time (s) of a 10 s Experiment 1 run of controller ``name`` on the
    named plant (``PLANT_PRESETS``)."""
    best = (np.inf, np.inf)
    for _ in range(repeat):
        sim = Simulator(P, make_controller(name, P), experiment1(),
                        PlantConfig(payload=1.0).with_preset(plant), paper_disturbance())
        best = min(best, _timed(sim.run))
    return best


def batch(P: pv.MechanismParams, n: int = 256, seconds: float = 2.0,
          repeat: int = 2) -> tuple[float, float]:
    """Scenario-steps per second (by wall, by cpu / threads) of n AFTSMCO scenarios."""
    gains = CONTROLLERS["aftsmco"].gains_type()
    plants = [PlantConfig(payload=3.0 * k / (n - 1)) for k in range(n)]
    best = (0.0, 0.0)
    for _ in range(repeat):
        sim = Simulator(P, make_controller("aftsmco", P, gains, batch=n), experiment1(), plants,
                        paper_disturbance())
        sim.run(0.05)
        w, c = _timed(lambda s=sim: s.run(seconds))
        steps = n * round(seconds / sim.config.dt)
        import numba
        best = max(best, (steps / w, steps / (c / numba.get_num_threads())))
    return best


def cli(repeat: int = 3) -> float:
    """Best wall time (s) of ``python -m puu2r_viz run ... --no-figures`` (warm caches)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    best = np.inf
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "puu2r_viz", "run", "--controller", "aftsmco",
               "--experiment", "experiment1", "--out", out, "--no-figures", "--quiet"]
        subprocess.run(cmd, env=env, check=True, capture_output=True)  # warm
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one run")
    args = ap.parse_args()
    P = pv.MechanismParams()
    print(f"# puu2r-viz simulation benchmark, {time.strftime('%Y-%m-%d %H:%M')}, {machine()}")
    print(f"# load average before: {os.getloadavg()[0]:.2f}")
    single("aftsmco", P, 1)  # compile / warm the caches
    print(f"{'controller':12s} {'10 s run (s)':>13s} {'x real time':>12s} {'cpu (s)':>8s} "
          f"{'x rt by cpu':>12s} {'us/step':>8s}")
    for name in ("aftsmco", "pid", "smc", "ctc", "tsmo"):
        w, c = single(name, P)
        print(f"{name:12s} {w:13.3f} {10.0 / w:12.1f} {c:8.3f} {10.0 / c:12.1f} "
              f"{w / 1e4 * 1e6:8.1f}")
    single("aftsmco", P, 1, "hardware")  # compile the hardware paths
    for name in ("aftsmco", "pid", "smc"):
        w, c = single(name, P, plant="hardware")
        print(f"{name + ' hw':12s} {w:13.3f} {10.0 / w:12.1f} {c:8.3f} {10.0 / c:12.1f} "
              f"{w / 1e4 * 1e6:8.1f}   (--plant hardware)")
    user = f"{ROOT / 'examples' / 'my_controller.py'}:PDGravity"  # loading registers nothing
    Simulator(P, make_controller(user, P), experiment1()).run(0.01)  # compile the path
    w, c = single(user, P, 1)
    print(f"{'user (py)':12s} {w:13.3f} {10.0 / w:12.1f} {c:8.3f} {10.0 / c:12.1f} "
          f"{w / 1e4 * 1e6:8.1f}   (examples/my_controller.py, Python path)")
    rate_w, rate_c = batch(P)
    print(f"batch: 256 AFTSMCO scenarios of Experiment 1 in lockstep: {rate_w:,.0f} "
          f"scenario-steps/s (wall), {rate_c:,.0f} by cpu time / threads")
    print(f"cli: python -m puu2r_viz run --controller aftsmco --no-figures, warm: "
          f"{cli():.2f} s wall")
    print(f"# load average after: {os.getloadavg()[0]:.2f}")
    if args.profile:
        sim = Simulator(P, make_controller("aftsmco", P), experiment1(), PlantConfig(payload=1.0),
                        paper_disturbance())
        cProfile.runctx("sim.run(3.0)", globals(), {"sim": sim}, "/tmp/puu2r_bench.prof")
        pstats.Stats("/tmp/puu2r_bench.prof").sort_stats("tottime").print_stats(12)


if __name__ == "__main__":
    main()
