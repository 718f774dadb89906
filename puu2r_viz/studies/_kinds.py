"""Every background study kind by name: a new kind is its module and one line here."""

from __future__ import annotations

from ._kind import StudyKind
from ._study_map import MapStudy
from ._study_tune import TuneStudy

STUDY_KINDS: dict[str, StudyKind] = {k.name: k for k in (TuneStudy(), MapStudy())}
"""The kinds ``BackgroundStudies.submit`` runs, by name."""
