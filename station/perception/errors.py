"""Errors of ``station.perception``, rooted in :class:`station.errors.StationError`.

Data-driven failures (no valid depth, no table, no object) are *results* with a status, not
errors; these exceptions are for malformed inputs and inconsistent configurations.
"""

from __future__ import annotations

from station.errors import StationError

__all__ = ["PerceptionConfigError", "PerceptionError", "SegmentationInputError"]


class PerceptionError(StationError):
    """Base class of every error raised by ``station.perception``."""


class PerceptionConfigError(PerceptionError, ValueError):
    """A perception ``*Config`` holds an inconsistent value; the message names the field."""


class SegmentationInputError(PerceptionError, ValueError):
    """The arrays given to the segmentation have wrong shapes or types (says which and why)."""
