"""Helpers shared by the controllers: input checks, kernel gain packing, workspace errors."""

from __future__ import annotations

import numpy as np

from ..model import MechanismParams, dynamics_terms, raise_on_status
from ._base import Array, Reference

_INPUT_NAMES = ("X", "Xdot", "ref.X", "ref.Xdot", "ref.Xddot")


def nominal_terms(nominal: MechanismParams, X: Array, Xdot: Array) -> tuple[Array, Array, Array]:
    """M^ (B, 4, 4), C^ (B, 4, 4), G^ (B, 4) of the NOMINAL model (for resets; the steps
    evaluate the model inside their kernels)."""
    M, C, G, _ = dynamics_terms(nominal, X, Xdot)
    return M, C, G


def as_inputs(batch: int, X: Array, Xdot: Array, ref: Reference
              ) -> tuple[Array, Array, Array, Array, Array]:
    """X, Xdot, ref.X, ref.Xdot, ref.Xddot as C-contiguous float64 (batch, 4) arrays (no copy
    when they already are, so the kernels see one layout); ValueError on a wrong shape."""
    arrays = (np.ascontiguousarray(X, dtype=np.float64),
              np.ascontiguousarray(Xdot, dtype=np.float64),
              np.ascontiguousarray(ref.X, dtype=np.float64),
              np.ascontiguousarray(ref.Xdot, dtype=np.float64),
              np.ascontiguousarray(ref.Xddot, dtype=np.float64))
    shape = (batch, 4)
    for name, a, given in zip(_INPUT_NAMES, arrays, (X, Xdot, ref.X, ref.Xdot, ref.Xddot),
                              strict=True):
        if a.shape != shape:
            raise ValueError(f"{name}: expected shape ({batch}, 4), got {np.shape(given)}")
    return arrays


def raise_if_outside(nominal: MechanismParams, X: Array, result: tuple[int, int, float]) -> None:
    """Raise WorkspaceError if a model kernel reported scenario ``result[0] >= 0`` outside."""
    bad, status, detail = result
    if bad < 0:
        return
    st, de = np.zeros(len(X), dtype=np.int64), np.zeros(len(X))
    st[bad], de[bad] = status, detail
    raise_on_status(nominal, st, de, X)
