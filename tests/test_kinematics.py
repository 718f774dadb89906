"""Kinematics against independent routes: closure, finite differences, joint screws."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from model_support import LAYOUT_PARAMS, box_poses, circle, expm_so3, general_points, points

import puu2r_viz as pv

P = pv.MechanismParams()
RNG = np.random.default_rng(7)
POSES = box_poses(RNG, 40)
EVERY = pytest.mark.parametrize("p", list(LAYOUT_PARAMS.values()), ids=list(LAYOUT_PARAMS))
"""Run a test on every named layout (the default dimensions; the box is reachable in each)."""


def fd(f, x, h=1e-6):
    """Central differences of f (array -> array) at x, stacked on the last axis."""
    cols = []
    for k in range(len(x)):
        dx = np.zeros(len(x))
        dx[k] = h
        cols.append((f(x + dx) - f(x - dx)) / (2 * h))
    return np.stack(cols, -1)


def test_home_check_values():
    q = pv.inverse_kinematics(P, P.home_pose)
    np.testing.assert_allclose(q, [-0.4416, 0.4820, 0.4416, -0.4820], atol=5e-5)
    m = pv.workspace_margins(P, P.home_pose)
    assert m.condition == pytest.approx(1.3, abs=0.05)
    assert m.constraint == pytest.approx(0.32, abs=0.01)


@EVERY
def test_closure_and_independent_ik(p):
    q = pv.inverse_kinematics(p, POSES)
    pts = pv.mechanism_points(p, POSES)
    np.testing.assert_allclose(np.linalg.norm(pts.B - pts.A, axis=-1), p.L, atol=1e-12)
    for X, qi in zip(POSES, q, strict=True):
        np.testing.assert_allclose(qi, points(p, X)[3], atol=1e-12)
    # the working mode's sliders sit on the outer side of each bar point
    np.testing.assert_allclose(np.linalg.norm(pts.n, axis=-1), 1.0, atol=1e-12)


@EVERY
@settings(max_examples=200, deadline=None)
@given(st.floats(-0.12, 0.12), st.floats(-0.12, 0.12), st.floats(-0.35, -0.25),
       st.floats(-0.5, 0.5))
def test_fk_inverts_ik(p, x, y, z, a):
    X = np.array([x, y, z, a])
    Xf = pv.forward_kinematics(p, pv.inverse_kinematics(p, X))
    np.testing.assert_allclose(Xf, X, atol=1e-10)


@EVERY
def test_fk_batch_and_guess(p):
    q = pv.inverse_kinematics(p, POSES)
    np.testing.assert_allclose(pv.forward_kinematics(p, q), POSES, atol=1e-10)
    np.testing.assert_allclose(pv.forward_kinematics(p, q[3], guess=POSES[3] + 0.01), POSES[3],
                               atol=1e-10)


def test_fk_no_solution_raises():
    with pytest.raises(pv.ForwardKinematicsError, match="no pose"):
        pv.forward_kinematics(P, np.array([-0.06, 0.06, 0.06, -0.06]))


@EVERY
def test_jacobian_and_hessian_against_finite_differences(p):
    for X in POSES[:15]:
        J = pv.jacobian(p, X)
        np.testing.assert_allclose(J, fd(lambda x: points(p, x)[3], X), atol=1e-7)
        H = pv.hessian(p, X)
        np.testing.assert_allclose(H, fd(lambda x: pv.jacobian(p, x), X, 1e-5), atol=1e-6)
        np.testing.assert_allclose(H, np.swapaxes(H, 1, 2), atol=1e-12)


@EVERY
def test_joint_rates_and_accelerations_along_trajectory(p):
    w = 4 * np.pi
    t, h = np.linspace(0.0, 0.5, 7), 1e-4
    X, Xd, Xdd = circle(t, w)
    q = lambda tt: pv.inverse_kinematics(p, circle(tt, w)[0])  # noqa: E731
    qd_fd = (q(t + h) - q(t - h)) / (2 * h)
    qdd_fd = (q(t + h) - 2 * q(t) + q(t - h)) / h**2
    np.testing.assert_allclose(pv.joint_velocity(p, X, Xd), qd_fd, atol=1e-6)
    np.testing.assert_allclose(pv.joint_acceleration(p, X, Xd, Xdd), qdd_fd, atol=2e-4)
    np.testing.assert_allclose(pv.task_velocity(p, X, qd_fd), Xd, atol=1e-6)
    np.testing.assert_allclose(pv.task_acceleration(p, X, Xd, qdd_fd), Xdd, atol=5e-3)
    Jd_fd = (pv.jacobian(p, circle(t + h, w)[0]) - pv.jacobian(p, circle(t - h, w)[0])) / (2 * h)
    np.testing.assert_allclose(pv.jacobian_dot(p, X, Xd), Jd_fd, atol=1e-5)


def _twist_pose(X, t6, h):
    """Platform pose moved by h along twist t6 (v of the centre, w about it): (pos, Rm)."""
    from model_support import rot_z
    return X[:3] + h * t6[:3], expm_so3(h * t6[3:]) @ rot_z(X[3])


def _q_general(p, X, t6, h):
    return general_points(p, *_twist_pose(X, t6, h))[3]


def _j6_general(p, pos, Rm):
    """The 6x6 rows [n, rho x n] / (n.u) at a general (possibly tilted) platform pose."""
    R, B, A, q = general_points(p, pos, Rm)
    n = (B - A) / np.array(p.chains.arm_length)[:, None]
    rho = R[[0, 0, 1, 1]] - pos
    u = np.array(p.chains.rail_direction)
    k = np.sum(n * u, 1)
    J6 = np.zeros((6, 6))
    J6[:4] = np.concatenate([n, np.cross(rho, n)], 1) / k[:, None]
    J6[4, 3] = J6[5, 4] = 1.0
    return J6


@EVERY
def test_jacobian6_against_finite_differences_including_tilt(p):
    E = np.eye(6)
    h = 1e-6
    for X in POSES[:10]:
        J6 = pv.jacobian6(p, X)
        for k in range(6):
            dq = (_q_general(p, X, E[k], h) - _q_general(p, X, E[k], -h)) / (2 * h)
            np.testing.assert_allclose(J6[:4, k], dq, atol=1e-7)
        np.testing.assert_allclose(J6, _j6_general(p, *_twist_pose(X, E[0], 0.0)), atol=1e-12)
        H6 = pv.hessian6(p, X)
        for k in range(6):
            dJ = (_j6_general(p, *_twist_pose(X, E[k], 1e-6))
                  - _j6_general(p, *_twist_pose(X, E[k], -1e-6))) / 2e-6
            np.testing.assert_allclose(H6[:, k, :], dJ, atol=1e-6)


@EVERY
def test_six_by_six_agrees_with_reduced_form(p):
    w = np.pi
    t = np.linspace(0, 2, 9)
    X, Xd, Xdd = circle(t, w)
    qd = pv.joint_velocity(p, X, Xd)
    qdd = pv.joint_acceleration(p, X, Xd, Xdd)
    tw = pv.twist_from_joint_rates(p, X, qd)
    np.testing.assert_allclose(tw, pv.task_to_twist(Xd), atol=1e-12)
    twd = pv.twist_rate_from_joint_accelerations(p, X, tw, qdd)
    np.testing.assert_allclose(twd, pv.task_to_twist(Xdd), atol=1e-10)
    J6 = pv.jacobian6(p, X)
    S = np.zeros((6, 4))
    S[[0, 1, 2, 5], [0, 1, 2, 3]] = 1
    np.testing.assert_allclose((J6 @ S)[:, :4], pv.jacobian(p, X), atol=1e-12)
    np.testing.assert_allclose((J6 @ S)[:, 4:], 0.0, atol=1e-12)


@EVERY
def test_body_motion_against_finite_differences(p):
    w, h = 4 * np.pi, 1e-5
    t = np.linspace(0.05, 0.45, 5)
    X, Xd, Xdd = circle(t, w)
    bk = pv.body_kinematics(p, X, Xd, Xdd)
    pos = lambda tt: pv.body_kinematics(p, circle(tt, w)[0]).position  # noqa: E731
    rot = lambda tt: pv.body_kinematics(p, circle(tt, w)[0]).rotation  # noqa: E731
    np.testing.assert_allclose(bk.velocity, (pos(t + h) - pos(t - h)) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(bk.acceleration, (pos(t + h) - 2 * pos(t) + pos(t - h)) / h**2,
                               atol=1e-3)
    # angular velocity of the platform from its rotation; of the arms w = n x dn/dt
    Rd = (rot(t + h) - rot(t - h)) / (2 * h)
    Wp = Rd[:, 0] @ np.swapaxes(bk.rotation[:, 0], -1, -2)
    np.testing.assert_allclose(bk.angular_velocity[:, 0], np.stack(
        [Wp[:, 2, 1], Wp[:, 0, 2], Wp[:, 1, 0]], -1), atol=1e-6)
    n = bk.rotation[:, 7:, :, 2]
    nd = Rd[:, 7:, :, 2]
    np.testing.assert_allclose(bk.angular_velocity[:, 7:], np.cross(n, nd), atol=1e-6)
    wa = lambda tt: pv.body_kinematics(p, *circle(tt, w)[:2]).angular_velocity  # noqa: E731
    np.testing.assert_allclose(bk.angular_acceleration, (wa(t + h) - wa(t - h)) / (2 * h),
                               atol=1e-4)
    # bars and sliders do not rotate
    np.testing.assert_allclose(bk.angular_velocity[:, 1:7], 0.0, atol=0)


# --- mobility from the joint screws -------------------------------------------------------

def _rev(point, axis):
    return np.concatenate([axis, np.cross(point, axis)])  # (w; v at the origin)


def _mobility(p, X, first_axes):
    """Dimension of the joint-rate space satisfying the loop closures; bar rotation rates."""
    pts = pv.mechanism_points(p, X)
    ez = np.array([0, 0, 1.0])
    cols_chain = []
    for i in range(4):
        a = first_axes[i]
        b = np.cross(a, pts.n[i])
        b /= np.linalg.norm(b)
        cols_chain.append(np.stack([
            np.concatenate([np.zeros(3), np.array(p.chains.rail_direction[i])]),  # P
            _rev(pts.A[i], a), _rev(pts.A[i], b),                   # lower U: a in slider
            _rev(pts.B[i], b), _rev(pts.B[i], a),                   # upper U: a in bar
        ], 1))
    r1, r2 = _rev(pts.R[0], ez), _rev(pts.R[1], ez)
    # unknowns: 5 rates per chain (20), R1, R2 rates (2)
    nu = 22
    rows = []

    def chain(i):
        m = np.zeros((6, nu))
        m[:, 5 * i:5 * i + 5] = cols_chain[i]
        return m

    rows.append(chain(0) - chain(1))           # bar 1 twist by chain 1 = by chain 2
    rows.append(chain(2) - chain(3))           # bar 2
    plat1, plat2 = chain(0), chain(2)
    plat1[:, 20] += r1
    plat2[:, 21] += r2
    rows.append(plat1 - plat2)                 # platform twist by both bars
    A = np.concatenate(rows, 0)
    sv = np.linalg.svd(A, compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    null = np.linalg.svd(A)[2][rank:].T        # (22, mobility)
    bar_w = np.concatenate([chain(0)[:3] @ null, chain(2)[:3] @ null])
    return nu - rank, np.abs(bar_w).max() if null.size else 0.0


@EVERY
def test_mobility_is_four_and_bars_translate(p):
    for X in POSES[:10]:
        dof, bar_w = _mobility(p, X, np.array(p.chains.first_axis))
        assert dof == 4
        assert bar_w < 1e-9


@EVERY
def test_vertical_first_axes_would_give_six(p):
    vertical = np.tile([0, 0, 1.0], (4, 1))
    for X in POSES[:5]:
        dof, bar_w = _mobility(p, X, vertical)
        assert dof == 6
        assert bar_w > 1e-3


# --- workspace ---------------------------------------------------------------------------

def test_outside_workspace_raises_with_chain_and_amount():
    with pytest.raises(pv.WorkspaceError) as exc:
        pv.inverse_kinematics(P, [0.0, 0.0, -0.7, 0.0])
    assert exc.value.kind == "discriminant" and exc.value.chain in (1, 2, 3, 4)
    assert exc.value.amount > 0 and "mm short" in str(exc.value)
    with pytest.raises(pv.WorkspaceError) as exc:
        pv.inverse_kinematics(P, [0.08, 0.3, -0.02, 0.25])
    assert exc.value.kind == "stroke" and exc.value.chain == 2
    assert "beyond its stroke" in str(exc.value)
    assert exc.value.amount == pytest.approx(0.11, abs=0.01)
    batch = np.array([P.home_pose, [0.0, 0.0, -0.7, 0.0]])
    with pytest.raises(pv.WorkspaceError, match="batch index 1"):
        pv.jacobian(P, batch)
    for f in (pv.inverse_kinematics, pv.jacobian, pv.hessian, pv.mass_matrix):
        with pytest.raises(pv.WorkspaceError):
            f(P, [0.0, 0.0, -0.7, 0.0])
    with pytest.raises(ValueError, match="non-finite"):
        pv.inverse_kinematics(P, [np.nan, 0, -0.3, 0])
    with pytest.raises(ValueError, match="shape"):
        pv.inverse_kinematics(P, [0, -0.3, 0])


@EVERY
def test_margins_never_nan_and_flag_edges(p):
    g = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, 13), np.linspace(-0.3, 0.3, 13),
                             [-0.3], [0.0, 0.5], indexing="ij"), -1).reshape(-1, 4)
    m = pv.workspace_margins(p, g)
    for f in (m.stroke, m.discriminant, m.condition, m.constraint):
        assert not np.any(np.isnan(f))
    assert m.reachable.any() and not m.reachable.all()
    box = pv.workspace_margins(p, POSES)
    assert box.reachable.all() and box.constraint.min() > 0.08
    assert (box.stroke > 0).all()


def test_batch_shapes_broadcast():
    Xb = POSES[:12].reshape(3, 4, 4)
    assert pv.inverse_kinematics(P, Xb).shape == (3, 4, 4)
    assert pv.jacobian(P, Xb).shape == (3, 4, 4, 4)
    assert pv.hessian(P, Xb).shape == (3, 4, 4, 4, 4)
    assert pv.jacobian6(P, Xb).shape == (3, 4, 6, 6)
    np.testing.assert_allclose(pv.jacobian(P, Xb)[1, 2], pv.jacobian(P, Xb[1, 2]))
    assert pv.mechanism_points(P, Xb).B.shape == (3, 4, 4, 3)
    assert pv.forward_kinematics(P, pv.inverse_kinematics(P, Xb)).shape == (3, 4, 4)
