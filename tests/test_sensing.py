"""The hardware plant's pieces (sim/_sensing.py), each against an independent route: the
encoder within half a count, the forward kinematics against the inverse kinematics and the
bound cond(J) gives, each velocity estimator's response to a sine against its transfer
function, the current loop's step response against the first-order formula."""

from __future__ import annotations

import numpy as np
import pytest

import puu2r_viz as pv
from puu2r_viz.model._status import ST_FK_FAILED, ST_OK
from puu2r_viz.sim._sensing import (
    EST_ALPHA_BETA,
    EST_DIFFERENCE,
    estimator_coefficients,
    estimator_one,
    fk_one,
    fk_scratch,
    lag_one,
    quantize_one,
)

P = pv.MechanismParams()
PV = np.array(P.vector)  # writeable, as the kernels are compiled for
DT = 1e-3


def _poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(-0.1, 0.1, n),
                            rng.uniform(-0.34, -0.26, n), rng.uniform(-0.4, 0.4, n)])


def test_encoder_reading_is_a_whole_count_within_half_a_count() -> None:
    rng = np.random.default_rng(1)
    res = np.array([1e-6, 5e-6, 1e-5, 1e-4])
    out = np.empty(4)
    for q in rng.uniform(-0.8, 0.8, (200, 4)):
        quantize_one(q, res, out)
        assert np.all(np.abs(out - q) <= res / 2 * (1 + 1e-9))
        np.testing.assert_allclose(out / res, np.round(out / res), atol=1e-6)
    quantize_one(q, np.zeros(4), out)
    assert np.array_equal(out, q)  # resolution 0: the ideal sensor


def test_fk_from_a_warm_start_inverts_the_inverse_kinematics() -> None:
    fs = fk_scratch()
    for X in _poses(50):
        q = pv.inverse_kinematics(P, X)
        guess = X + np.array([2e-3, -2e-3, 1e-3, 0.02])  # the last pose, a step behind
        st, it = fk_one(PV, q, guess, 1e-12, 20, fs)
        assert st == ST_OK and it <= 6
        np.testing.assert_allclose(guess, X, atol=1e-10)


def test_fk_of_quantised_readings_is_within_the_bound_of_the_jacobian() -> None:
    """|dX| <= |J^-1| |dq| to first order: with |dq_i| <= res / 2, |dq|_2 <= res."""
    res = 1e-5
    fs, qm = fk_scratch(), np.empty(4)
    for X in _poses(50, seed=2):
        q = pv.inverse_kinematics(P, X)
        quantize_one(q, np.full(4, res), qm)
        Xm = X.copy()
        assert fk_one(PV, qm, Xm, 1e-13, 20, fs)[0] == ST_OK
        Jinv = np.linalg.inv(pv.jacobian(P, X))
        bound = np.linalg.norm(Jinv, 2) * np.linalg.norm(qm - q)
        assert np.linalg.norm(Xm - X) <= bound * 1.01 + 1e-12
        np.testing.assert_allclose(Xm - X, Jinv @ (qm - q), atol=1e-3 * res)


def test_fk_of_readings_no_pose_has_is_a_failure_not_a_nan() -> None:
    X = P.home_pose.copy()
    q = pv.inverse_kinematics(P, X) + np.array([0.9, -0.9, 0.9, -0.9])
    st, _ = fk_one(PV, q, X, 1e-12, 20, fk_scratch())
    assert st == ST_FK_FAILED and np.all(np.isfinite(X))


def _steady_response(kind: int, f_hz: float, bw_hz: float) -> complex:
    """The complex gain from a sine reading to the estimated velocity, fitted on the last
    two periods after the transient."""
    c1, c2 = estimator_coefficients(kind, bw_hz, DT)
    w = 2 * np.pi * f_hz
    t = np.arange(int(round(30.0 / f_hz / DT))) * DT
    z = np.sin(w * t)
    state = np.zeros(8)
    v, out = np.empty(4), np.empty(len(t))
    for k, zk in enumerate(z):
        estimator_one(kind, np.full(4, zk), state, c1, c2, DT, v)
        out[k] = v[0]
    tail = slice(len(t) - int(round(2.0 / f_hz / DT)), len(t))
    A = np.column_stack([np.sin(w * t[tail]), np.cos(w * t[tail])])
    s, c = np.linalg.lstsq(A, out[tail], rcond=None)[0]
    return complex(s, c)  # gain * e^{j phase} of sin -> s sin + c cos


def _transfer(kind: int, f_hz: float, bw_hz: float) -> complex:
    """The estimator's transfer function at e^{j w dt}, from its recursion's z-transform."""
    c1, c2 = estimator_coefficients(kind, bw_hz, DT)
    zi = np.exp(-1j * 2 * np.pi * f_hz * DT)  # z^-1
    if kind == EST_DIFFERENCE:
        return c1 * (1 - zi) / DT / (1 - (1 - c1) * zi)
    # x = (1 - a)(zi x + dt zi v) + a u ;  v = zi v + (b / dt)(u - zi x - dt zi v)
    a, b = c1, c2
    A = np.array([[1 - (1 - a) * zi, -(1 - a) * DT * zi],
                  [b / DT * zi, 1 - zi + b * zi]])
    return np.linalg.solve(A, np.array([a, b / DT]))[1]


@pytest.mark.parametrize("kind", [EST_DIFFERENCE, EST_ALPHA_BETA])
@pytest.mark.parametrize("f_hz", [1.0, 10.0, 60.0])
def test_velocity_estimator_matches_its_transfer_function(kind: int, f_hz: float) -> None:
    got = _steady_response(kind, f_hz, bw_hz=50.0)
    H = _transfer(kind, f_hz, 50.0)
    # sin(wt) = Im e^{jwt} -> Im(H e^{jwt}) = Re(H) sin + Im(H) cos
    np.testing.assert_allclose([got.real, got.imag], [H.real, H.imag], rtol=1e-6,
                               atol=1e-6 * abs(H))
    if f_hz == 1.0:  # far below the bandwidth: nearly the derivative, 2 pi f cos
        assert abs(got - 1j * 2 * np.pi * f_hz) < 0.05 * 2 * np.pi * f_hz


def test_alpha_beta_poles_sit_where_its_bandwidth_puts_them() -> None:
    a, b = estimator_coefficients(EST_ALPHA_BETA, 40.0, DT)
    # error dynamics of x, v: [x, v]_k = (I - K h^T) F [x, v]_{k-1}, F = [[1, dt], [0, 1]]
    F = np.array([[1.0, DT], [0.0, 1.0]])
    K = np.array([[a], [b / DT]])
    poles = np.linalg.eigvals((np.eye(2) - K @ np.array([[1.0, 0.0]])) @ F)
    np.testing.assert_allclose(poles, np.exp(-2 * np.pi * 40.0 * DT), rtol=1e-6)


def test_current_loop_step_response_is_first_order() -> None:
    wc, h = 2 * np.pi * 200.0, 1e-4
    tau, cmd = np.zeros(4), np.array([100.0, -50.0, 10.0, 0.0])
    t = np.arange(1, 200) * h
    out = []
    for _ in t:
        lag_one(tau, cmd, np.exp(-wc * h))
        out.append(tau.copy())
    np.testing.assert_allclose(np.array(out), cmd * (1 - np.exp(-wc * t))[:, None],
                               rtol=1e-12, atol=1e-12)
    lag_one(tau, -cmd, 0.0)
    assert np.array_equal(tau, -cmd)  # no lag: the command itself
