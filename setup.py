"""Build hook: the wheel carries the top-level meshes/ as ``puu2r_viz/meshes/``.

Everything else is declared in pyproject.toml. meshes/ stays at the top of the repository
(the project's layout); setuptools can only ship files that live inside a package, so
``build_py`` copies the STL files into the built package. An editable install or a plain
clone reads them from meshes/ directly (``puu2r_viz.app._scene.mesh_dir``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

MESHES = Path(__file__).resolve().parent / "meshes"


class BuildPyWithMeshes(build_py):
    """``build_py`` that also copies meshes/*.stl and its README into the package."""

    def run(self) -> None:
        super().run()
        stls = sorted(MESHES.glob("*.stl"))
        if not stls:
            raise SystemExit(f"no meshes in {MESHES}: run `python scripts/make_meshes.py`")
        target = Path(self.build_lib) / "puu2r_viz" / "meshes"
        target.mkdir(parents=True, exist_ok=True)
        for f in [*stls, MESHES / "README.md"]:
            shutil.copy2(f, target / f.name)


setup(cmdclass={"build_py": BuildPyWithMeshes})
