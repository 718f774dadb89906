"""The mechanism as an MJCF model (MuJoCo's XML), for MuJoCo's viewer or a batch on MJX.

A tree plus equality constraints that close the four loops, in SI units:

- ``platform``: a free joint (its tilt is left to the constraints, as in the mechanism);
  its two lateral bars ``bar1``, ``bar2`` hang from it by hinges about Z (the R joints).
- ``slider{i}``: a slide joint ``q{i}`` along the rail u_i (its value is q_i, ``ref`` the
  home q_i), driven by the motor ``tau{i}`` (force along +u_i, range +- force_limit).
- ``arm{i}``: on its slider by the lower U joint, hinges ``u{i}a`` (first axis a_i, fixed in
  the slider) then ``u{i}b`` (b_i, fixed in the arm); a slender rod of length L_i (local Z
  along it, inertia m3 L^2 / 12 about the normal axes, ``SPIN_INERTIA`` about its own).
- ``cross{i}``: the upper U joint's cross, on the arm's end by the hinge ``u{i}c`` about
  b_i; two ``connect`` equalities pin it to its bar at B_i and at B_i + a_i * AXIS_SPAN,
  i.e. a hinge about a_i fixed in the bar: that is what stops the bars turning.

Every body frame is the body's pose at home (all joint values 0 but the sliders' q_home),
where the loops close; masses are the parameters' (payload on the platform). Collisions are
off. Bodies the project's model gives no inertia (the crosses, the arms about their axes,
the platform and bars about the axes they never turn about) carry tiny or arbitrary ones,
which do not enter the dynamics of the mechanism's motion (or do, for the tiny ones, by
their size: zero them in ``MjModel`` to compare with the project's dynamics exactly).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ._kinematics import mechanism_points
from ._layouts import BAR_OF_CHAIN
from ._params import MechanismParams

Array = NDArray[np.float64]

SPIN_INERTIA = 1e-9
"""Inertia of each arm about its own axis and of each cross (kg m^2): MuJoCo wants > 0."""
CROSS_MASS = 1e-6
"""Mass of each U-joint cross (kg): MuJoCo wants > 0; the project's model has none."""
AXIS_SPAN = 0.02
"""Distance between the two points that pin a cross's hinge axis to its bar (m)."""
SOLREF = "0.002 1"
SOLIMP = "0.9999 0.9999 0.001"
"""Stiff equality constraints (a time constant of 2 ms, twice the 1 ms step, MuJoCo's
stable minimum; impedance 0.9999): the home holding forces then keep the platform within
about 20 um for 1 s of MuJoCo's own simulation (the defaults let it sag by millimetres)."""


def _f(v: float) -> str:
    return repr(float(v))


def _v(a: Array) -> str:
    return " ".join(_f(x) for x in np.asarray(a, dtype=float).reshape(-1))


