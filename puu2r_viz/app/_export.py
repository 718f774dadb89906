"""Snapshot export: a bundle of files from the recorded history, and its zip.

A bundle is a folder ``exports/<stamp>/`` with the history CSV (one per scenario), every
setting as JSON, PNG plots (errors, forces, XY path), the PNG of the 3-D view (when a
browser gave one) and a self-contained HTML replay of the 3-D motion (viser's scene
serializer). Files are written under a temporary (hidden, unique) name and renamed when
complete, so a folder or zip that exists under its final name is whole; a failure (full
disk, unwritable folder) removes the temporary files. Names from users are sanitised
(``safe_name``) and every path is checked to stay inside the export folder. Nothing here
touches the running simulation: it works on copies (``RunResult``) and may run in any
thread.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
import tempfile
import threading
import time
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..colors import DESIRED, FORCE_COLORS, TRACE, controller_color, hex_color
from ..model import MechanismParams, mechanism_points
from ..sim import RunResult

AXES = ("x", "y", "z", "alpha")


@dataclass(frozen=True)
class Bundle:
    """A written export: its folder, its zip and the file names inside."""

    folder: Path
    zip_path: Path
    files: tuple[str, ...]


_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_NAME_LOCK = threading.Lock()
_RESERVED: set[Path] = set()
_UMASK = os.umask(0)
os.umask(_UMASK)


def safe_name(text: str, fallback: str = "run", max_len: int = 64) -> str:
    """A file name made from user text: only letters, digits, '.', '-', '_' (runs of anything
    else become one '-'), no leading dots or dashes (no hidden files, no '..', no options),
    at most ``max_len`` characters; ``fallback`` if nothing is left."""
    name = _UNSAFE.sub("-", str(text)).strip(".-_")[:max_len].strip(".-_")
    return name or fallback


def _inside(folder: Path, path: Path) -> Path:
    """``path`` if it resolves to a direct child of ``folder``; ValueError otherwise."""
    if path.resolve().parent != folder.resolve():
        raise ValueError(f"refusing to write {path}: outside {folder}")
    return path


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    return str(o)


def _figure(width: float = 8.0, height: float = 6.0):  # type: ignore[no-untyped-def]
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout="constrained")


def _png(fig) -> bytes:  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    buf = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buf)
    return buf.getvalue()


def plot_errors(results: Sequence[RunResult], names: Sequence[str]) -> bytes:
    """PNG: tracking error per axis (mm, mrad) over time, one line per scenario."""
    fig = _figure(8, 7)
    axs = fig.subplots(4, 1, sharex=True)
    for res, name in zip(results, names, strict=True):
        e = res["error"][:, 0] * 1e3
        for k, ax in enumerate(axs):
            ax.plot(res.t, e[:, k], lw=0.9, label=name)
    for k, ax in enumerate(axs):
        ax.set_ylabel(f"e_{AXES[k]} ({'mrad' if k == 3 else 'mm'})")
        ax.grid(alpha=0.3)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle("Tracking error")
    return _png(fig)


def plot_forces(results: Sequence[RunResult], names: Sequence[str]) -> bytes:
    """PNG: actuator forces tau_1..4 (N) over time, one panel per scenario."""
    fig = _figure(8, 2.4 * len(results) + 0.6)
    axs = np.atleast_1d(fig.subplots(len(results), 1, sharex=True, squeeze=False)[:, 0])
    for ax, res, name in zip(axs, results, names, strict=True):
        tau = res["tau"][:, 0]
        for i in range(4):
            ax.plot(res.t, tau[:, i], lw=0.8, color=hex_color(FORCE_COLORS[i]),
                    label=f"tau_{i + 1}")
        ax.set_ylabel("force (N)")
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    axs[0].legend(loc="upper right", fontsize=8, ncol=4)
    axs[-1].set_xlabel("t (s)")
    return _png(fig)


def plot_xy(results: Sequence[RunResult], names: Sequence[str]) -> bytes:
    """PNG: the tool point's XY path (mm), desired against actual."""
    fig = _figure(6, 6)
    ax = fig.subplots()
    ref = results[0]["ref"][:, 0] * 1e3
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.2, label="desired")
    for res, name in zip(results, names, strict=True):
        X = res["X"][:, 0] * 1e3
        ax.plot(X[:, 0], X[:, 1], lw=0.9, label=name)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("XY path of the tool point")
    return _png(fig)


