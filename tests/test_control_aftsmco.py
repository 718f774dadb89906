"""AFTSMCO's three parts, each against an independent derivation: the disturbance observer's
exponential convergence, the adaptive fuzzy gain's shape and adaptation, and the terminal
surface's finite settling time."""

from __future__ import annotations

import numpy as np
import pytest
from control_support import closed_loop, hold_reference, rk4_step
from scipy.integrate import quad, solve_ivp

import puu2r_viz as pv
from puu2r_viz import control as pc
from puu2r_viz.control import _fuzzy

P = pv.MechanismParams()
HOME = P.home_pose[None]


# ---------------------------------------------------------------- disturbance observer

def test_observer_error_decays_like_exp_minus_lambda():
    """Nominal plant, constant F_d, a bounded force chosen by the test: log|dhat - F_d| falls
    with slope -lambda_o on each axis (fit over ~3 time constants)."""
    lam = np.array([40.0, 50.0, 60.0, 30.0])
    dt = 1e-4
    F_d = np.array([[3.0, -2.0, 4.0, 0.1]])
    M_home = pv.mass_matrix(P, HOME)
    X, Xd = HOME.copy(), np.zeros((1, 4))
    obs = pc.DisturbanceObserver(M_home, lam[None], Xd)
    t_end, ts, errs = 0.1, [], []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        M, C, G, _ = pv.dynamics_terms(P, X, Xd)
        # a bounded force: gravity, a soft spring-damper to home and a wobble
        F = (G + np.array([200.0, 200.0, 200.0, 1.0]) * (HOME - X)
             - np.array([20.0, 20.0, 20.0, 0.1]) * Xd
             + np.array([[1.0, 1.0, 1.0, 0.01]]) * np.sin(20 * t))
        dhat = obs.estimate(Xd)
        ts.append(t)
        errs.append(np.abs(dhat - F_d)[0])
        obs.prepare(M, np.einsum("bij,bj->bi", C, Xd) + G, dhat, dt)
        obs.update(F)
        X, Xd = rk4_step(P, X, Xd, pv.actuator_forces(P, X, F), F_d, dt)
    ts, errs = np.array(ts), np.array(errs)
    for i in range(4):
        window = (ts > 0.2 / lam[i]) & (ts < 3.0 / lam[i])
        slope = np.polyfit(ts[window], np.log(errs[window, i]), 1)[0]
        assert slope == pytest.approx(-lam[i], rel=0.10), (i, slope)


def run_with_applied(ctrl, F_d, scale, T=0.4, dt=1e-3, report_applied=True):
    """Hold home on the nominal plant; the plant receives scale * F (+1 N on x), the
    controller is told so (or not)."""
    X, Xd = HOME.copy(), np.zeros((1, 4))
    ctrl.reset(X, Xd)
    ref = hold_reference(HOME)
    for k in range(int(round(T / dt))):
        F = ctrl.step(k * dt, X, Xd, ref, dt)
        F_app = scale * F + np.array([[1.0, 0.0, 0.0, 0.0]])
        if report_applied:
            ctrl.applied(F_app)
        X, Xd = rk4_step(P, X, Xd, pv.actuator_forces(P, X, F_app), F_d, dt)
    return ctrl.diagnostics()["dhat"]


@pytest.mark.parametrize("name", ["tsmo", "aftsmco"])
def test_observer_uses_the_applied_force(name):
    """With the applied force reported, dhat -> F_d; without, it absorbs the mismatch."""
    F_d = np.array([[3.0, -2.0, 4.0, 0.1]])
    dhat = run_with_applied(pc.make_controller(name, P), F_d, 0.9)
    np.testing.assert_allclose(dhat, F_d, atol=0.02 * np.abs(F_d).max())
    dhat_blind = run_with_applied(pc.make_controller(name, P), F_d, 0.9, report_applied=False)
    assert np.abs(dhat_blind - F_d)[0, 0] > 0.5  # the 1 N and the 10 % it was not told


# ---------------------------------------------------------------- adaptive fuzzy gain

R = np.array([2e-4, 2e-4, 2e-4, 1e-3])
THETA0 = np.array([5.0, 5.0, 5.0, 2.0])
THETA_MAX = np.array([20.0, 20.0, 20.0, 8.0])


