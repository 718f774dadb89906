"""Every background study kind by name: a new kind is its module and one line here, or,
for a kind of a higher layer (``design``), one ``register_study_kind`` call in its package."""

from __future__ import annotations

from ._kind import StudyKind
from ._study_map import MapStudy
from ._study_tune import TuneStudy

STUDY_KINDS: dict[str, StudyKind] = {k.name: k for k in (TuneStudy(), MapStudy())}
"""The kinds ``BackgroundStudies.submit`` runs, by name."""


def register_study_kind(kind: StudyKind) -> None:
    """Add ``kind`` to STUDY_KINDS (its name must be new, or the same kind again). The
    worker receives the kind with each job, so a kind registered by a package the worker
    has not imported runs there too (its module is imported when the job is unpickled)."""
    if not isinstance(kind, StudyKind):
        raise TypeError(f"expected a StudyKind, got {type(kind).__name__}")
    old = STUDY_KINDS.get(kind.name)
    if old is not None and type(old) is not type(kind):
        raise ValueError(f"study kind {kind.name!r} is already registered "
                         f"({type(old).__name__})")
    STUDY_KINDS[kind.name] = kind
