"""Errors of ``perception``, rooted in :class:`PerceptionError`.

Data-driven failures (no valid depth, no table, no object) are *results* with a status, not
errors; these exceptions are for malformed inputs and inconsistent configurations.
"""

from __future__ import annotations

from cell.errors import ProjectError

__all__ = ["PerceptionConfigError", "PerceptionError", "SegmentationInputError"]


class PerceptionError(ProjectError):
    """Base class of every error raised by ``perception``."""


class PerceptionConfigError(PerceptionError, ValueError):
    """A perception ``*Config`` holds an inconsistent value; the message names the field."""


class SegmentationInputError(PerceptionError, ValueError):
    """The arrays given to the segmentation have wrong shapes or types (says which and why)."""
