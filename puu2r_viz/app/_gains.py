"""The runner's gain book (per controller id, the gains in use), its controller, preset, gain
and compare-mode commands, and the preset a run configuration (``--config best.toml``) makes.

The names are ``puu2r_viz.control.PRESETS``'s (plus the runner's own, a configuration's
``best``), the same as ``run --controller`` and ``[run] controller``, resolved by
``control.get_preset``: a controller id switches to that family keeping the gains in use for
it (its defaults until changed), a named preset (``smc_robust``, a loaded ``best``) switches
to its family with the preset's gains.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..control import (
    CONTROLLERS,
    Controller,
    Gains,
    Preset,
    get_preset,
    known_presets,
    make_controller,
)
from ..model import MechanismParams
from ._runstate import RunState
from ._scenarios import Scenario, Scenarios

COMPARE_CONTROLLERS: tuple[str, ...] = ("pid", "smc", "aftsmco")
"""The controllers compare mode runs side by side by default (the paper's comparison); the
person picks others with ``set_compare_controllers``."""


def check_name(name: str) -> str:
    """A controller id of the registry (case and spaces ignored); ValueError otherwise."""
    key = name.strip().lower()
    if key not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")
    return key


def resolve_choice(name: str, presets: Mapping[str, Preset] | None = None
                   ) -> tuple[str, str, Gains | None]:
    """(preset name, family id, gains to load or None) of a menu choice: a controller id
    keeps the gains in use (None), a named preset brings its gains.

    Args:
        name: a controller id or a preset of ``presets`` (default ``known_presets()``).
    Raises:
        ValueError: neither a controller id nor a preset (the message lists them), or a
            controller the app's registry does not hold.
    """
    pr = get_preset(name, presets=presets)
    if pr.controller not in CONTROLLERS:
        raise ValueError(f"controller {pr.controller!r} of {name!r} is not in the app's "
                         f"registry; known: {', '.join(CONTROLLERS)}")
    return pr.name, pr.controller, None if pr.is_family else pr.gains


class GainBook:
    """Per controller id, the gains in use (defaults unless replaced), type-checked, and the
    presets the menu offers (``known_presets()`` plus ``presets``, e.g. a config's ``best``)."""

    def __init__(self, params: MechanismParams, gains: Mapping[str, Gains] | None = None,
                 presets: Mapping[str, Preset] | None = None):
        self.params = params
        self.presets: dict[str, Preset] = {**known_presets(), **(presets or {})}
        self._gains: dict[str, Gains] = {n: c.gains_type() for n, c in CONTROLLERS.items()}
        for name, g in (gains or {}).items():
            self.check(name, g)
            self._gains[name] = g

    @staticmethod
    def check(name: str, gains: Gains) -> None:
        cls = CONTROLLERS[check_name(name)]
        if not isinstance(gains, cls.gains_type):
            raise TypeError(f"{name}: expected {cls.gains_type.__name__}, "
                            f"got {type(gains).__name__}")

    def __getitem__(self, name: str) -> Gains:
        return self._gains[check_name(name)]

    def __setitem__(self, name: str, gains: Gains) -> None:
        self.check(name, gains)
        self._gains[check_name(name)] = gains

    def choose(self, name: str) -> tuple[str, str]:
        """(preset name, family id) of a controller id or preset; a named preset's gains
        replace the family's here (ValueError for an unknown name)."""
        key, family, gains = resolve_choice(name, self.presets)
        if gains is not None:
            self[family] = gains
        return key, family

    def controller(self, name: str) -> Controller:
        """A new controller ``name`` on the nominal model with its gains in use."""
        return make_controller(name, self.params, self[name])

    def to_dict(self) -> dict[str, Any]:
        return {n: g.to_dict() for n, g in self._gains.items()}


class ControllerCommands:
    """The controller, gain and compare commands of ``SimulationRunner`` (mixed into it: they
    use its lock, scenarios, gain book and run state, and land between two control steps)."""

    _lock: threading.RLock
    _sc: Scenarios
    _book: GainBook
    _run: RunState
    _controller: str
    _preset: str
    _compare: bool
    _compare_set: tuple[str, ...]
    _new_scenario: Callable[[str], Scenario]

    @property
    def controller(self) -> str:
        """The primary controller's family id."""
        return self._controller

    @property
    def preset(self) -> str:
        """The menu's name of what runs: the preset last chosen while the gains in use are
        still its gains, else the family id."""
        with self._lock:
            pr = self._book.presets.get(self._preset)
            if (pr is not None and pr.controller == self._controller
                    and self._book[self._controller] == pr.gains):
                return pr.name
            return self._controller

    @property
    def presets(self) -> Mapping[str, Preset]:
        """Every preset the menu offers, by name."""
        return self._book.presets

    def preset_names(self) -> list[str]:
        """Every name ``set_controller`` takes: each family id followed by its presets."""
        names = []
        for fam in CONTROLLERS:
            names += [fam] + [n for n, p in self._book.presets.items()
                              if p.controller == fam and n != fam]
        return names

    def set_controller(self, name: str) -> None:
        """Switch the primary controller mid-run; the run goes on from the current state.

        ``name`` is a controller id (its gains in use are kept) or a preset of ``presets``
        (its family, with the preset's gains). The running family is kept as it is (its
        state too): its id changes nothing, its presets only the gains, like a slider. In
        compare mode a controller of the compared set becomes the primary one; another one
        joins the comparison, which restarts at t = 0.

        Raises:
            ValueError: an unknown name (nothing changed).
        """
        key, family, gains = resolve_choice(name, self._book.presets)
        with self._lock:
            if gains is not None:
                self._book.check(family, gains)
                self._sc.set_gains(family, gains)  # the scenarios running it, if any
                self._book[family] = gains
            if family != self._controller:
                self._switch(family)
            self._preset = key

    def _switch(self, name: str) -> None:
        if self._compare:
            names = self._sc.names()
            if name in names:
                self._sc.items.insert(0, self._sc.items.pop(names.index(name)))
            else:
                self._controller = name
                self._build_compare()
                return
        else:
            self._sc.primary.sim.set_controller(self._book.controller(name))
            self._sc.primary.name = name
        self._controller = name

    def gains(self, name: str | None = None) -> Gains:
        """The gains in use for a controller (default: the primary one)."""
        with self._lock:
            return self._book[name or self._controller]

    def default_gains(self, name: str | None = None) -> Gains:
        return CONTROLLERS[check_name(name or self._controller)].gains_type()

    def set_gains(self, gains: Gains, name: str | None = None) -> None:
        """Replace a controller's gains whole; every scenario running it takes them at its
        next control step (its internal state is kept)."""
        name = check_name(name or self._controller)
        self._book.check(name, gains)
        with self._lock:
            self._sc.set_gains(name, gains)
            self._book[name] = gains

    def reset_gains(self, name: str | None = None) -> Gains:
        """Back to the controller's default gains; returns them."""
        g = self.default_gains(name)
        self.set_gains(g, name)
        return g

    def running_gains(self, name: str | None = None) -> Gains | list[Gains]:
        """The gains the running controller object holds (for checks)."""
        name = check_name(name or self._controller)
        with self._lock:
            for sc in self._sc.items:
                if sc.name == name:
                    return sc.sim.controller.gains
        raise KeyError(f"no scenario runs {name}")

    @property
    def compare(self) -> bool:
        return self._compare

    def set_compare(self, on: bool) -> None:
        """Compare mode: the picked controllers (``compare_controllers``, plus the primary
        one) side by side on the same reference and disturbance, restarted together at
        t = 0. Off: the primary scenario goes on alone."""
        with self._lock:
            if bool(on) == self._compare:
                return
            self._compare = bool(on)
            if on:
                self._build_compare()
            else:
                self._sc.items = self._sc.items[:1]
                self._controller = self._sc.primary.name

    @property
    def compare_controllers(self) -> tuple[str, ...]:
        """The controllers compare mode runs beside the primary one (registry ids)."""
        return self._compare_set

    def set_compare_controllers(self, names: Sequence[str]) -> None:
        """Pick the controllers compare mode runs (the primary one always runs too); in
        compare mode the comparison restarts at t = 0 with them.

        Raises:
            ValueError: an unknown controller id (nothing changed).
        """
        picked = tuple(dict.fromkeys(check_name(n) for n in names))
        with self._lock:
            if picked == self._compare_set:
                return
            self._compare_set = picked
            if self._compare:
                self._build_compare()

    def _build_compare(self) -> None:
        names = [self._controller] + [n for n in self._compare_set if n != self._controller]
        self._sc.items = [self._new_scenario(n) for n in names]
        self._run.reset()


def replace_gain(gains: Gains, field_name: str, axis: int | None, value: float) -> Gains:
    """A new gain set with one field (one axis of it, or the scalar) replaced; validated by
    the dataclass (ValueError naming the field when invalid)."""
    old = getattr(gains, field_name)
    if isinstance(old, tuple):
        new: Any = list(old)
        if axis is None:
            new = [float(value)] * len(old)
        else:
            new[axis] = float(value)
        new = tuple(new)
    elif isinstance(old, bool):
        new = bool(value)
    else:
        new = float(value)
    return dataclasses.replace(gains, **{field_name: new})


__all__ = ["COMPARE_CONTROLLERS", "ControllerCommands", "GainBook", "check_name", "replace_gain",
           "resolve_choice"]