def encode_png(image: NDArray[Any]) -> bytes:
    """PNG bytes of an (H, W, 3|4) uint8 (or 0-1 float) image."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.asarray(image), format="png")
    return buf.getvalue()


"""Ghost colour per controller (RGB), the same in the live view and the replay."""


def replay_html(params: MechanismParams, results: Sequence[RunResult], names: Sequence[str],
                fps: float = 30.0) -> str:
    """A self-contained HTML page replaying the recorded 3-D motion (viser's serializer).

    The first scenario is drawn as the mechanism, the others as coloured ghosts, the
    desired pose as a blue ghost, with the desired and actual tool paths. Built on a
    private, client-less viser server so the live scene is untouched.
    """
    import rich
    import viser

    from ._scene import MechanismView, configure_scene

    console = rich.get_console()
    quiet = console.quiet
    console.quiet = True  # the private server's banner and URL would only confuse
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        configure_scene(server)
        main = MechanismView(server.scene, params, prefix="/mechanism")
        desired = MechanismView(server.scene, params, prefix="/desired", color=DESIRED,
                                opacity=0.25, static_parts=False)
        ghosts = [MechanismView(server.scene, params, prefix=f"/compare/{n}",
                                color=controller_color(n), opacity=0.45,
                                static_parts=False) for n in names[1:]]
        t = results[0].t
        if len(t) < 2:
            raise ValueError("nothing recorded yet")
        main.set_path(results[0]["ref"][:, 0, :3][::10])
        main.trace.visible = False
        server.scene.add_line_segments(
            "/actual_path", points=_segments(results[0]["X"][:, 0, :3][::10]),
            colors=TRACE, thickness=0.003)
        dt = float(np.median(np.diff(t)))
        stride = max(1, int(round(1.0 / (fps * dt))))
        ser = server.get_scene_serializer()
        for k in range(0, len(t), stride):
            with server.atomic():
                for view, res in zip([main, *ghosts], results, strict=True):
                    _draw(view, params, res["X"][min(k, len(res.t) - 1), 0])
                _draw(desired, params, results[0]["ref"][k, 0])
                main.set_saturation(results[0]["saturated"][k, 0])
            ser.insert_sleep(stride * dt)
        return ser.as_html()
    finally:
        server.stop()
        console.quiet = quiet


def _segments(points: NDArray[np.float64]) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        p = np.concatenate([p, p]) if len(p) else np.zeros((2, 3))
    return np.stack([p[:-1], p[1:]], axis=1)


def _draw(view: Any, params: MechanismParams, X: NDArray[np.float64]) -> None:
    try:
        view.update(mechanism_points(params, X))
    except Exception:  # noqa: BLE001  an unreachable recorded pose (a stop) keeps the last one
        pass


def write_bundle(out_dir: str | Path, results: Sequence[RunResult], names: Sequence[str],
                 settings: dict[str, Any], params: MechanismParams, *,
                 view_png: bytes | None = None, replay: str | None = None,
                 make_replay: bool = True, stamp: str | None = None) -> Bundle:
    """Write one export bundle and its zip into ``out_dir``.

    Args:
        results: per scenario, the recorded history (primary first); names: their ids.
        settings: every setting, written as settings.json.
        view_png: the 3-D view as PNG (from ``client.get_render``), if any.
        replay: the replay HTML if already made; else made here when ``make_replay``.
        stamp: the bundle's name (default: the local date and time).
    Returns:
        the folder, the zip and the file names.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = safe_name(stamp or time.strftime("run-%Y%m%d-%H%M%S"))
    names = [safe_name(n, "scenario") for n in names]
    with _NAME_LOCK:  # reserve a free final name (concurrent exports in this process)
        final, zpath = out / stamp, out / f"{stamp}.zip"
        n = 1
        while final.exists() or zpath.exists() or final in _RESERVED:
            final, zpath = out / f"{stamp}-{n}", out / f"{stamp}-{n}.zip"
            n += 1
        _inside(out, final)
        _inside(out, zpath)
        _RESERVED.add(final)
    tmp: Path | None = None
    ztmp: Path | None = None
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=out))
        os.chmod(tmp, 0o777 & ~_UMASK)  # mkdtemp makes 0700; give the usual permissions
        files = []
        for res, name in zip(results, names, strict=True):
            fname = "history.csv" if len(results) == 1 else f"history_{name}.csv"
            res.save_csv(str(_inside(tmp, tmp / fname)))
            files.append(fname)
        meta = dict(settings)
        meta["export"] = {"time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "scenarios": list(names),
                          "recorded": [[float(r.t[0]), float(r.t[-1])] if len(r.t) else None
                                       for r in results],
                          "stops": [[None if s is None else vars(s) for s in r.stops]
                                    for r in results]}
        (tmp / "settings.json").write_text(json.dumps(meta, indent=2, default=_json_default))
        files.append("settings.json")
        for fname, fn in (("errors.png", plot_errors), ("forces.png", plot_forces),
                          ("xy_path.png", plot_xy)):
            (tmp / fname).write_bytes(fn(results, names))
            files.append(fname)
        if view_png is not None:
            (tmp / "view.png").write_bytes(view_png)
            files.append("view.png")
        if replay is None and make_replay:
            replay = replay_html(params, results, names)
        if replay is not None:
            (tmp / "replay.html").write_text(replay)
            files.append("replay.html")
        fd, zname = tempfile.mkstemp(prefix=f".{zpath.name}.", suffix=".tmp", dir=out)
        os.close(fd)
        ztmp = Path(zname)
        os.chmod(ztmp, 0o666 & ~_UMASK)
        with zipfile.ZipFile(ztmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for fname in files:
                zf.write(tmp / fname, f"{final.name}/{fname}")
        os.replace(ztmp, zpath)  # the zip first: a folder under its final name means both
        ztmp = None
        try:
            os.rename(tmp, final)
        except BaseException:
            zpath.unlink(missing_ok=True)
            raise
        tmp = None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if ztmp is not None:
            ztmp.unlink(missing_ok=True)
        with _NAME_LOCK:
            _RESERVED.discard(final)
    return Bundle(final, zpath, tuple(files))
