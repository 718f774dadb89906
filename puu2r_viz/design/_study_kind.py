"""The 'design' background study kind (``studies.BackgroundStudies``): ``design_study`` on
an in-memory Optuna storage (a GUI's study is not continued); its result is a
``DesignResult``. Registered by this package (``studies.register_study_kind``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..studies import Emit, StudyKind


class DesignStudy(StudyKind):
    """Keywords of ``design_study`` except storage, progress, cancel and executor. Progress:
    trials finished of the budget (``whole``), no best (several objectives)."""

    name = "design"
    label = "design study"

    def run(self, kwargs: dict[str, Any], emit: Emit, cancel: Callable[[], bool]) -> Any:
        import math

        import optuna

        from ._study import design_study

        def progress(done: int, budget: int, feasible: int) -> None:
            emit(done, budget, math.nan, True)

        return design_study(storage=optuna.storages.InMemoryStorage(), progress=progress,
                            cancel=cancel, **kwargs)