def _quat(R: Array) -> Array:
    """Unit quaternion (w, x, y, z) of the rotation matrix R (3, 3) (Shepperd's method)."""
    t = np.trace(R)
    k = int(np.argmax([t, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        q = np.array([1.0 + t, R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    elif k == 1:
        q = np.array([R[2, 1] - R[1, 2], 1.0 + 2 * R[0, 0] - t, R[0, 1] + R[1, 0],
                      R[0, 2] + R[2, 0]])
    elif k == 2:
        q = np.array([R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], 1.0 + 2 * R[1, 1] - t,
                      R[1, 2] + R[2, 1]])
    else:
        q = np.array([R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1],
                      1.0 + 2 * R[2, 2] - t])
    return q / np.linalg.norm(q)


def _rot_z(a: float) -> Array:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _arm_frame(a: Array, n: Array) -> Array:
    """Arm frame at home (columns): X along a's part normal to n, Z along n."""
    x = a - (a @ n) * n
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(n, x), n], axis=1)


def _chain(params: MechanismParams, i: int, pts: object) -> tuple[str, str]:
    """(the slider-arm-cross bodies, the two connect equalities) of chain i (0-based)."""
    ch = params.chains
    k, L = i + 1, float(ch.L[i])
    A, n, a = pts.A[i], pts.n[i], ch.a[i]  # type: ignore[attr-defined]
    b = np.cross(a, n)
    b /= np.linalg.norm(b)
    Ra = _arm_frame(a, n)
    lo, hi = params.stroke_limits()[i]
    m3, ia = params.m_arm, params.m_arm * L * L / 12.0
    ms = params.m_slider
    bodies = f"""
    <body name="slider{k}" pos="{_v(A)}">
      <joint name="q{k}" type="slide" axis="{_v(ch.u[i])}" ref="{_f(pts.q[i])}"
             range="{_f(lo)} {_f(hi)}"/>
      <inertial pos="0 0 0" mass="{_f(ms)}" diaginertia="1e-4 1e-4 1e-4"/>
      <geom type="box" size="0.03 0.03 0.015" rgba="0.3 0.3 0.35 1"/>
      <body name="arm{k}" quat="{_v(_quat(Ra))}">
        <joint name="u{k}a" type="hinge" axis="{_v(Ra.T @ a)}"/>
        <joint name="u{k}b" type="hinge" axis="{_v(Ra.T @ b)}"/>
        <inertial pos="0 0 {_f(L / 2)}" mass="{_f(m3)}"
                  diaginertia="{_f(ia)} {_f(ia)} {_f(SPIN_INERTIA)}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {_f(L)}" size="0.008" rgba="0.8 0.5 0.2 1"/>
        <body name="cross{k}" pos="0 0 {_f(L)}">
          <joint name="u{k}c" type="hinge" axis="{_v(Ra.T @ b)}"/>
          <inertial pos="0 0 0" mass="{_f(CROSS_MASS)}" diaginertia="{_v([SPIN_INERTIA] * 3)}"/>
        </body>
      </body>
    </body>"""
    bar = BAR_OF_CHAIN[i] + 1
    cons = "".join(
        f'\n    <connect name="close{k}{tag}" body1="cross{k}" body2="bar{bar}" '
        f'anchor="{_v(anchor)}" solref="{SOLREF}" solimp="{SOLIMP}"/>'
        for tag, anchor in (("", np.zeros(3)), ("_axis", AXIS_SPAN * (Ra.T @ a))))
    return bodies, cons


def mjcf_xml(params: MechanismParams) -> str:
    """The MJCF document (str) of these parameters and their layout, at the home pose."""
    pts = mechanism_points(params, params.home_pose)
    p, alpha = pts.p, float(pts.alpha)
    Rp = _rot_z(alpha)
    bars = ""
    for j in range(2):
        B = pts.B[[i for i in range(4) if BAR_OF_CHAIN[i] == j]] - pts.R[j]
        bars += f"""
      <body name="bar{j + 1}" pos="{_v(Rp.T @ (pts.R[j] - p))}" quat="{_v(_quat(Rp.T))}">
        <joint name="r{j + 1}" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="{_f(params.m_bar)}" diaginertia="1e-4 1e-4 1e-4"/>
        <geom type="capsule" fromto="{_v(B[0])} {_v(B[1])}" size="0.01" rgba="0.2 0.5 0.8 1"/>
      </body>"""
    chains = [_chain(params, i, pts) for i in range(4)]
    rails = "".join(
        f'\n    <geom name="rail{i + 1}" type="capsule" size="0.006" rgba="0.6 0.6 0.6 1" '
        f'fromto="{_v(params.chains.c[i] + lo * params.chains.u[i])} '
        f'{_v(params.chains.c[i] + hi * params.chains.u[i])}"/>'
        for i, (lo, hi) in enumerate(params.stroke_limits()))
    motors = "".join(
        f'\n    <motor name="tau{i + 1}" joint="q{i + 1}" gear="1" ctrllimited="true" '
        f'ctrlrange="{_f(-params.force_limit)} {_f(params.force_limit)}"/>' for i in range(4))
    m1 = params.m_platform + params.payload
    izz = max(params.izz_platform, 1e-9)
    return f"""<mujoco model="puu2r-{params.chains.name}">
  <!-- written by puu2r_viz export-mjcf: layout {params.chains.name}, W {_f(params.W)},
       L {_f(params.L)}, e {_f(params.e)}, r {_f(params.r)}, s {_f(params.s)} (m) -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 {_f(-params.gravity)}"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>{rails}
    <body name="platform" pos="{_v(p)}" quat="{_v(_quat(Rp))}">
      <freejoint name="platform"/>
      <inertial pos="0 0 0" mass="{_f(m1)}" diaginertia="{_f(izz)} {_f(izz)} {_f(izz)}"/>
      <geom type="cylinder" size="{_f(params.e)} 0.01" rgba="0.9 0.9 0.9 1"/>{bars}
    </body>{"".join(c[0] for c in chains)}
  </worldbody>
  <equality>{"".join(c[1] for c in chains)}
  </equality>
  <actuator>{motors}
  </actuator>
</mujoco>
"""


def save_mjcf(params: MechanismParams, path: str | Path) -> Path:
    """Write ``mjcf_xml(params)`` to path; returns the path."""
    out = Path(path)
    out.write_text(mjcf_xml(params))
    return out


__all__ = ["AXIS_SPAN", "CROSS_MASS", "SPIN_INERTIA", "mjcf_xml", "save_mjcf"]
