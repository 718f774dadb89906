#!/usr/bin/env python3
"""Generate the visual meshes of the 2-(PUU)2R mechanism into meshes/ (binary STL).

Usage: python scripts/make_meshes.py [--out DIR]

Dimensions follow the default parameters of MECHANISM.md (W, e, r, s, stroke). The meshes
carry no colour: the scene colours them. Every mesh is a union of watertight primitives,
each placed in the local frame that meshes/README.md describes, so the scene only has to
set one pose per part.

Heights: the joint centres A_i, B_i, R_j and p are points on vertical or horizontal axes;
the visual stack puts the rails and the frame plate above the lower U joints (z > 0 in
the slider frame) and the lateral bars, R joints and the moving plate below the upper U
joints, so that the arms, which run from A_i (above) to B_i (below), meet only the joint
crosses.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

# MECHANISM.md defaults (m).
W = 0.25
E = 0.08
R_OFF, S_OFF = 0.06, 0.05
Q_MIN, Q_MAX = 0.05, 0.80  # positive-stroke rails; the others are placed rotated by pi

SECTIONS = 24  # cylinder facets: smooth enough, small files

# Shared sizes (m).
RAIL_Z = (0.025, 0.055)  # rail body height span in the slider/rail frame
SLIDER_SIZE = (0.08, 0.06, 0.040)  # x (along rail), y, z
SLIDER_Z0 = 0.012  # slider underside above the lower U joint centre
UJ_RADIUS, UJ_LENGTH = 0.0065, 0.040
ARM_RADIUS = 0.008
BAR_Z = (-0.018, -0.006)  # lateral bar below the upper U joints
PLATFORM_Z = (-0.036, -0.024)  # moving plate below the bars
TOOL_LENGTH = 0.07


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = trimesh.transformations.translation_matrix((lo + hi) / 2)
    return trimesh.creation.box(extents=hi - lo, transform=centre)


def _cyl(p0, p1, radius: float) -> trimesh.Trimesh:
    segment = np.array([p0, p1], float)
    return trimesh.creation.cylinder(radius=radius, segment=segment, sections=SECTIONS)


def _join(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    # Primitives overlap but never share a vertex, so each stays a closed shell after the
    # vertex merge that STL loading does.
    return trimesh.util.concatenate(parts)


def base_frame() -> trimesh.Trimesh:
    """One member of the fixed frame: a unit beam, X from 0 to 1, Y and Z in [-0.5, 0.5]
    (the scene scales and places one per member of the layout's frame)."""
    return _box((0.0, -0.5, -0.5), (1.0, 0.5, 0.5))


def rail() -> trimesh.Trimesh:
    """Rail in its own frame: +X along the rail, origin at the zero point c_i, q in [0.05, 0.80]."""
    z0, z1 = RAIL_Z
    x0, x1 = 0.0, Q_MAX + SLIDER_SIZE[0] / 2 + 0.01
    stop = 0.012
    return _join([
        _box((x0, -0.015, z0), (x1, 0.015, z1)),
        _box((x0 - stop, -0.028, z0 - 0.012), (x0, 0.028, z1)),
        _box((x1, -0.028, z0 - 0.012), (x1 + stop, 0.028, z1)),
    ])


def slider() -> trimesh.Trimesh:
    """Slider block: origin at the lower U joint centre A_i, +X along the rail."""
    lx, ly, lz = SLIDER_SIZE
    return _join([
        _box((-lx / 2, -ly / 2, SLIDER_Z0), (lx / 2, ly / 2, SLIDER_Z0 + lz)),
        _cyl((0, 0, 0.004), (0, 0, SLIDER_Z0 + 0.002), 0.008),  # post down to the cross
    ])


def ujoint() -> trimesh.Trimesh:
    """U-joint cross: local X = first axis a_i, local Y = second axis b_i, origin at the centre."""
    h = UJ_LENGTH / 2
    return _join([
        _cyl((-h, 0, 0), (h, 0, 0), UJ_RADIUS),
        _cyl((0, -h, 0), (0, h, 0), UJ_RADIUS),
    ])


def arm() -> trimesh.Trimesh:
    """Arm of UNIT length along local +Z from 0 to 1; the scene scales Z by L (radius kept)."""
    return _cyl((0, 0, 0), (0, 0, 1), ARM_RADIUS)


def lateral_bar() -> trimesh.Trimesh:
    """Lateral bar 1 in its frame: origin at R1, upper U joints at (-r, +s, 0), (+r, +s, 0).

    Bar 2 is the same mesh rotated by pi about Z at R2 (B3, B4 at (+r, -s, 0), (-r, -s, 0)).
    """
    z0, z1 = BAR_Z
    w = 0.018
    parts = [
        # cross member between the two U joints
        _box((-R_OFF - w / 2, S_OFF - w / 2, z0), (R_OFF + w / 2, S_OFF + w / 2, z1)),
        _box((-w / 2, -w / 2, z0), (w / 2, S_OFF, z1)),  # stem to the R joint
    ]
    for x in (-R_OFF, R_OFF):  # posts up to the U-joint crosses
        parts.append(_cyl((x, S_OFF, z1 - 0.002), (x, S_OFF, -0.004), 0.006))
    return _join(parts)


def rjoint() -> trimesh.Trimesh:
    """R joint: short vertical cylinder on the R axis, origin at R_j, spanning bar and plate."""
    return _cyl((0, 0, PLATFORM_Z[0]), (0, 0, BAR_Z[1]), 0.012)


def platform() -> trimesh.Trimesh:
    """Moving platform: origin at p, local axes turned by alpha; plate over the R joints at
    (0, +-e, 0), tool pointing down from the centre."""
    z0, z1 = PLATFORM_Z
    half_y = E + 0.025
    tip = z0 - TOOL_LENGTH
    cone = trimesh.creation.cone(radius=0.008, height=0.015, sections=SECTIONS)
    cone.apply_transform(trimesh.transformations.rotation_matrix(np.pi, (1, 0, 0)))
    cone.apply_translation((0, 0, tip + 0.015))
    return _join([
        _box((-0.04, -half_y, z0), (0.04, half_y, z1)),
        _cyl((0, 0, z0 + 0.002), (0, 0, tip + 0.015), 0.006),
        cone,
    ])


BUILDERS = {
    "base_frame": base_frame,
    "rail": rail,
    "slider": slider,
    "ujoint": ujoint,
    "arm": arm,
    "lateral_bar": lateral_bar,
    "rjoint": rjoint,
    "platform": platform,
}


def build_meshes() -> dict[str, trimesh.Trimesh]:
    """All meshes by name, in their local frames."""
    return {name: build() for name, build in BUILDERS.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "meshes")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    total = 0
    for name, mesh in build_meshes().items():
        path = args.out / f"{name}.stl"
        mesh.export(path, file_type="stl")
        total += path.stat().st_size
        print(f"{path}: {len(mesh.vertices)} vertices, {len(mesh.faces)} faces")
    print(f"total {total / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
