"""Default gains of every controller, in one place, derived from closed-loop bandwidths.

Force-level gains (PID, the SMC switching gain) are scaled per axis by the diagonal of the
nominal mass matrix at home, M^(X0) ~ diag(3.48, 3.23, 3.45, 0.0199) (kg, kg, kg, kg m^2):
the alpha axis is ~170 times lighter, so the same bandwidth needs ~170 times smaller
gains. Gains that act through M^ (CTC, the terminal sliding family, the observer) are
acceleration-level and need no such scaling; they differ per axis only through units
(m against rad). These are the ideal-case starting points; the final tuning to equal
ideal-case errors is done with the simulator (edit the numbers here).
"""

from __future__ import annotations

import math

from ._base import Axis

M_HOME_DIAG: Axis = (3.48, 3.23, 3.45, 0.0199)
"""Diagonal of the nominal task mass matrix at home (kg, kg, kg, kg m^2); checked by a test."""


def _per_axis(f) -> Axis:  # type: ignore[no-untyped-def]
    """f(m) for each axis' nominal inertia m, rounded to 3 significant digits."""
    return tuple(float(f"{f(m):.3g}") for m in M_HOME_DIAG)  # type: ignore[return-value]


# PID: a triple closed-loop pole at -W_PID per axis, (s + w)^3 = s^3 + 3w s^2 + 3w^2 s + w^3.
W_PID = 30.0  # rad/s
PID_KP = _per_axis(lambda m: 3 * m * W_PID**2)
PID_KI = _per_axis(lambda m: m * W_PID**3)
PID_KD = _per_axis(lambda m: 3 * m * W_PID)

# CTC: critically damped error dynamics e'' + Kd e' + Kp e = 0 at W_CTC.
W_CTC = 30.0  # rad/s
CTC_KP: Axis = (W_CTC**2,) * 4
CTC_KD: Axis = (2 * W_CTC,) * 4

# SMC: sliding surface pole Lambda; switching gain K = m * acceleration margin.
SMC_LAM: Axis = (20.0,) * 4
SMC_K_ACC: Axis = (5.0, 5.0, 5.0, 10.0)  # m/s^2, rad/s^2
SMC_K: Axis = tuple(float(f"{m * a:.3g}") for m, a in zip(M_HOME_DIAG, SMC_K_ACC, strict=True))  # type: ignore[assignment]

# Terminal sliding family (TSM, TSMO, AFTSMCO): surface, reaching, switching.
TSM_K1: Axis = (100.0,) * 4       # 1/m (1/rad): the fast term k1 sig(e)^g1 equals e at 1 cm
TSM_G1: Axis = (2.0,) * 4
TSM_K2: Axis = (0.05,) * 4        # s^g2 m^(1-g2)
TSM_G2: Axis = (1.5,) * 4
TSM_KS: Axis = (400.0,) * 4       # 1/s^2, linear reaching term
TSM_K_SWITCH: Axis = (2.0,) * 4   # m/s^2 (rad/s^2), fixed switching gain of TSM/TSMO
TSM_PHI: Axis = (0.0,) * 4        # 0: sign(s); > 0: tanh(s / phi)

# Nonlinear disturbance observer: L ~ lambda_o I.
OBS_LAMBDA: Axis = (50.0,) * 4    # 1/s

# Adaptive fuzzy switching gain (acceleration units, acting on the s dynamics).
FUZZY_RANGE: Axis = (2e-4,) * 4               # m (rad): centres spread over +-range
FUZZY_THETA0: Axis = (5.0,) * 4                # u_f at s = +-range initially (m/s^2, rad/s^2)
FUZZY_THETA_MAX: Axis = (20.0,) * 4            # projection bound |theta_j| <= theta_max
FUZZY_GAMMA: Axis = (1e4,) * 4                 # adaptation rate (m/s^2 per m s)

# Super-twisting SMC (STA): the SMC's surface s = edot + Lambda e; the gains from the bound
# L on the rate of change of the matched perturbation in the s dynamics (acceleration per
# second): the paper's disturbance, amplitude A at F_D = 1 Hz, scaled by M^, times a margin
# of 3 for the unknown payload, L = 3 (A / m) 2 pi F_D. Levant's k1 = 1.5 sqrt(L) and
# Moreno & Osorio's condition (delta1 = 0, delta2 = L) k2 > 3 L + 2 L^2 / k1^2, with 10 %
# margin; then in force by M^. At 1 ms the discrete STA's |s| stays O(k2 dt^2) ~ 1e-4 m/s.
STA_LAM: Axis = SMC_LAM
F_D = 1.0  # Hz
STA_DIST: Axis = (5.0, 5.0, 5.0, 0.2)  # N, N m: the paper's F_d amplitudes
STA_L: Axis = tuple(float(f"{3 * a / m * 2 * math.pi * F_D:.3g}")  # type: ignore[assignment]
                    for a, m in zip(STA_DIST, M_HOME_DIAG, strict=True))
STA_K1: Axis = tuple(float(f"{m * 1.5 * L**0.5:.3g}")  # type: ignore[assignment]
                     for m, L in zip(M_HOME_DIAG, STA_L, strict=True))
STA_K2: Axis = tuple(float(f"{m * 1.1 * (3 * L + 2 * L**2 / (1.5 * L**0.5) ** 2):.3g}")  # type: ignore[assignment]
                     for m, L in zip(M_HOME_DIAG, STA_L, strict=True))

# Linear ADRC: controller bandwidth W_ADRC_C as PID's and CTC's, observer bandwidth 5 times
# faster (Gao 2003: 3 to 10 times), W_ADRC_O dt = 0.15 at 1 ms (the Euler ESO needs < 1).
W_ADRC_C = 30.0   # rad/s
W_ADRC_O = 150.0  # rad/s
ADRC_WC: Axis = (W_ADRC_C,) * 4
ADRC_WO: Axis = (W_ADRC_O,) * 4
