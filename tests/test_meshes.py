"""The committed meshes load, are closed, stay small, and match what the script generates."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MESH_DIR = ROOT / "meshes"
NAMES = ["base_frame", "rail", "slider", "ujoint", "arm", "lateral_bar", "rjoint", "platform"]


def _load(path: Path) -> trimesh.Trimesh:
    mesh = trimesh.load(path, force="mesh")
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


@pytest.mark.parametrize("name", NAMES)
def test_mesh_loads_closed(name: str) -> None:
    mesh = _load(MESH_DIR / f"{name}.stl")
    assert len(mesh.faces) > 0
    assert mesh.is_watertight, name
    assert mesh.volume > 0, name


def test_meshes_small() -> None:
    total = sum(p.stat().st_size for p in MESH_DIR.glob("*.stl"))
    assert total < 1_000_000


def test_local_frames() -> None:
    # Spot checks of the frames documented in meshes/README.md.
    arm = _load(MESH_DIR / "arm.stl")
    assert arm.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert arm.bounds[1, 2] == pytest.approx(1.0, abs=1e-9)
    rail = _load(MESH_DIR / "rail.stl")
    assert rail.bounds[0, 0] < 0.05 - 0.04 and rail.bounds[1, 0] > 0.80 + 0.04  # slider fits
    bar = _load(MESH_DIR / "lateral_bar.stl")
    assert bar.bounds[0, 0] < -0.06 < 0.06 < bar.bounds[1, 0]


def test_regenerable(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "make_meshes.py"), "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    for name in NAMES:
        fresh, committed = _load(tmp_path / f"{name}.stl"), _load(MESH_DIR / f"{name}.stl")
        assert len(fresh.vertices) == len(committed.vertices), name
        assert len(fresh.faces) == len(committed.faces), name
