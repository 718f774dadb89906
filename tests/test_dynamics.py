"""Dynamics against independent routes: energy, potential gradient, Christoffel symbols."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from model_support import (
    LAYOUT_PARAMS,
    box_poses,
    circle,
    kinetic_energy_points,
    points,
    potential_energy_points,
)

import puu2r_viz as pv

P = pv.MechanismParams()
P1 = dataclasses.replace(P, payload=1.0)
POSES = box_poses(np.random.default_rng(11), 60)
WITH_PAYLOAD = {n: dataclasses.replace(p, payload=1.0) for n, p in LAYOUT_PARAMS.items()}
EVERY = pytest.mark.parametrize("p1", list(WITH_PAYLOAD.values()), ids=list(WITH_PAYLOAD))
"""Run a test on every named layout, default dimensions, 1 kg payload."""


def test_home_holding_forces():
    tau = pv.inverse_dynamics(P, P.home_pose, np.zeros(4), np.zeros(4))
    np.testing.assert_allclose(tau, [-3.733, 6.916, 3.733, -6.916], atol=1e-3)


@EVERY
def test_mass_matrix_spd_and_matches_kinetic_energy(p1):
    M = pv.mass_matrix(p1, POSES)
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0
    rng = np.random.default_rng(3)
    for X, Mi in zip(POSES[:10], M[:10], strict=True):
        Xd = rng.normal(size=4) * [0.2, 0.2, 0.2, 1.0]
        assert 0.5 * Xd @ Mi @ Xd == pytest.approx(kinetic_energy_points(p1, X, Xd), rel=1e-8)


@EVERY
def test_closed_form_terms_equal_the_body_row_sums(p1):
    """The kernels' closed-form M, C, G against their definition over the 38 body rows
    (M = A^T W A, C = A^T W Adot, G = g * the vertical COM rows), a second formulation."""
    rng = np.random.default_rng(8)
    Xd = rng.normal(size=POSES.shape) * [0.3, 0.3, 0.3, 2.0]
    A, Ad, w = pv.body_rows(p1, POSES, Xd)
    M, C, G, _ = pv.dynamics_terms(p1, POSES, Xd)
    np.testing.assert_allclose(M, np.einsum("nri,r,nrj->nij", A, w, A), rtol=0, atol=1e-13)
    np.testing.assert_allclose(C, np.einsum("nri,r,nrj->nij", A, w, Ad), rtol=0, atol=1e-12)
    vertical = [2, 6, 9, 16, 19, 22, 25]  # the COM rows' z of platform, bars, arms
    # the sliders' rows are speeds along their rails: their height rate is u_i.z times that
    uz = np.array(p1.chains.rail_direction)[:, 2]
    weight = np.einsum("nri,r->ni", A[:, vertical], w[vertical]) + np.einsum(
        "nri,r,r->ni", A[:, 10:14], w[10:14], uz)
    np.testing.assert_allclose(G, p1.gravity * weight, atol=1e-12)
    assert np.abs(C).max() > 1e-2


@pytest.mark.parametrize("P", list(LAYOUT_PARAMS.values()), ids=list(LAYOUT_PARAMS))
def test_mdot_minus_2c_is_skew(P):
    w, h = 4 * np.pi, 1e-6
    t = np.linspace(0.0, 0.5, 9)
    X, Xd, _ = circle(t, w)
    Md = (pv.mass_matrix(P, circle(t + h, w)[0]) - pv.mass_matrix(P, circle(t - h, w)[0])) / (2 * h)
    S = Md - 2 * pv.coriolis_matrix(P, X, Xd)
    np.testing.assert_allclose(S, -np.swapaxes(S, -1, -2), atol=1e-7)
    assert np.abs(S).max() > 1e-3  # not trivially zero


@EVERY
def test_coriolis_from_christoffel_symbols(p1):
    rng = np.random.default_rng(5)
    h = 1e-6
    for X in POSES[:10]:
        Xd = rng.normal(size=4) * [0.3, 0.3, 0.3, 2.0]
        dM = np.stack([(pv.mass_matrix(p1, X + h * e) - pv.mass_matrix(p1, X - h * e)) / (2 * h)
                       for e in np.eye(4)], -1)  # dM[i, j, k] = dM_ij / dX_k
        # gamma_ijk = 1/2 (dM_ij/dX_k + dM_ik/dX_j - dM_jk/dX_i)
        gam = 0.5 * (dM + np.swapaxes(dM, 1, 2) - np.einsum("jki->ijk", dM))
        c_vec = np.einsum("ijk,j,k->i", gam, Xd, Xd)
        np.testing.assert_allclose(pv.coriolis_matrix(p1, X, Xd) @ Xd, c_vec, atol=1e-7)


@EVERY
def test_static_forces_are_potential_gradient(p1):
    h = 1e-6
    for X in POSES[:10]:
        U = lambda x: potential_energy_points(p1, x)  # noqa: E731
        grad = np.array([(U(X + h * e) - U(X - h * e)) / (2 * h) for e in np.eye(4)])
        np.testing.assert_allclose(pv.gravity_vector(p1, X), grad, atol=1e-6)
        tau = pv.inverse_dynamics(p1, X, np.zeros(4), np.zeros(4))
        np.testing.assert_allclose(tau, np.linalg.solve(pv.jacobian(p1, X).T, grad), atol=1e-6)


@pytest.mark.parametrize("params", [P, *WITH_PAYLOAD.values()],
                         ids=["pinwheel-payload0", *WITH_PAYLOAD])
def test_power_balance_along_experiment2(params):
    w, h = 4 * np.pi, 1e-5
    t = np.linspace(0.0, 1.0, 41)
    X, Xd, Xdd = circle(t, w)
    tau = pv.inverse_dynamics(params, X, Xd, Xdd)
    q = lambda tt: pv.inverse_kinematics(params, circle(tt, w)[0])  # noqa: E731
    qd = (q(t + h) - q(t - h)) / (2 * h)
    power = np.sum(tau * qd, -1)

    def energy(tt):
        Xs, Xds, _ = circle(tt, w)
        return np.array([kinetic_energy_points(params, a, b) + potential_energy_points(params, a)
                         for a, b in zip(Xs, Xds, strict=True)])

    dE = (energy(t + h) - energy(t - h)) / (2 * h)
    np.testing.assert_allclose(power, dE, atol=1e-4 * np.abs(power).max())
    assert np.abs(power).max() > 1.0


@EVERY
def test_disturbance_enters_with_unit_gain_and_fd_inverts_id(p1):
    rng = np.random.default_rng(9)
    X = POSES[:8]
    Xd = rng.normal(size=(8, 4)) * 0.2
    Xdd = rng.normal(size=(8, 4))
    Fd = rng.normal(size=(8, 4))
    tau = pv.inverse_dynamics(p1, X, Xd, Xdd, Fd)
    np.testing.assert_allclose(pv.forward_dynamics(p1, X, Xd, tau, Fd), Xdd, atol=1e-9)
    tau0 = pv.inverse_dynamics(p1, X, Xd, Xdd)
    J = pv.jacobian(p1, X)
    np.testing.assert_allclose(np.einsum("nji,nj->ni", J, tau0 - tau), Fd, atol=1e-10)
    np.testing.assert_allclose(pv.task_force(p1, X, tau), np.einsum("nji,nj->ni", J, tau))
    np.testing.assert_allclose(pv.actuator_forces(p1, X, pv.task_force(p1, X, tau)), tau)


def test_dynamics_outside_workspace_raises_not_nan():
    with pytest.raises(pv.WorkspaceError):
        pv.forward_dynamics(P, [0.0, 0.0, -0.7, 0.0], np.zeros(4), np.zeros(4))
    with pytest.raises(pv.WorkspaceError):
        pv.inverse_dynamics(P, [0.0, 0.0, -0.7, 0.0], np.zeros(4), np.zeros(4))


def test_forces_within_limit_on_the_experiments():
    for w, T in ((np.pi, 10.0), (4 * np.pi, 5.0)):
        t = np.arange(0, T, 1e-3)
        for params in (P, P1):
            tau = pv.inverse_dynamics(params, *circle(t, w))
            assert np.abs(tau).max() < params.force_limit


def test_points_helper_agrees_with_package():
    # guards the independent helper itself
    X = POSES[0]
    np.testing.assert_allclose(points(P, X)[1], pv.mechanism_points(P, X).B, atol=1e-15)
