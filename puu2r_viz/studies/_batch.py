"""Many closed-loop runs as lockstep batches, keeping each run's metrics, not its history.

A ``Job`` is one run: a controller family, its gains and a ``Scenario`` (experiment, true
plant, disturbance, duration). ``evaluate`` groups jobs that can share a simulator (same
family, experiment, disturbance and duration), cuts each group into chunks of at most
``chunk_size`` scenarios, runs every chunk as one ``Simulator`` batch and returns one
``Outcome`` (metrics and stop reason) per job, in the jobs' order.

The chunks are the unit of work of every executor: in-process they run one after the
other, on Dask each is a task. The same chunks in the same order give the same numbers
either way. (Today's simulator draws the measurement noise of a batch from one generator
seeded by ``SimConfig.seed``, so a noisy scenario's noise depends on its place in its
chunk; the chunking is deterministic, so results are reproducible and identical across
executors, but they change if ``chunk_size`` changes.)

Memory: a chunk keeps a ring buffer of ``PIECE`` control steps and folds it into running
sums after each piece, so memory does not grow with the run's length.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..config import make_trajectory
from ..control import Gains, make_controller
from ..metrics import Metrics, RunningMetrics
from ..model import MechanismParams
from ..sim import DisturbanceConfig, PlantConfig, SimConfig, Simulator, StopReason

Array = NDArray[np.float64]

PIECE = 500
"""Control steps simulated between two folds of the history into the metric sums."""


class Cancelled(Exception):
    """Raised inside a study when its cancel flag was set; finished work is kept."""


@dataclass(frozen=True)
class Scenario:
    """Where a run happens.

    Attributes:
        experiment: trajectory id (puu2r_viz.config.EXPERIMENTS).
        plant: the true plant (payload, mismatch, noise), unknown to the controller.
        disturbance: external force on the platform.
        duration: run length (s); None = the trajectory's.
        label: short name for tables (e.g. 'experiment1 1kg').
    """

    experiment: str
    plant: PlantConfig = field(default_factory=PlantConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    duration: float | None = None
    label: str = ""


@dataclass(frozen=True)
class Job:
    """One closed-loop run: controller family id, its gains, the scenario."""

    controller: str
    gains: Gains
    scenario: Scenario


@dataclass(frozen=True)
class Outcome:
    """What a study keeps of a run: its metrics (up to the stop, if it stopped), the stop
    reason (None: ran to the end) and the run's full duration (s)."""

    metrics: Metrics
    stop: StopReason | None
    duration: float

    @property
    def completed(self) -> bool:
        return self.stop is None

    @property
    def lost_fraction(self) -> float:
        """Share of the run not simulated because it stopped (0 when completed)."""
        return 0.0 if self.stop is None else max(0.0, 1.0 - self.stop.time / self.duration)


@dataclass(frozen=True)
class Chunk:
    """A batch that runs as one Simulator: jobs of one family, experiment, disturbance and
    duration, with per-scenario gains and plants. Picklable (sent to Dask workers)."""

    controller: str
    experiment: str
    disturbance: DisturbanceConfig
    duration: float | None
    gains: tuple[Gains, ...]
    plants: tuple[PlantConfig, ...]
    mechanism: MechanismParams
    sim: SimConfig
    threads: int = 1

    @property
    def size(self) -> int:
        return len(self.gains)

    def steps(self) -> int:
        """Control steps of the whole chunk (its duration / dt)."""
        T = self.duration if self.duration is not None else make_trajectory(
            self.experiment, self.mechanism).duration
        return int(round(T / self.sim.dt))


def make_chunks(jobs: Sequence[Job], mechanism: MechanismParams, sim: SimConfig,
                chunk_size: int = 64, threads: int = 1) -> tuple[list[Chunk], list[list[int]]]:
    """Cut jobs into chunks; returns the chunks and, per chunk, the indices of its jobs."""
    if chunk_size < 1:
        raise ValueError(f"chunk_size: must be >= 1, got {chunk_size}")
    groups: dict[tuple, list[int]] = {}
    for i, j in enumerate(jobs):
        s = j.scenario
        groups.setdefault((j.controller, s.experiment, s.disturbance, s.duration), []).append(i)
    chunks, index = [], []
    for (ctrl, exp, dist, dur), idx in groups.items():
        for a in range(0, len(idx), chunk_size):
            part = idx[a:a + chunk_size]
            chunks.append(Chunk(ctrl, exp, dist, dur, tuple(jobs[i].gains for i in part),
                                tuple(jobs[i].scenario.plant for i in part), mechanism, sim,
                                threads))
            index.append(part)
    return chunks, index


