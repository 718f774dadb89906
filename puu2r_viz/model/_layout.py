"""Layout of the flat parameter vector the compiled kernels read (index of each quantity)."""

# Index of each quantity in the flat parameter vector handed to the numba kernels.
P_W, P_L, P_E, P_R, P_S, P_QMIN, P_QMAX, P_M1, P_IZZ, P_M2, P_M3, P_M4, P_G = range(13)
N_PARAMS = 13
