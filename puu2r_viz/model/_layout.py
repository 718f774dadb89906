"""Layout of the flat parameter vector the compiled kernels read (index of each quantity)."""

# Index of each quantity in the flat parameter vector handed to the numba kernels.
P_W, P_L, P_E, P_R, P_S, P_QMIN, P_QMAX, P_M1, P_IZZ, P_M2, P_M3, P_M4, P_G = range(13)

# The mechanism's layout (``_layouts.Layout``): one block of CHAIN_STRIDE entries per chain,
# chain i's at P_CHAINS + CHAIN_STRIDE * i, after the scalar entries above (so code that
# indexes P_* keeps working). Offsets inside a block:
C_RAIL = 0
"""Rail zero point c_i (3 entries, base frame, m)."""
C_DIR = 3
"""Rail unit direction u_i (3 entries)."""
C_ATTACH = 6
"""Upper U-joint centre relative to its R joint, B_i - R_bar (3 entries, base frame, m)."""
C_AXIS = 9
"""First U-joint axis a_i (3 entries, unit)."""
C_LEN = 12
"""Arm length L_i (m)."""
C_SIGMA = 13
"""Assembly-mode sign sigma_i of the IK root (+1 or -1)."""
C_SIDE = 14
"""Stroke side: +1 the slider works over q in [qmin, qmax], -1 over [-qmax, -qmin]."""
CHAIN_STRIDE = 15
P_CHAINS = 13
N_PARAMS = P_CHAINS + 4 * CHAIN_STRIDE

GEOMETRY_INDICES = (P_W, P_L, P_E, P_R, P_S, P_QMIN, P_QMAX, *range(P_CHAINS, N_PARAMS))
"""Every entry the kinematics read: the dimensions, the stroke and the layout."""
