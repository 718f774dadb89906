"""Controllers: registry, gains, the control laws against independent derivations, batching,
gain swaps, and closed loops on the exact nominal model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from control_support import circle_reference, closed_loop, hold_reference, rk4_step

import puu2r_viz as pv
from puu2r_viz import control as pc
from puu2r_viz.control import _defaults

P = pv.MechanismParams()
HOME = P.home_pose[None]
NAMES = ("pid", "smc", "ctc", "tsm", "tsmo", "aftsmco", "sta", "adrc")
RNG = np.random.default_rng(7)


def random_state(B: int, rng=RNG):
    """Poses near home, velocities, and a reference a little off them (B, 4)."""
    X = HOME + rng.uniform(-1, 1, (B, 4)) * [0.03, 0.03, 0.02, 0.2]
    Xd = rng.uniform(-1, 1, (B, 4)) * [0.1, 0.1, 0.05, 0.5]
    ref = pc.Reference(X + rng.uniform(-1, 1, (B, 4)) * [2e-3, 2e-3, 2e-3, 2e-2],
                       Xd + rng.uniform(-1, 1, (B, 4)) * [0.02, 0.02, 0.02, 0.1],
                       rng.uniform(-1, 1, (B, 4)) * [0.5, 0.5, 0.5, 2.0])
    return X, Xd, ref


# ---------------------------------------------------------------- registry, exports, gains

def test_registry_names_and_unknown():
    # the built-ins (a user class joins only when the app registers it)
    builtin = {n: c for n, c in pc.CONTROLLERS.items() if c.__module__.startswith("puu2r_viz.")}
    assert set(builtin) == set(NAMES)
    for name, cls in builtin.items():
        assert cls.name == name
        c = pc.make_controller(name.upper(), P, batch=2)
        assert isinstance(c, cls) and c.batch == 2
        assert isinstance(c.gains, cls.gains_type)
    with pytest.raises(ValueError, match="unknown controller or preset 'lqr'.*pid.*aftsmco"):
        pc.make_controller("lqr", P)


def test_wrong_gains_type_is_rejected():
    with pytest.raises(TypeError, match="PIDGains"):
        pc.make_controller("pid", P, pc.SMCGains())
    c = pc.make_controller("pid", P)
    with pytest.raises(TypeError):
        c.set_gains(pc.CTCGains())


@pytest.mark.parametrize("cls, kwargs, field", [
    (pc.AFTSMCOGains, {"g2": 2.0}, "g2"),
    (pc.AFTSMCOGains, {"g2": (1.5, 1.5, 1.0, 1.5)}, "g2"),
    (pc.TSMGains, {"g2": 0.9}, "g2"),
    (pc.AFTSMCOGains, {"g1": 1.4, "g2": 1.5}, "g1"),
    (pc.AFTSMCOGains, {"k2": 0.0}, "k2"),
    (pc.AFTSMCOGains, {"ks": -1.0}, "ks"),
    (pc.AFTSMCOGains, {"gamma": (1.0, -1.0, 1.0, 1.0)}, "gamma"),
    (pc.AFTSMCOGains, {"fuzzy_range": 0.0}, "fuzzy_range"),
    (pc.AFTSMCOGains, {"theta0": 30.0, "theta_max": 20.0}, "theta_max"),
    (pc.AFTSMCOGains, {"lambda_o": float("nan")}, "lambda_o"),
    (pc.TSMOGains, {"lambda_o": -5.0}, "lambda_o"),
    (pc.TSMGains, {"k_switch": float("inf")}, "k_switch"),
    (pc.PIDGains, {"kp": -1.0}, "kp"),
    (pc.PIDGains, {"ki": (1, 2, 3)}, "ki"),
    (pc.PIDGains, {"kd": float("nan")}, "kd"),
    (pc.SMCGains, {"boundary": -0.1}, "boundary"),
    (pc.SMCGains, {"k": (1.0, float("nan"), 1.0, 1.0)}, "k"),
    (pc.CTCGains, {"kp": -900.0}, "kp"),
])
def test_invalid_gains_name_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}:"):
        cls(**kwargs)


def test_gains_are_frozen_per_axis_and_round_trip():
    g = pc.SMCGains(lam=30.0)
    assert g.lam == (30.0,) * 4 and g.boundary == (0.0,) * 4
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.lam = (1.0,) * 4  # type: ignore[misc]
    assert pc.SMCGains.from_dict(g.to_dict()) == g
    with pytest.raises(ValueError, match="unknown gain"):
        pc.SMCGains.from_dict({"lambda": 3})


def test_default_inertia_diagonal_matches_the_model():
    M = pv.mass_matrix(P, P.home_pose)
    np.testing.assert_allclose(np.diag(M), _defaults.M_HOME_DIAG, rtol=0.01)


# ---------------------------------------------------------------- control laws

def test_pid_gravity_preload_holds_the_home_pose():
    """At rest on the set point, F = Ki int = G^(X0); the actuators then give the check value
    of MECHANISM.md, tau = (-3.733, 6.916, 3.733, -6.916) N."""
    c = pc.make_controller("pid", P)
    F = c.step(0.0, HOME, np.zeros((1, 4)), hold_reference(HOME), 1e-3)
    np.testing.assert_allclose(pv.actuator_forces(P, HOME, F)[0],
                               [-3.733, 6.916, 3.733, -6.916], atol=2e-3)
    c0 = pc.make_controller("pid", P, pc.PIDGains(preload_gravity=False))
    F0 = c0.step(0.0, HOME, np.zeros((1, 4)), hold_reference(HOME), 1e-3)
    np.testing.assert_allclose(F0, 0.0, atol=1e-12)


def test_pid_by_hand():
    g = pc.PIDGains(kp=(1, 2, 3, 4), ki=(10, 20, 30, 40), kd=(0.5, 0.5, 0.5, 0.5),
                    preload_gravity=False)
    c = pc.make_controller("pid", P, g)
    e = np.array([[1e-3, -2e-3, 3e-3, -0.01]])
    ref = pc.Reference(HOME + e, np.full((1, 4), 0.1), np.zeros((1, 4)))
    dt = 0.01
    for k in range(1, 4):
        F = c.step(0.0, HOME, np.zeros((1, 4)), ref, dt)
        expected = np.array(g.kp) * e + np.array(g.ki) * e * k * dt + np.array(g.kd) * 0.1
        np.testing.assert_allclose(F, expected, rtol=1e-12)


def plant_acceleration(X, Xd, F, F_d=None):
    """Xddot of the exact (nominal) plant under task force F, through the actuators."""
    return pv.forward_dynamics(P, X, Xd, pv.actuator_forces(P, X, F), F_d)


def test_ctc_linearises_the_exact_model():
    """On the exact model, CTC gives eddot = -Kd edot - Kp e (a second route: forward dynamics)."""
    X, Xd, ref = random_state(5)
    g = pc.CTCGains(kp=(400, 500, 600, 700), kd=(40, 45, 50, 55))
    c = pc.make_controller("ctc", P, g, batch=5)
    F = c.step(0.0, X, Xd, ref, 1e-3)
    eddot = ref.Xddot - plant_acceleration(X, Xd, F)
    e, edot = ref.X - X, ref.Xdot - Xd
    np.testing.assert_allclose(eddot, -np.array(g.kd) * edot - np.array(g.kp) * e,
                               rtol=1e-8, atol=1e-9)


def test_smc_sliding_dynamics_on_the_exact_model():
    """SMC makes M sdot + C s = -K sign(s) (sat(s / boundary) in the boundary layer)."""
    X, Xd, ref = random_state(6)
    for boundary in (0.0, 0.05):
        g = pc.SMCGains(lam=(10, 20, 30, 15), k=(5, 6, 7, 0.2), boundary=boundary)
        c = pc.make_controller("smc", P, g, batch=6)
        F = c.step(0.0, X, Xd, ref, 1e-3)
        e, edot = ref.X - X, ref.Xdot - Xd
        lam = np.array(g.lam)
        s = edot + lam * e
        sdot = ref.Xddot - plant_acceleration(X, Xd, F) + lam * edot
        M, C, _, _ = pv.dynamics_terms(P, X, Xd)
        sw = np.sign(s) if boundary == 0 else np.clip(s / boundary, -1, 1)
        lhs = np.einsum("bij,bj->bi", M, sdot) + np.einsum("bij,bj->bi", C, s)
        np.testing.assert_allclose(lhs, -np.array(g.k) * sw, atol=1e-9)
        np.testing.assert_allclose(c.diagnostics()["s"], s, rtol=1e-12)


def test_smc_boundary_layer_is_continuous_sign_is_not():
    ref = hold_reference(HOME)
    dX = np.array([[0.0, 0.0, 0.0, 1e-9]])
    jumps = {}
    for b in (0.0, 0.05):
        c = pc.make_controller("smc", P, pc.SMCGains(boundary=b))
        Fp = c.step(0.0, HOME + dX, np.zeros((1, 4)), ref, 1e-3)
        Fm = c.step(0.0, HOME - dX, np.zeros((1, 4)), ref, 1e-3)
        jumps[b] = np.abs(Fp - Fm)[0, 3]
    assert jumps[0.0] == pytest.approx(2 * pc.SMCGains().k[3], rel=1e-6)
    assert jumps[0.05] < 1e-6


def test_terminal_sliding_derivative_on_the_exact_model():
    """sdot by finite differences along the exact plant equals -beta (ks s + u_f) with
    beta = k2 g2 |edot|^(g2-1) (the nonsingular form derived in _aftsmco's docstring)."""
    X, Xd, ref = random_state(4)
    ref = pc.Reference(ref.X, ref.Xdot, np.zeros((4, 4)))  # constant-acceleration-free ref
    for name in ("tsm", "aftsmco"):
        c = pc.make_controller(name, P, batch=4)
        c.reset(X, Xd)  # dhat = 0 at this state: the check is of the surface law alone
        g = c.gains
        F = c.step(0.0, X, Xd, ref, 1e-3)
        u_f = c.diagnostics()["u_f"]
        np.testing.assert_allclose(c.diagnostics()["switching"],
                                   np.einsum("bij,bj->bi", pv.mass_matrix(P, X), u_f), rtol=1e-12)
        k1, g1, k2, g2, ks = (np.array(getattr(g, f)) for f in ("k1", "g1", "k2", "g2", "ks"))

        def surface(Xa, Xda, t, k1=k1, g1=g1, k2=k2, g2=g2):
            e = ref.X + ref.Xdot * t - Xa
            ed = ref.Xdot - Xda
            return (e + k1 * np.abs(e) ** g1 * np.sign(e)
                    + k2 * np.abs(ed) ** g2 * np.sign(ed))

        tau = pv.actuator_forces(P, X, F)
        h = 1e-6
        Xp, Xdp = rk4_step(P, X, Xd, tau, np.zeros((4, 4)), h)
        Xm, Xdm = rk4_step(P, X, Xd, tau, np.zeros((4, 4)), -h)
        sdot = (surface(Xp, Xdp, h) - surface(Xm, Xdm, -h)) / (2 * h)
        beta = k2 * g2 * np.abs(ref.Xdot - Xd) ** (g2 - 1)
        np.testing.assert_allclose(sdot, -beta * (ks * c.diagnostics()["s"] + u_f),
                                   rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("name", [n for n in NAMES  # PID, ADRC use no model in their step
                                  if pc.CONTROLLERS[n].FAMILY.uses_model])
def test_a_measured_pose_outside_the_workspace_raises_and_keeps_the_state(name):
    """WorkspaceError naming the scenario, as the model's own functions would; no state is
    advanced (a later step at a good pose equals that of an untouched twin)."""
    X, Xd, ref = random_state(2)
    c, twin = (pc.make_controller(name, P, batch=2) for _ in range(2))
    bad = X.copy()
    bad[1, 2] = 5.0  # far above the rails
    with pytest.raises(pv.WorkspaceError, match=r"batch index 1") as info:
        c.step(0.0, bad, Xd, ref, 1e-3)
    with pytest.raises(pv.WorkspaceError) as direct:
        pv.dynamics_terms(P, bad, Xd)
    assert str(info.value) == str(direct.value)
    np.testing.assert_array_equal(c.step(0.0, X, Xd, ref, 1e-3), twin.step(0.0, X, Xd, ref, 1e-3))
    assert internal_state(c).keys() == internal_state(twin).keys()
    for key, v in internal_state(twin).items():
        np.testing.assert_array_equal(internal_state(c)[key], v)


def test_returned_forces_and_diagnostics_are_never_overwritten():
    """Each step hands out new arrays: a caller may keep F and diagnostics across steps."""
    for name in NAMES:
        c = pc.make_controller(name, P)
        X, Xd, ref = random_state(1)
        F1 = c.step(0.0, X, Xd, ref, 1e-3)
        d1 = c.diagnostics()
        keep = F1.copy(), {k: v.copy() for k, v in d1.items()}
        c.step(1e-3, X + 1e-4, Xd, ref, 1e-3)
        np.testing.assert_array_equal(F1, keep[0])
        for k, v in d1.items():
            np.testing.assert_array_equal(v, keep[1][k])


# ---------------------------------------------------------------- batching and gain swaps

GAIN_SETS = {
    "pid": [pc.PIDGains(), pc.PIDGains(kp=5000.0, preload_gravity=False),
            pc.PIDGains(ki=(1e4, 2e4, 3e4, 100.0))],
    "smc": [pc.SMCGains(), pc.SMCGains(lam=40.0, boundary=0.01), pc.SMCGains(k=1.0)],
    "ctc": [pc.CTCGains(), pc.CTCGains(kp=100.0), pc.CTCGains(kd=(1, 2, 3, 4))],
    "tsm": [pc.TSMGains(), pc.TSMGains(phi=1e-3, g2=1.3), pc.TSMGains(k1=0.0, g1=1.9)],
    "tsmo": [pc.TSMOGains(), pc.TSMOGains(lambda_o=20.0), pc.TSMOGains(k_switch=0.5)],
    "aftsmco": [pc.AFTSMCOGains(), pc.AFTSMCOGains(lambda_o=(20, 30, 40, 50), gamma=1e5),
                pc.AFTSMCOGains(fuzzy_range=1e-3, theta0=1.0, theta_max=3.0)],
    "sta": [pc.STAGains(), pc.STAGains(lam=40.0, k2=(100.0, 200.0, 300.0, 4.0)),
            pc.STAGains(k1=1.0)],
    "adrc": [pc.ADRCGains(), pc.ADRCGains(wc=(10.0, 20.0, 30.0, 40.0)), pc.ADRCGains(wo=300.0)],
}


@pytest.mark.parametrize("name", NAMES)
def test_batch_equals_single_controllers(name):
    gains = GAIN_SETS[name]
    rng = np.random.default_rng(11)
    X0, Xd0, _ = random_state(3, rng)
    batched = pc.make_controller(name, P, gains, batch=3)
    singles = [pc.make_controller(name, P, g, batch=1) for g in gains]
    batched.reset(X0, Xd0)
    for i, c in enumerate(singles):
        c.reset(X0[i:i + 1], Xd0[i:i + 1])
    for k in range(5):
        X, Xd, ref = random_state(3, rng)
        F = batched.step(k * 1e-3, X, Xd, ref, 1e-3)
        F_app = 0.9 * F  # as if saturated: the observers must follow what was applied
        batched.applied(F_app)
        for i, c in enumerate(singles):
            sl = slice(i, i + 1)
            Fi = c.step(k * 1e-3, X[sl], Xd[sl], pc.Reference(ref.X[sl], ref.Xdot[sl],
                                                             ref.Xddot[sl]), 1e-3)
            c.applied(F_app[sl])
            np.testing.assert_allclose(F[sl], Fi, rtol=1e-12, atol=1e-12)
            for key, v in c.diagnostics().items():
                np.testing.assert_allclose(batched.diagnostics()[key][sl], v, atol=1e-12)


def internal_state(c) -> dict[str, np.ndarray]:
    out = {}
    if hasattr(c, "integral"):
        out["integral"] = c.integral.copy()
    if getattr(c, "observer", None) is not None:
        out["dhat"] = c.dhat.copy()
    if getattr(c, "theta", None) is not None:
        out["theta"] = c.theta.copy()
    for name in ("v", "z"):  # the STA's integral term, the ESO's state
        if isinstance(getattr(c, name, None), np.ndarray):
            out[name] = getattr(c, name).copy()
    return out


@pytest.mark.parametrize("name", NAMES)
def test_set_gains_keeps_state_and_swaps_whole(name):
    new = GAIN_SETS[name][1]
    c = pc.make_controller(name, P)
    rng = np.random.default_rng(3)
    for k in range(20):
        X, Xd, ref = random_state(1, rng)
        c.applied(c.step(k * 1e-3, X, Xd, ref, 1e-3))
    before = internal_state(c)
    c.set_gains(new)
    assert c.gains is new
    after = internal_state(c)
    assert before.keys() == after.keys()
    for key in before:
        np.testing.assert_allclose(after[key], before[key], rtol=1e-12, atol=1e-12)
    # the next step uses every new gain: same as a fresh controller given the same state
    X, Xd, ref = random_state(1, rng)
    F = c.step(1.0, X, Xd, ref, 1e-3)
    assert np.all(np.isfinite(F))
    # a failing swap (wrong count) leaves the old gains in place, never half of them
    with pytest.raises(ValueError):
        c.set_gains([new, new])
    assert c.gains is new and all(v.shape[0] == 1 for v in c._g.values())


def test_set_gains_next_force_uses_new_gains():
    """After a swap, PID's next force is Kp' e + I + Ki' e dt + Kd' edot with the kept I."""
    c = pc.make_controller("pid", P)
    X, Xd, ref = random_state(1)
    c.step(0.0, X, Xd, ref, 1e-3)
    integral = c.integral.copy()
    g = pc.PIDGains(kp=1.0, ki=2.0, kd=3.0)
    c.set_gains(g)
    F = c.step(0.0, X, Xd, ref, 1e-3)
    e, edot = ref.X - X, ref.Xdot - Xd
    np.testing.assert_allclose(F, 1.0 * e + integral + 2.0 * e * 1e-3 + 3.0 * edot, rtol=1e-12)


# ---------------------------------------------------------------- closed loops (exact model)

OFFSET = np.array([1e-3, -1e-3, 1e-3, 5e-3])


@pytest.mark.parametrize("name", NAMES)
def test_closed_loop_converges_from_1mm_offset(name):
    c = pc.make_controller(name, P)
    t, X, e, F, _ = closed_loop(c, P, lambda t: hold_reference(HOME), HOME + OFFSET, 1.5)
    final = np.abs(e[t > 1.3, 0]).max(axis=0)
    if name == "smc":
        # discrete sign switching leaves s in a band |s| <= K dt / m, so |e| <= K dt / (m lam)
        g = c.gains
        band = np.array(g.k) * 1e-3 / np.array(_defaults.M_HOME_DIAG) / np.array(g.lam)
        assert np.all(final < 1.5 * band), (final, band)
        assert np.all(final < 0.3 * np.abs(OFFSET))
    else:
        assert np.all(final < 1e-5), final


@pytest.mark.parametrize("name", NAMES)
def test_default_gains_track_experiment_1(name):
    """The circle of Experiment 1 from its offset start: sub-mm (sub-mrad) after 1 s."""
    c = pc.make_controller(name, P)
    off = np.array([1e-3, -1e-3, 0.0, 0.01])
    t, X, e, F, _ = closed_loop(c, P, circle_reference, circle_reference(0).X + off, 2.0)
    worst = np.abs(e[t >= 1.0, 0]).max(axis=0)
    assert np.all(worst < 1e-3), worst
    tau = np.array([pv.actuator_forces(P, X[k], F[k]) for k in range(0, len(t), 50)])
    assert np.abs(tau).max() < P.force_limit
