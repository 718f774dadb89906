"""The paper's experiments (Figures 4-8, Table 4), headless, with the protocol made explicit.

Protocol (see README "Reproducing the paper"):
- Setting: Experiments 1 and 2 of MECHANISM.md, payload 1 kg in the plant (unknown to the
  controllers), the sinusoidal disturbance, start at rest at X_d(0) + (1 mm, -1 mm, 0,
  0.01 rad), 1 ms control period, RK4 at 1 ms. The ideal case: no payload, no disturbance.
- Controllers: the default gains of ``puu2r_viz.control._defaults``; SMC in three
  variants: ``smc`` with a switching gain sized for the disturbance alone, ``smc_robust``
  with one that dominates disturbance plus payload, ``smc_bl`` the robust one with a
  boundary layer; plus the ablations ``tsm``, ``tsmo`` and the textbook ``ctc``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config, make_trajectory
from ..control import CONTROLLERS, Gains, SMCGains, make_controller
from ..metrics import Metrics, result_metrics
from ..model import MechanismParams
from ..sim import DisturbanceConfig, PlantConfig, RunResult, SimConfig, Simulator

TABLE_COLUMNS = ("experiment", "controller", "cost", "cost_after_1s", "rms_x_mm", "rms_y_mm",
                 "rms_z_mm", "rms_alpha_mrad", "max_pos_error_mm", "max_pos_error_after_1s_mm",
                 "chattering_N")

# SMC switching gains (N, N, N, N m). Disturbance alone: its amplitude (5 N, 0.2 N m) plus
# 10 %. Disturbance plus a 1 kg payload: its weight (9.81 N on z) and its inertial force in
# Experiment 2 (R w^2 = 7.9 m/s^2 on x, y; h w^2 = 1.6 m/s^2 on z) added, plus 20 %.
SMC_K_DISTURBANCE = (5.5, 5.5, 5.5, 0.22)
SMC_K_DOMINANT = (16.0, 16.0, 20.0, 0.25)
# Boundary layer of smc_bl (m/s, rad/s): twice the discrete switching band K dt / m of
# smc_robust (4.7e-3 m/s on x, y, z; 1.3e-2 rad/s on alpha), or it would not smooth anything.
SMC_BOUNDARY = (1e-2, 1e-2, 1e-2, 2.5e-2)


@dataclass(frozen=True)
class Variant:
    """A row of the table: a controller id and its gains (``name`` may differ from it)."""

    name: str
    controller: str
    gains: Gains


def default_variants() -> list[Variant]:
    """The controllers and gain sets the reproduction compares, in table order."""
    smc = SMCGains()
    v = [Variant("pid", "pid", CONTROLLERS["pid"].gains_type()),
         Variant("smc", "smc", dataclasses.replace(smc, k=SMC_K_DISTURBANCE)),
         Variant("smc_robust", "smc", dataclasses.replace(smc, k=SMC_K_DOMINANT)),
         Variant("smc_bl", "smc", dataclasses.replace(smc, k=SMC_K_DOMINANT,
                                                     boundary=SMC_BOUNDARY)),
         Variant("aftsmco", "aftsmco", CONTROLLERS["aftsmco"].gains_type())]
    v += [Variant(n, n, CONTROLLERS[n].gains_type()) for n in ("tsm", "tsmo", "ctc")]
    return v


MAIN = ("pid", "smc", "aftsmco")
"""The paper's three controllers (the figures show these)."""


def run_variant(variant: Variant, experiment: str, plant: PlantConfig,
                disturbance: DisturbanceConfig, mechanism: MechanismParams | None = None,
                sim: SimConfig | None = None, duration: float | None = None) -> RunResult:
    """One closed-loop run of a variant on a named experiment."""
    mech = mechanism or MechanismParams()
    ctrl = make_controller(variant.controller, mech, variant.gains)
    s = Simulator(mech, ctrl, make_trajectory(experiment, mech), plant, disturbance,
                  sim or SimConfig())
    return s.run(duration)


def _row(experiment: str, name: str, m: Metrics) -> dict[str, Any]:
    return {"experiment": experiment, "controller": name, **m.as_dict()}


def write_table(rows: Sequence[dict[str, Any]], path_csv: Path, path_md: Path | None = None,
                columns: Sequence[str] = TABLE_COLUMNS) -> None:
    """Write rows as CSV (full precision) and, optionally, a markdown table (rounded)."""
    with open(path_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_fmt(r[c], 9) for c in columns])
    if path_md is not None:
        lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        lines += ["| " + " | ".join(_fmt(r[c], 4) for c in columns) + " |" for r in rows]
        notes = [f"- {r['experiment']} {r['controller']}"
                 + (f" ({r['case']})" if "case" in r else "") + f": {r['stopped']}"
                 for r in rows if r.get("stopped")]
        if notes:
            lines += ["", "Runs that stopped early (metrics cover the run until the stop):"]
            lines += notes
        path_md.write_text("\n".join(lines) + "\n")