def naive_firing(s, a, sigma):
    mu = np.exp(-(((s[..., None] - a) / sigma) ** 2))
    return mu / mu.sum(axis=-1, keepdims=True)


def test_fuzzy_firing_matches_the_gaussian_definition():
    a = np.linspace(-1, 1, _fuzzy.N_SETS) * R[:, None]
    sigma = (a[:, 1] - a[:, 0])[:, None]
    s = np.random.default_rng(0).uniform(-3, 3, (50, 4)) * R
    xi = _fuzzy.firing(s, np.broadcast_to(R, s.shape))
    np.testing.assert_allclose(xi, naive_firing(s, a, sigma), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(xi.sum(-1), 1.0, rtol=1e-12)
    far = _fuzzy.firing(np.array([[1.0, -1.0, 1e3, -1e3]]), R[None])  # no 0/0 far away
    assert np.all(np.isfinite(far))
    np.testing.assert_allclose(far[0, :, -1], [1.0, 0.0, 1.0, 0.0])


def test_fuzzy_output_is_odd_smooth_and_increasing_initially():
    s = np.linspace(-3, 3, 60001)[:, None] * R  # ds = 1e-4 range
    theta = _fuzzy.initial_theta(np.broadcast_to(THETA0, s.shape))
    u = _fuzzy.output(theta, _fuzzy.firing(s, np.broadcast_to(R, s.shape)))
    mid = len(s) // 2
    np.testing.assert_allclose(u[mid], 0.0, atol=1e-12)
    np.testing.assert_allclose(u, -u[::-1], atol=1e-12)
    du = np.diff(u, axis=0)
    assert np.all(du > 0)
    # continuous: a step ds changes u by at most a few times the slope theta0 / range
    ds = s[1] - s[0]
    assert np.all(np.abs(du).max(0) < 3 * THETA0 / R * ds)
    assert np.all(np.abs(u).max(0) <= THETA0 + 1e-12)


def test_fuzzy_output_stays_continuous_after_adaptation():
    rng = np.random.default_rng(5)
    theta = rng.uniform(-1, 1, (4, _fuzzy.N_SETS)) * THETA_MAX[:, None]
    s = np.linspace(-3, 3, 60001)[:, None] * R
    u = _fuzzy.output(theta, _fuzzy.firing(s, np.broadcast_to(R, s.shape)))
    ds = s[1] - s[0]
    # |du/ds| <= sum |theta| |dxi/ds| <= 2 max|theta| * (max |d logit / ds| ~ 2 * 6/sigma)
    assert np.all(np.abs(np.diff(u, axis=0)).max(0) < 2 * THETA_MAX * 12 * 3 / R * ds)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_fuzzy_adaptation_grows_with_persistent_s_and_stays_bounded(sign):
    """Through the controller: a fixed state with s of one sign, 20 s of steps."""
    g = pc.AFTSMCOGains(fuzzy_range=tuple(R), theta0=tuple(THETA0), theta_max=tuple(THETA_MAX),
                        gamma=1e6)
    c = pc.make_controller("aftsmco", P, g)
    X = HOME.copy()
    e = sign * np.array([[5e-5, 1e-4, 2e-4, 5e-4]])  # s ~ e: inside and beyond the range
    ref = hold_reference(X + e)
    c.reset(X, np.zeros((1, 4)))
    u = []
    for k in range(20000):
        c.step(k * 1e-3, X, np.zeros((1, 4)), ref, 1e-3)
        c.applied(np.zeros((1, 4)))
        u.append(c.diagnostics()["u_f"][0])
    u = np.array(u) * sign
    s = c.diagnostics()["s"][0] * sign
    assert np.all(s > 0)
    assert np.all(np.diff(u, axis=0) >= -1e-12)  # |u_f| never decreases while s persists
    assert np.all(u[-1] > u[0] + 0.5)             # and it does grow
    assert np.all(np.abs(c.theta) <= THETA_MAX[None, :, None] + 1e-12)
    assert np.all(u <= THETA_MAX + 1e-12)
    np.testing.assert_allclose(u[-1], THETA_MAX, rtol=0.02)  # saturated at the bound


# ---------------------------------------------------------------- terminal surface

def surface_velocity(e, k1, g1, k2, g2):
    """On s = 0: edot = -sig((e + k1 sig(e)^g1) / k2)^(1/g2)."""
    w = (e + k1 * np.abs(e) ** g1 * np.sign(e)) / k2
    return -np.sign(w) * np.abs(w) ** (1 / g2)


def settling_time(e_from, e_to, k1, g1, k2, g2):
    """t = integral_{e_to}^{e_from} de / ((e + k1 e^g1) / k2)^(1/g2) (closed form as a quad).

    From 0 the integrand has an integrable e^(-1/g2) singularity, which quad's extrapolation
    handles; from e_to > 0 the integral is taken in log e (quad misses a tiny lower limit).
    """
    def f(e):
        return ((e + k1 * e**g1) / k2) ** (-1 / g2)
    if e_to == 0.0:
        return quad(f, 0.0, e_from, limit=200)[0]
    return quad(lambda x: np.exp(x) * f(np.exp(x)), np.log(e_to), np.log(e_from), limit=200,
                epsabs=0.0, epsrel=1e-12)[0]


@pytest.mark.parametrize("k1, g1, k2, g2, e0", [
    (100.0, 2.0, 0.05, 1.5, 1e-3),
    (0.0, 1.8, 0.2, 1.2, 1e-2),
    (50.0, 1.9, 0.01, 1.7, 0.2),
])
def test_surface_ode_settles_in_the_integral_time(k1, g1, k2, g2, e0):
    t_s = settling_time(e0, 0.0, k1, g1, k2, g2)
    assert np.isfinite(t_s) and t_s > 0

    def hit(t, y):
        return y[0] - 1e-9 * e0
    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(lambda t, y: surface_velocity(y, k1, g1, k2, g2), (0, 10 * t_s), [e0],
                    events=hit, rtol=1e-10, atol=1e-18)
    t_hit = sol.t_events[0][0]
    assert t_hit == pytest.approx(settling_time(e0, 1e-9 * e0, k1, g1, k2, g2), rel=1e-6)
    # finite time: below a = 1e-9 e0 the k1 term is negligible, and the rest takes
    # k2^(1/g2) a^(1-1/g2) / (1 - 1/g2), finite since g2 > 1
    a = 1e-9 * e0
    tail = k2 ** (1 / g2) * a ** (1 - 1 / g2) / (1 - 1 / g2)
    assert t_hit + tail == pytest.approx(t_s, rel=1e-5)


@pytest.mark.parametrize("name", ["tsm", "aftsmco"])
def test_closed_loop_on_the_surface_follows_the_finite_time_law(name):
    """Start exactly on s = 0 (x: 1 mm, alpha: 10 mrad); the exact-model loop then reaches
    each fraction of e0 when the closed-form integral says, within a few control periods."""
    c = pc.make_controller(name, P)
    g = c.gains
    k1, g1, k2, g2 = (np.array(getattr(g, f)) for f in ("k1", "g1", "k2", "g2"))
    e0 = np.array([1e-3, 0.0, 0.0, 1e-2])
    ed0 = surface_velocity(e0, k1, g1, k2, g2)
    t, X, e, F, diag = closed_loop(c, P, lambda t: hold_reference(HOME), HOME - e0, 0.3,
                                   Xdot0=-ed0[None])
    np.testing.assert_allclose(diag[0]["s"], 0.0, atol=1e-12)  # the code's s agrees
    for i in (0, 3):
        args = (k1[i], g1[i], k2[i], g2[i])
        for frac in (0.5, 0.1, 0.01):
            t_pred = settling_time(e0[i], frac * e0[i], *args)
            t_sim = t[np.argmax(np.abs(e[:, 0, i]) < frac * e0[i])]
            assert abs(t_sim - t_pred) < 3e-3, (i, frac, t_sim, t_pred)
        t_s = settling_time(e0[i], 0.0, *args)
        assert np.abs(e[t > t_s + 0.05, 0, i]).max() < 3e-3 * e0[i]  # left: the discrete chatter
