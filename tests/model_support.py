"""Independent derivations the model tests compare against (written from MECHANISM.md).

Nothing here calls the package's kinematics or dynamics: these are the second routes. They
read a layout's data (rails, attachments, arm lengths, modes: ``params.chains``) only.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from puu2r_viz.model import LAYOUTS, MechanismParams

BAR = [0, 0, 1, 1]
LAYOUT_PARAMS = {name: dataclasses.replace(MechanismParams(), layout=name) for name in LAYOUTS}
"""The default dimensions in every named layout."""


def offsets(p: MechanismParams) -> np.ndarray:
    return np.array(p.chains.attachment)


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def expm_so3(w: np.ndarray) -> np.ndarray:
    th = np.linalg.norm(w)
    if th < 1e-15:
        return np.eye(3)
    k = skew(w / th)
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k


def general_points(p: MechanismParams, pos: np.ndarray, Rm: np.ndarray):
    """R joints, B, A, q of a platform at position pos with rotation Rm (may tilt)."""
    R = np.array([pos + Rm @ [0, p.e, 0], pos - Rm @ [0, p.e, 0]])
    B = R[BAR] + offsets(p)
    ch = p.chains
    C, U = np.array(ch.rail_zero), np.array(ch.rail_direction)
    q = np.empty(4)
    for i in range(4):
        d = B[i] - C[i]
        du = d @ U[i]
        q[i] = du + ch.sigma[i] * np.sqrt(du**2 - d @ d + ch.arm_length[i] ** 2)
    A = C + q[:, None] * U
    return R, B, A, q


def points(p: MechanismParams, X: np.ndarray):
    return general_points(p, np.asarray(X[:3], float), rot_z(X[3]))


def kinetic_energy_points(p: MechanismParams, X, Xd, h: float = 1e-6) -> float:
    """KE from point velocities (central differences of positions along Xd).

    Arms by the rod formula m/6 (|Adot|^2 + Adot.Bdot + |Bdot|^2), the slider moves with A.
    """
    Rp, Bp, Ap, qp = points(p, X + h * Xd)
    Rm, Bm, Am, qm = points(p, X - h * Xd)
    Rd, Bd, Ad = (Rp - Rm) / (2 * h), (Bp - Bm) / (2 * h), (Ap - Am) / (2 * h)
    m1 = p.m_platform + p.payload
    T = 0.5 * m1 * Xd[:3] @ Xd[:3] + 0.5 * p.izz_platform * Xd[3] ** 2
    T += 0.5 * p.m_bar * np.sum(Rd**2)
    T += 0.5 * p.m_slider * np.sum(Ad**2)
    T += p.m_arm / 6 * np.sum(np.sum(Ad**2, 1) + np.sum(Ad * Bd, 1) + np.sum(Bd**2, 1))
    return float(T)


def potential_energy_points(p: MechanismParams, X) -> float:
    """Gravity potential from body heights (sliders at A, arm COM at mid-length)."""
    R, B, A, q = points(p, X)
    m1 = p.m_platform + p.payload
    z = (m1 * X[2] + p.m_bar * R[:, 2].sum() + p.m_arm * 0.5 * (A[:, 2] + B[:, 2]).sum()
         + p.m_slider * A[:, 2].sum())
    return float(p.gravity * z)


def circle(t, w: float, R=0.05, h=0.01, A=0.2, z0=-0.30):
    """The experiments' reference X(t), Xdot(t), Xddot(t), each (len(t), 4)."""
    t = np.atleast_1d(np.asarray(t, float))
    s, c = np.sin(w * t), np.cos(w * t)
    X = np.stack([R * s, R * c, z0 + h * s, A * s], -1)
    Xd = np.stack([R * w * c, -R * w * s, h * w * c, A * w * c], -1)
    Xdd = np.stack([-R * w * w * s, -R * w * w * c, -h * w * w * s, -A * w * w * s], -1)
    return X, Xd, Xdd


def box_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random poses in MECHANISM.md's reachable box, (n, 4)."""
    lo = np.array([-0.12, -0.12, -0.35, -0.5])
    hi = np.array([0.12, 0.12, -0.25, 0.5])
    return lo + (hi - lo) * rng.random((n, 4))