def _fmt(v: Any, digits: int) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def reproduce(out: str | Path, config: Config | None = None, duration_scale: float = 1.0,
              sweeps: bool = True, figures: bool = True,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the paper's experiments and write table4.csv/.md, figures and settings.json.

    Args:
        out: output folder (created).
        config: mechanism, plant (payload), disturbance and timing; default the paper's.
        duration_scale: shorten every run (e.g. 0.2 for a smoke test); 1 = the paper's.
        sweeps: also run payloads 0, 2, 3 kg and small measurement noise (sweep.csv).
        figures: write the PNG figures.
    Returns:
        A summary dict: the rows and the claim checks (also in summary.json).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = config or Config()
    say = progress or (lambda msg: None)
    variants = default_variants()
    ideal_plant = dataclasses.replace(cfg.plant, payload=0.0, mass_mismatch=0.0,
                                      noise_pos=(0.0,) * 4, noise_vel=(0.0,) * 4)
    no_dist = DisturbanceConfig()
    rows, ideal_rows, results = [], [], {}
    for exp in ("experiment1", "experiment2"):
        T = make_trajectory(exp).duration * duration_scale
        for v in variants:
            for case, plant, dist, sink in (("paper", cfg.plant, cfg.disturbance, rows),
                                            ("ideal", ideal_plant, no_dist, ideal_rows)):
                say(f"{exp} {case} {v.name}")
                r = run_variant(v, exp, plant, dist, cfg.mechanism, cfg.sim, T)
                results[(exp, case, v.name)] = r
                row = _row(exp, v.name, result_metrics(r))
                row["stopped"] = r.stops[0].message if r.stops[0] else ""
                sink.append(row)
    write_table(rows, out / "table4.csv", out / "table4.md")
    write_table(ideal_rows, out / "table4_ideal.csv", out / "table4_ideal.md")
    sweep_rows: list[dict[str, Any]] = []
    if sweeps:
        cases: list[tuple[str, PlantConfig]] = [
            (f"payload_{p:g}kg", dataclasses.replace(cfg.plant, payload=p))
            for p in (0.0, 2.0, 3.0)]
        cases.append(("noise", dataclasses.replace(cfg.plant, noise_pos=(1e-5, 1e-5, 1e-5, 1e-4),
                                                   noise_vel=(1e-3, 1e-3, 1e-3, 1e-2))))
        for exp in ("experiment1", "experiment2"):
            T = make_trajectory(exp).duration * duration_scale
            for case, plant in cases:
                for v in variants:
                    say(f"sweep {exp} {case} {v.name}")
                    r = run_variant(v, exp, plant, cfg.disturbance, cfg.mechanism, cfg.sim, T)
                    sweep_rows.append({"case": case, **_row(exp, v.name, result_metrics(r)),
                                       "stopped": r.stops[0].message if r.stops[0] else ""})
        write_table(sweep_rows, out / "sweep.csv", out / "sweep.md",
                    ("case",) + TABLE_COLUMNS + ("stopped",))
    if figures:
        from ._figures import write_figures
        write_figures(out, results, MAIN + ("smc_robust",))
    summary = {"claims": check_claims(rows), "rows": rows, "ideal_rows": ideal_rows,
               "sweep_rows": sweep_rows, "sweep_claims": sweep_claims(sweep_rows)}
    settings = {"config": cfg.to_dict(), "duration_scale": duration_scale,
                "variants": [{"name": v.name, "controller": v.controller,
                              "gains": v.gains.to_dict()} for v in variants],
                "ideal_case": {"plant": ideal_plant.to_dict(), "disturbance": no_dist.to_dict()},
                "sweeps": sweeps}
    (out / "settings.json").write_text(json.dumps(settings, indent=2))
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def _by(rows: Sequence[dict[str, Any]], exp: str) -> dict[str, dict[str, Any]]:
    return {r["controller"]: r for r in rows if r["experiment"] == exp}


def _rank_key(col: str):  # type: ignore[no-untyped-def]
    """Sort key: a run that stopped early ranks after every complete one, then by ``col``."""
    def key(r: dict[str, Any]) -> tuple[bool, float]:
        v = r[col]
        return bool(r.get("stopped")), (math.inf if math.isnan(v) else v)
    return key


def _best(by: dict[str, dict[str, Any]], names: Sequence[str], col: str) -> str | None:
    """The best of ``names`` on ``col``, or None when no run lasted long enough to tell."""
    if all(math.isnan(by[k][col]) and not by[k].get("stopped") for k in names):
        return None
    return min(names, key=lambda k: _rank_key(col)(by[k]))


def check_claims(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The paper's claims, checked on the table rows (True / False, with the numbers)."""
    res: dict[str, Any] = {}
    for exp in ("experiment1", "experiment2"):
        by = _by(rows, exp)
        if not all(k in by for k in MAIN):
            continue
        for col in ("cost", "cost_after_1s"):
            best = _best(by, MAIN, col)
            if best is None:
                continue
            res[f"{exp}: aftsmco lowest {col} among pid, smc, aftsmco"] = best == "aftsmco"
            res[f"{exp}: lowest {col} of all variants"] = _best(by, list(by), col)
        res[f"{exp}: aftsmco chattering / smc_robust chattering"] = (
            by["aftsmco"]["chattering_N"] / max(by.get("smc_robust", by["smc"])["chattering_N"],
                                                1e-12))
    by1 = _by(rows, "experiment1")
    if "aftsmco" in by1 and not math.isnan(by1["aftsmco"]["max_pos_error_after_1s_mm"]):
        res["experiment1: aftsmco max position error after 1 s <= 0.3 mm"] = (
            by1["aftsmco"]["max_pos_error_after_1s_mm"] <= 0.3)
    return res


def sweep_claims(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per sweep case and experiment: the best of pid, smc, aftsmco (stopped runs rank last)."""
    out: dict[str, Any] = {}
    for case in sorted({r["case"] for r in rows}):
        for exp in ("experiment1", "experiment2"):
            by = {r["controller"]: r for r in rows if r["case"] == case and r["experiment"] == exp}
            if not all(k in by for k in MAIN):
                continue
            for col, label in (("cost_after_1s", "cost after 1 s"), ("cost", "whole-run cost")):
                best = _best(by, MAIN, col)
                if best is not None:
                    out[f"{case} {exp}: best of pid/smc/aftsmco ({label})"] = best
    return out
