"""Wall time of the test suite: the developer's loop (``-m "not slow"``) and the whole suite.

    python benchmarks/bench_tests.py                  # both tiers, the numba cache as it is
    python benchmarks/bench_tests.py --tier fast      # the developer's loop only
    python benchmarks/bench_tests.py --tier full --cold --busy-core
                                                      # as in a fresh clone, one core busy
    python benchmarks/bench_tests.py --workers 0      # one process (no xdist)

Each tier runs as ``python -m pytest -q [-m "not slow"] -n WORKERS`` from the repository
root, in its own process; ``--cold`` gives it an empty numba cache (a fresh
NUMBA_CACHE_DIR, as a fresh clone has), ``--busy-core`` keeps one core busy with a spin
loop for the whole run (the CI figure of the README is measured so). Prints the machine,
the load average before and after, the date, the commit and per tier the wall time, the
outcome counts pytest reports and the share of the suite's tests the tier runs. Exit
status: 1 when a tier fails.
"""

from __future__ import annotations

import argparse
import datetime
import multiprocessing
import os
import platform
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import report

ROOT = Path(__file__).resolve().parents[1]
TIERS = {"fast": ["-m", "not slow"], "full": []}
"""Tier name -> the pytest arguments that select it."""
COUNT = re.compile(r"(\d+) (passed|failed|skipped|deselected|errors?|xfailed|xpassed)")


def _spin() -> None:
    while True:
        pass


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                         capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()
    return (out.stdout.strip() or "unknown") + (" (with uncommitted changes)" if dirty else "")


def run_tier(name: str, workers: str, cold: bool, extra: list[str]) -> dict[str, object]:
    """Run one tier; returns its wall time (s), counts and exit status."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    tmp = None
    if cold:
        tmp = tempfile.TemporaryDirectory(prefix="bench_tests_numba_")
        env["NUMBA_CACHE_DIR"] = tmp.name
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", workers,
           *TIERS[name], *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if tmp is not None:
        tmp.cleanup()
    summary = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    counts = {kind.rstrip("s") if kind.startswith("error") else kind: int(n)
              for n, kind in COUNT.findall(summary)}
    if proc.returncode not in (0, 5):
        sys.stderr.write(proc.stdout[-4000:] + proc.stderr[-2000:])
    return {"wall": wall, "counts": counts, "status": proc.returncode, "summary": summary,
            "cmd": shlex.join(cmd[1:])}


def collected(extra: list[str]) -> int:
    """How many tests the whole suite has (``pytest --collect-only``; xdist's summary line
    does not say how many a tier deselected); 0 if unknown."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
           "-n", "0", *extra]
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True).stdout
    found = re.search(r"(\d+) tests? collected", out)
    return int(found.group(1)) if found else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tier", choices=("fast", "full", "both"), default="both")
    ap.add_argument("--workers", default="auto", help="xdist workers: a number, auto, 0 = none")
    ap.add_argument("--cold", action="store_true", help="an empty numba cache per tier")
    ap.add_argument("--busy-core", action="store_true", help="keep one core busy meanwhile")
    ap.add_argument("--record", action="store_true",
                    help="also write the table to docs/benchmarks/parts/tests.md")
    ap.add_argument("pytest_args", nargs="*", help="more pytest arguments (after --)")
    args = ap.parse_args(argv)
    load0 = report.load()
    rows = []
    tiers = ("fast", "full") if args.tier == "both" else (args.tier,)

    print(f"date      {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}")
    print(f"machine   {platform.node()}: {_cpu_model()}, {os.cpu_count()} logical cores, "
          f"Python {platform.python_version()}, {platform.system()} {platform.release()}")
    print(f"commit    {_commit()}")
    print(f"load      {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min) before")
    print(f"settings  workers {args.workers}, numba cache {'cold' if args.cold else 'as is'}"
          f"{', one core kept busy' if args.busy_core else ''}")
    spinner = None
    if args.busy_core:
        spinner = multiprocessing.Process(target=_spin, daemon=True)
        spinner.start()
    failed = False
    suite = collected(args.pytest_args)
    try:
        for name in tiers:
            r = run_tier(name, args.workers, args.cold, args.pytest_args)
            c = r["counts"]
            ran = sum(v for k, v in c.items() if k != "deselected")
            total = max(ran + c.get("deselected", 0), suite)
            share = f", {100 * ran / total:.0f} % of the {total} tests" if total else ""
            print(f"{name:<9} {r['wall']:7.1f} s wall: {r['summary']}{share}")
            print(f"          python {r['cmd']}")
            rows.append((name, f"{r['wall']:.0f} s", f"{r['summary']}{share}",
                         f"`python {r['cmd']}`"))
            failed |= r["status"] not in (0,)
    finally:
        if spinner is not None:
            spinner.terminate()
            spinner.join()
    print(f"load      {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min) after")
    if args.record and rows:
        report.record("tests", "The test suite", ("tier", "wall", "result", "command"), rows,
                      load_before=load0, goal="the fast tier <= 4 min warm, >= 70 % of the "
                      "tests; the whole suite <= 10 min in a fresh clone with one core busy",
                      notes=f"Workers {args.workers}; numba cache "
                      f"{'cold' if args.cold else 'as it was'}"
                      f"{'; one core kept busy' if args.busy_core else ''}.")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
