"""Status codes of a state, shared by the compiled kernels and Python (module-level ints,
so numba compiles them as constants).

0 is a valid state. Chain i = 0..3 (the paper's 1..4) reports ST_DISCRIMINANT + i when
its arm cannot reach the rail and ST_STROKE + i when its slider is beyond its stroke.
"""

ST_OK = 0
"""A valid state."""
ST_DISCRIMINANT = 1
"""1 + i: negative discriminant on chain i (the arm cannot reach its rail); 1..4."""
ST_STROKE = 5
"""5 + i: slider i beyond its stroke; 5..8."""
ST_STROKE_LAST = 8
"""The last stroke code."""
ST_SINGULAR = 99
"""The mass matrix or the Jacobian is not invertible."""
ST_NONFINITE_FORCE = 100
"""The controller gave a non-finite force (or J^-T F is not finite)."""
ST_DIVERGED = 101
"""The tracking error passed the run's limits."""
ST_MEASURED_OUTSIDE = 102
"""The measured pose is outside the workspace: the controller's model cannot be evaluated."""
ST_FK_FAILED = 103
"""The forward kinematics of the encoder readings did not converge (hardware plant)."""
ST_CONTROLLER = -1
"""The controller raised (Python path): every live scenario stops."""
