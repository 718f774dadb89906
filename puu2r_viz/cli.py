"""Command line: ``python -m puu2r_viz {reproduce, run, app}``.

Errors in the input (config, flags, an unreachable trajectory) print one line to stderr
and exit with status 2; nothing is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from .config import EXPERIMENTS, Config, ConfigError, load_config
from .control import CONTROLLERS, make_controller
from .model import WorkspaceError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # exit 2 with one line, no usage dump
        self.exit(2, f"{self.prog}: error: {message}\n")


def _progress(enabled: bool):
    start = time.perf_counter()

    def show(msg: str) -> None:
        if enabled:
            print(f"[{time.perf_counter() - start:6.1f} s] {msg}", file=sys.stderr, flush=True)
    return show


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments import reproduce

    cfg = load_config(args.config) if args.config else Config()
    summary = reproduce(args.out, cfg, duration_scale=args.duration_scale,
                        sweeps=not args.no_sweeps, figures=not args.no_figures,
                        progress=_progress(not args.quiet))
    print(Path(args.out, "table4.md").read_text())
    for claim, value in summary["claims"].items():
        print(f"- {claim}: {value}")
    print(f"wrote {args.out}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .experiments import result_metrics, write_figures
    from .sim import Simulator

    cfg = load_config(args.config) if args.config else Config()
    if args.experiment:
        cfg = dataclasses.replace(cfg, experiment=args.experiment)
    if args.controller:
        cfg = dataclasses.replace(cfg, controller=args.controller)
    if args.duration is not None:
        cfg = dataclasses.replace(cfg, duration=args.duration)
    traj = cfg.trajectory()
    duration = cfg.duration if cfg.duration is not None else traj.duration
    if duration == float("inf"):
        raise ConfigError(f"[run] duration: the {cfg.experiment} reference is endless; "
                          "give --duration or [run] duration")
    ctrl = make_controller(cfg.controller, cfg.mechanism, cfg.gains_for(cfg.controller))
    sim = Simulator(cfg.mechanism, ctrl, traj, cfg.plant, cfg.disturbance, cfg.sim)
    show = _progress(not args.quiet)
    last = [0.0]

    def progress(t: float, T: float) -> None:
        if t - last[0] >= 1.0 or t >= T - 1e-9:
            last[0] = t
            show(f"{cfg.controller} on {cfg.experiment}: t = {t:.1f} / {T:.1f} s")

    res = sim.run(duration, progress)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res.save_csv(str(out / "history.csv"))
    m = result_metrics(res)
    stop = res.stops[0]
    report = {"metrics": m.as_dict(), "stopped": None if stop is None else dataclasses.asdict(stop)}
    (out / "metrics.json").write_text(json.dumps(report, indent=2))
    (out / "settings.json").write_text(json.dumps({"config": cfg.to_dict(),
                                                   "run": res.settings}, indent=2))
    (out / "config.toml").write_text(cfg.to_toml())
    if not args.no_figures:
        write_figures(out, {(cfg.experiment, "paper", cfg.controller): res}, [cfg.controller])
    print(json.dumps(m.as_dict(), indent=2))
    if stop is not None:
        print(f"run stopped: {stop.message}", file=sys.stderr)
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m puu2r_viz", description=(
        "2-(PUU)2R mechanism: reproduce the paper's experiments, run one simulation, "
        "or start the browser app."))
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("reproduce", help="Experiments 1 and 2 for every controller: "
                       "table4.csv/.md, figures, settings.json, sweeps")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--config", help="TOML file ([mechanism], [plant], [disturbance], [run])")
    r.add_argument("--duration-scale", type=float, default=1.0,
                   help="shorten every run by this factor (smoke tests); default 1")
    r.add_argument("--no-sweeps", action="store_true", help="skip payload / noise sweeps")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="no progress lines")
    r.set_defaults(func=_cmd_reproduce)
    s = sub.add_parser("run", help="one closed-loop run: history.csv, metrics.json, figures")
    s.add_argument("--experiment", choices=EXPERIMENTS)
    s.add_argument("--controller", choices=sorted(CONTROLLERS))
    s.add_argument("--config", help="TOML file (see README)")
    s.add_argument("--duration", type=float, help="seconds (default: the experiment's)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--no-figures", action="store_true")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_run)
    a = sub.add_parser("app", help="start the browser app (same flags as app.py)",
                       add_help=False)
    a.set_defaults(func=None)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "app":
        from .app import main as app_main
        return int(app_main(argv[1:]) or 0)
    args = build_parser().parse_args(argv)
    if getattr(args, "duration_scale", 1.0) is not None and not (
            0 < getattr(args, "duration_scale", 1.0) <= 1.0):
        print("error: --duration-scale must be in (0, 1]", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except (ConfigError, WorkspaceError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
