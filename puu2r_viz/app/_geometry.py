"""The geometry command of ``SimulationRunner``: run on another mechanism."""

from __future__ import annotations

import threading
from collections.abc import Callable

from ..model import MechanismParams
from ._gains import GainBook
from ._reference import Reference
from ._runstate import RunState
from ._scenarios import Scenario, Scenarios


class GeometryCommands:
    """``set_params`` of ``SimulationRunner`` (mixed into it: it uses its lock, scenarios
    and reference, and lands between two control steps)."""

    _lock: threading.RLock
    _sc: Scenarios
    _ref: Reference
    params: MechanismParams
    _new_scenario: Callable[[str], Scenario]
    _run: RunState
    _book: GainBook

    def set_params(self, params: MechanismParams) -> None:
        """Run on another mechanism (W, L, e, r, s, strokes): the plant and every
        controller's nominal model take it, the run restarts at t = 0 with the same
        reference name, controllers, gains and settings.

        Raises:
            WorkspaceError: the reference is not reachable on it (nothing changed).
            TypeError: not a MechanismParams.
        """
        if not isinstance(params, MechanismParams):
            raise TypeError(f"expected MechanismParams, got {type(params).__name__}")
        with self._lock:
            # the scenarios and the reference are shared with the run state: changed in
            # place, and put back whole if the new mechanism cannot run the reference
            ref, sc, book = self._ref, self._sc, self._book
            old = (self.params, ref.params, ref.traj, ref.id, sc.params, list(sc.items),
                   book.params)
            try:
                fresh = Reference(params, ref.name)
                self.params = params
                ref.params, ref.traj, ref.id = params, fresh.traj, ref.id + 1  # path redrawn
                sc.params = book.params = params  # the plant's and the controllers' model
                sc.items = [self._new_scenario(n) for n in sc.names()]
            except Exception:
                (self.params, ref.params, ref.traj, ref.id, sc.params, sc.items,
                 book.params) = old
                raise
            self._run.reset()
