"""Controllers by name: the simulator, the compare mode and the sweeps pick them here."""

from __future__ import annotations

from collections.abc import Sequence

from ..model import MechanismParams
from ._adrc import ADRC
from ._aftsmco import AFTSMCO, TSM, TSMO
from ._base import Controller, Gains
from ._ctc import CTC
from ._pid import PID
from ._smc import SMC
from ._sta import STA

CONTROLLERS: dict[str, type[Controller]] = {
    c.name: c for c in (PID, SMC, CTC, TSM, TSMO, AFTSMCO, STA, ADRC)}
"""Every controller class by its lower-case name."""


def make_controller(name: str, nominal: MechanismParams,
                    gains: Gains | Sequence[Gains] | None = None, batch: int = 1) -> Controller:
    """The controller called ``name`` (case-insensitive) on the nominal model.

    Args:
        name: one of ``CONTROLLERS`` (pid, smc, ctc, tsm, tsmo, aftsmco, sta, adrc), a preset of
            ``PRESETS`` (e.g. smc_robust: its family with its gains unless ``gains`` is given),
            or a user controller ``path/to/file.py:ClassName`` / ``module.name:ClassName``.
        nominal: the model the controller believes in.
        gains: one gain set, B of them, or None for the defaults.
        batch: number B of scenarios stepped together.
    Raises:
        ValueError: unknown name (the message lists the known ones).
    """
    if ":" in name:  # a user controller (loaded and registered once)
        from ._user import load_controller
        cls = load_controller(name)
    else:
        key = name.strip().lower()
        if key not in CONTROLLERS:
            from ._presets import PRESETS
            if key in PRESETS:  # a named gain preset: its family, its gains unless given
                p = PRESETS[key]
                return CONTROLLERS[p.controller](nominal, p.gains if gains is None else gains,
                                                 batch)
            raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}; "
                             f"presets: {', '.join(k for k in PRESETS if k not in CONTROLLERS)}")
        cls = CONTROLLERS[key]
    if cls.__module__.startswith("puu2r_viz."):
        return cls(nominal, gains, batch)
    from ._user import construct
    return construct(cls, nominal, gains, batch)
