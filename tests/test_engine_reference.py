"""The engine against its stored reference (tests/data/engine_reference.npz, made with the
Python-stepped loop before the compiled one; see tests/data/make_engine_reference.py).

Pose histories within 1e-9 m / rad for every controller and trajectory; for the controllers
that switch with a discontinuous sign(s) (a switching decision can flip on a rounding and
the trajectories then part by the chattering amplitude), the metrics within 1e-3 relative.

AFTSMCO's closed loop amplifies roundings too (its fuzzy switching term chatters): the
engine the reference was made with, its plant masses changed by 1e-15 relative, parted from
its own reference by 4e-8 to 1.9e-7 m, its chattering metric by up to 4e-3 relative. Any
change of the arithmetic's order (the closed-form dynamics of ``model._kernels.mass_one``
and ``cv_one`` is one) moves it as much, and which perturbation moves it how far is a draw
(1e-15 may part it by 8e-9 m, 3e-15 by 1.9e-7 m). Its bound is therefore measured, not
fixed: the distance to the reference may be at most MARGIN times the largest distance
between today's run and its runs with the masses changed by EPSILONS (and never less than
the fixed bounds).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"
_spec = importlib.util.spec_from_file_location("make_engine_reference",
                                               DATA / "make_engine_reference.py")
ref_maker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref_maker)

REF = np.load(DATA / "engine_reference.npz")
META = json.loads(str(REF["meta"]))
SIGN = {"smc", "smc_robust", "tsm", "tsmo"}
"""Variants whose switching term is a discontinuous sign(s)."""
SENSITIVE = {"aftsmco"}
"""Variants held to their measured sensitivity (module docstring)."""
MARGIN = 10.0
EPSILONS = (1e-15, -1e-15, 3e-15, 1e-14)


def _variant(name: str):
    return {v.name: v for v in ref_maker.default_variants()}[name]


def _perturbed(plants, eps: float):  # noqa: ANN001, ANN202
    """The plant(s) with every mass eps relative heavier."""
    def one(p):  # noqa: ANN001, ANN202
        return dataclasses.replace(p, mass_mismatch=p.mass_mismatch + eps)
    return [one(p) for p in plants] if isinstance(plants, list) else one(plants)


def _check(key: str, arrays: dict, meta: list, sign: bool, spread=None) -> None:  # noqa: ANN001
    """Compare a run with the reference; spread: the (arrays, meta) of the same run on the
    perturbed plants, for a SENSITIVE variant."""
    metrics, stops, n = META[key]
    assert meta[2] == n, f"{key}: {meta[2]} steps, reference {n}"
    assert [None if s is None else [s[0], pytest.approx(s[1], abs=2e-3 if sign else 1e-12)]
            for s in meta[1]] == stops, key
    for b, (got, want) in enumerate(zip(meta[0], metrics, strict=True)):
        for field, w in want.items():
            rtol = 1e-3 if sign else 1e-7
            if spread is not None:
                rtol = max(rtol, MARGIN * max(abs(m[0][b][field] - got[field])
                                              for _, m in spread) / abs(w))
            np.testing.assert_allclose(got[field], w, rtol=rtol, atol=1e-12,
                                       err_msg=f"{key}: {field}")
    if not sign:
        for name in ("X", "Xdot"):
            tol = 1e-9 if name == "X" else 1e-6
            if spread is not None:
                tol = max(tol, MARGIN * max(np.abs(a[name] - arrays[name]).max()
                                            for a, _ in spread))
            np.testing.assert_allclose(arrays[name], REF[f"{key}/{name}"], rtol=0, atol=tol,
                                       err_msg=f"{key}: {name}")


def _run_and_check(variant: str, trajectory: str, duration: float, plants, key: str) -> None:  # noqa: ANN001
    v = _variant(variant)
    arrays, meta = ref_maker.run(v, trajectory, duration, plants)
    spread = ([ref_maker.run(v, trajectory, duration, _perturbed(plants, eps))
               for eps in EPSILONS] if variant in SENSITIVE else None)
    _check(key, arrays, meta, variant in SIGN, spread)


@pytest.mark.parametrize("trajectory", sorted(ref_maker.TRAJECTORIES))
@pytest.mark.parametrize("variant", ["pid", "smc", "smc_robust", "smc_bl", "aftsmco", "tsm",
                                     "tsmo", "ctc"])
def test_single_run_equals_reference(variant: str, trajectory: str) -> None:
    _run_and_check(variant, trajectory, ref_maker.TRAJECTORIES[trajectory],
                   ref_maker.PlantConfig(payload=1.0), f"{variant}/{trajectory}")


@pytest.mark.parametrize("variant", ref_maker.BATCH_CONTROLLERS)
def test_batch_run_equals_reference(variant: str) -> None:
    _run_and_check(variant, "experiment1", 3.0, list(ref_maker.BATCH_PLANTS),
                   f"batch/{variant}/experiment1")
