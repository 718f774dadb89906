"""Named gain presets: a name -> a controller family and its gains, in one place.

Every controller id (pid, smc, ...) is a preset of its default gains. The named variants
that the reproduction and the app compare are defined here, with the reasons for their
numbers; a tuned ``best.toml`` can be registered under a name (``load_preset``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ._base import Gains
from ._defaults import M_HOME_DIAG

# SMC switching gains (N, N, N, N m). Disturbance alone: its amplitude (5 N, 0.2 N m) plus
# 10 %. Disturbance plus a 1 kg payload: its weight (9.81 N on z) and its inertial force in
# Experiment 2 (R w^2 = 7.9 m/s^2 on x, y; h w^2 = 1.6 m/s^2 on z) added, plus 20 %.
SMC_K_DISTURBANCE = (5.5, 5.5, 5.5, 0.22)
SMC_K_DOMINANT = (16.0, 16.0, 20.0, 0.25)
# Boundary layer of smc_bl (m/s, rad/s): twice the discrete switching band K dt / m of
# smc_robust (4.7e-3 m/s on x, y, z; 1.3e-2 rad/s on alpha), or it would not smooth anything.
SMC_BOUNDARY = (1e-2, 1e-2, 1e-2, 2.5e-2)


def sized_switching(k_force: tuple[float, ...]) -> tuple[float, float, float, float]:
    """A terminal-family switching gain (m/s^2, rad/s^2) equal to the SMC force gain
    ``k_force`` (N, N m) divided by the nominal inertia at home (the family scales by M^)."""
    return tuple(float(f"{k / m:.4g}") for k, m in zip(k_force, M_HOME_DIAG, strict=True))  # type: ignore[return-value]


@dataclass(frozen=True)
class Preset:
    """A named gain set.

    Attributes:
        name: the preset's id (lower case). controller: the controller family id.
        gains: the family's gains dataclass. doc: one line for people.
    """

    name: str
    controller: str
    gains: Gains
    doc: str = ""


PRESETS: dict[str, Preset] = {}
"""Every preset by name; the built-ins are registered on import."""


def register_preset(name: str, controller: str, gains: Gains | None = None,
                    doc: str = "") -> Preset:
    """Register (or replace) preset ``name`` = ``controller`` with ``gains`` (default: its
    defaults). A family id cannot be redefined, and the gains must be the family's type."""
    from ._registry import CONTROLLERS
    key, fam = name.strip().lower(), controller.strip().lower()
    if fam not in CONTROLLERS:
        raise ValueError(f"preset {name!r}: unknown controller {controller!r}; "
                         f"known: {', '.join(CONTROLLERS)}")
    if key in CONTROLLERS and key != fam:
        raise ValueError(f"preset {name!r}: a controller id names its own defaults")
    if key in CONTROLLERS and key in PRESETS and gains is not None:
        raise ValueError(f"preset {name!r}: the defaults of a controller cannot be replaced")
    gtype = CONTROLLERS[fam].gains_type
    g = gains if gains is not None else gtype()
    if not isinstance(g, gtype):
        raise ValueError(f"preset {name!r}: expected {gtype.__name__}, got {type(g).__name__}")
    if not key or not all(c.isalnum() or c in "_-." for c in key):
        raise ValueError(f"preset {name!r}: use letters, digits, '_', '-', '.'")
    PRESETS[key] = Preset(key, fam, g, doc or f"{fam} gains")
    return PRESETS[key]


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (case-insensitive); ValueError listing the known ones."""
    key = name.strip().lower()
    if key not in PRESETS:
        raise ValueError(f"unknown controller or preset {name!r}; known: "
                         f"{', '.join(PRESETS)}")
    return PRESETS[key]


def load_preset(path: str | Path, name: str | None = None) -> Preset:
    """Register the gains of a run configuration (e.g. a tuning's ``best.toml``) as a preset.

    The file's ``[run] controller`` names the family (or a preset of it) and its
    ``[gains.<controller>]`` the gains; ``name`` defaults to the file's stem. Raises
    ``ConfigError`` (a ValueError) with the file's name on a malformed file.
    """
    from ..config import load_config
    cfg = load_config(path)
    fam, gains = cfg.resolve_controller()
    return register_preset(name or Path(path).stem, fam, gains, f"{fam} gains from {path}")


def _builtins() -> None:
    from ._registry import CONTROLLERS
    from ._smc import SMCGains
    for c in CONTROLLERS.values():
        register_preset(c.name, c.name, None, f"{c.label}, default gains")
    smc = SMCGains()
    register_preset("smc_disturbance", "smc", dataclasses.replace(smc, k=SMC_K_DISTURBANCE),
                    "SMC, switching gain sized for the disturbance alone")
    register_preset("smc_robust", "smc", dataclasses.replace(smc, k=SMC_K_DOMINANT),
                    "SMC, switching gain dominating disturbance plus a 1 kg payload")
    register_preset("smc_bl", "smc", dataclasses.replace(smc, k=SMC_K_DOMINANT,
                                                         boundary=SMC_BOUNDARY),
                    "smc_robust with a boundary layer twice its switching band")
    aft = CONTROLLERS["aftsmco"].gains_type
    register_preset("aftsmco_no_ks", "aftsmco", aft(ks=(0.0,) * 4),
                    "AFTSMCO without the linear reaching term ks s (MECHANISM.md's form)")
    tsm, tsmo = CONTROLLERS["tsm"].gains_type, CONTROLLERS["tsmo"].gains_type
    k_sized = sized_switching(SMC_K_DOMINANT)
    register_preset("tsm_sized", "tsm", tsm(k_switch=k_sized),
                    "TSM ablation, switching gain sized like smc_robust (K / M^)")
    register_preset("tsmo_sized", "tsmo", tsmo(k_switch=k_sized),
                    "TSMO ablation, switching gain sized like smc_robust (K / M^)")


_builtins()
