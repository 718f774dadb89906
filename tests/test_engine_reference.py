"""The engine against its stored reference (tests/data/engine_reference.npz, made with the
Python-stepped loop before the compiled one; see tests/data/make_engine_reference.py).

Pose histories within 1e-9 m / rad for every controller and trajectory; for the controllers
that switch with a discontinuous sign(s) (a switching decision can flip on a rounding and
the trajectories then part by the chattering amplitude), the metrics within 1e-3 relative.
"""

from __future__ import annotations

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


def _variant(name: str):
    return {v.name: v for v in ref_maker.default_variants()}[name]


def _check(key: str, arrays: dict, meta: list, sign: bool) -> None:
    metrics, stops, n = META[key]
    assert meta[2] == n, f"{key}: {meta[2]} steps, reference {n}"
    assert [None if s is None else [s[0], pytest.approx(s[1], abs=2e-3 if sign else 1e-12)]
            for s in meta[1]] == stops, key
    for got, want in zip(meta[0], metrics, strict=True):
        for field, w in want.items():
            np.testing.assert_allclose(got[field], w, rtol=1e-3 if sign else 1e-7,
                                       atol=1e-12, err_msg=f"{key}: {field}")
    if not sign:
        for name in ("X", "Xdot"):
            tol = 1e-9 if name == "X" else 1e-6
            np.testing.assert_allclose(arrays[name], REF[f"{key}/{name}"], rtol=0, atol=tol,
                                       err_msg=f"{key}: {name}")


@pytest.mark.parametrize("trajectory", sorted(ref_maker.TRAJECTORIES))
@pytest.mark.parametrize("variant", ["pid", "smc", "smc_robust", "smc_bl", "aftsmco", "tsm",
                                     "tsmo", "ctc"])
def test_single_run_equals_reference(variant: str, trajectory: str) -> None:
    arrays, meta = ref_maker.run(_variant(variant), trajectory,
                                 ref_maker.TRAJECTORIES[trajectory],
                                 ref_maker.PlantConfig(payload=1.0))
    _check(f"{variant}/{trajectory}", arrays, meta, variant in SIGN)


@pytest.mark.parametrize("variant", ref_maker.BATCH_CONTROLLERS)
def test_batch_run_equals_reference(variant: str) -> None:
    arrays, meta = ref_maker.run(_variant(variant), "experiment1", 3.0,
                                 list(ref_maker.BATCH_PLANTS))
    _check(f"batch/{variant}/experiment1", arrays, meta, variant in SIGN)
