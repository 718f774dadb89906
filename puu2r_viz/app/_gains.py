"""The runner's gain book (per controller id, the gains in use) and its controller, gain and
compare-mode commands."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Mapping
from typing import Any

from ..control import CONTROLLERS, Controller, Gains, make_controller
from ..model import MechanismParams
from ._runstate import RunState
from ._scenarios import Scenario, Scenarios

COMPARE_CONTROLLERS: tuple[str, ...] = ("pid", "smc", "aftsmco")
"""The controllers compare mode runs side by side (the paper's comparison)."""


def check_name(name: str) -> str:
    """A controller id of the registry (case and spaces ignored); ValueError otherwise."""
    key = name.strip().lower()
    if key not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")
    return key


class GainBook:
    """Per controller id, the gains in use (defaults unless replaced), type-checked."""

    def __init__(self, params: MechanismParams, gains: Mapping[str, Gains] | None = None):
        self.params = params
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
    _compare: bool
    _new_scenario: Callable[[str], Scenario]

    @property
    def controller(self) -> str:
        return self._controller

    def controller_names(self) -> list[str]:
        """Every controller id of the registry."""
        return list(CONTROLLERS)

    def set_controller(self, name: str) -> None:
        """Switch the primary controller mid-run; the run goes on from the current state.

        In compare mode a controller of the compared set becomes the primary one; another
        one joins the comparison, which restarts at t = 0.
        """
        name = check_name(name)
        with self._lock:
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
        """Compare mode: PID, SMC and AFTSMCO (plus the selected controller) side by side on
        the same reference and disturbance, restarted together at t = 0. Off: the primary
        scenario goes on alone."""
        with self._lock:
            if bool(on) == self._compare:
                return
            self._compare = bool(on)
            if on:
                self._build_compare()
            else:
                self._sc.items = self._sc.items[:1]
                self._controller = self._sc.primary.name

    def _build_compare(self) -> None:
        names = [self._controller] + [n for n in COMPARE_CONTROLLERS if n != self._controller]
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


__all__ = ["COMPARE_CONTROLLERS", "ControllerCommands", "GainBook", "check_name", "replace_gain"]