@contextlib.contextmanager
def _numba_threads(n: int) -> Iterator[None]:
    """Run the batch kernels on ``n`` threads (numba's setting is per calling thread).

    One thread is the default: on a shared 2-core machine the per-step barrier of a
    parallel kernel costs more than it gains (measured: a 256-run batch 2.7x slower on
    two threads than on one at load 5); use Dask workers to use several cores."""
    import numba
    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def run_chunk(chunk: Chunk, on_steps: Callable[[int], None] | None = None,
              cancel: Callable[[], bool] | None = None) -> list[Outcome]:
    """Run one chunk; ``on_steps(k)`` is told every k scenario-steps done, ``cancel()``
    is polled between pieces (raises Cancelled). Returns one Outcome per scenario."""
    with _numba_threads(chunk.threads):
        mech = chunk.mechanism
        B = chunk.size
        ctrl = make_controller(chunk.controller, mech, list(chunk.gains), batch=B)
        traj = make_trajectory(chunk.experiment, mech)
        sim = Simulator(mech, ctrl, traj, list(chunk.plants), chunk.disturbance, chunk.sim,
                        capacity=PIECE)
        n = chunk.steps()
        T = n * chunk.sim.dt
        sums = [RunningMetrics() for _ in range(B)]  # the one metrics definition
        done = 0
        while done < n and sim.alive.any():
            if cancel is not None and cancel():
                raise Cancelled("cancelled")
            k = min(PIECE, n - done)
            before = sim.history.count
            sim.run(k * chunk.sim.dt)
            new = sim.history.count - before
            h = sim.history
            t = h.times(new)
            stop_t = np.array([math.inf if s is None else s.time for s in sim.stops])
            err, tau = h.get("error", new), h.get("tau", new)
            for b in range(B):  # each scenario's rows up to its stop
                keep = t <= stop_t[b] + 1e-12
                sums[b].update(t[keep], err[keep, b], tau[keep, b])
            if on_steps is not None:
                on_steps((n - done if not sim.alive.any() else k) * B)
            done += k
        return [Outcome(sums[b].result(), sim.stops[b], T) for b in range(B)]


ProgressFn = Callable[[float], None]
"""Told the fraction (0-1) of a study's simulated work done so far."""


class InProcess:
    """Runs chunks one after the other in this process (the default executor)."""

    name = "in-process"

    def run(self, chunks: Sequence[Chunk], progress: ProgressFn | None = None,
            cancel: Callable[[], bool] | None = None) -> list[list[Outcome]]:
        total = max(1, sum(c.steps() * c.size for c in chunks))
        done = [0]

        def tick(k: int) -> None:
            done[0] += k
            if progress is not None:
                progress(min(1.0, done[0] / total))
        return [run_chunk(c, tick, cancel) for c in chunks]

    def close(self) -> None:
        pass


def evaluate(jobs: Sequence[Job], mechanism: MechanismParams | None = None,
             sim: SimConfig | None = None, executor=None, chunk_size: int = 64,  # noqa: ANN001
             threads: int = 1, progress: ProgressFn | None = None,
             cancel: Callable[[], bool] | None = None) -> list[Outcome]:
    """One Outcome per job (same order): the runs batched in chunks on ``executor``
    (default InProcess). Raises Cancelled when ``cancel()`` becomes true."""
    if not jobs:
        return []
    chunks, index = make_chunks(jobs, mechanism or MechanismParams(), sim or SimConfig(),
                                chunk_size, threads)
    results = (executor or InProcess()).run(chunks, progress, cancel)
    out: list[Outcome | None] = [None] * len(jobs)
    for idx, res in zip(index, results, strict=True):
        for i, o in zip(idx, res, strict=True):
            out[i] = o
    return out  # type: ignore[return-value]
