"""Root of the exception hierarchy of the ``station`` package."""

from __future__ import annotations

from cell.errors import ProjectError


class StationError(ProjectError):
    """Base class of every error raised by the ``station`` package."""


class CellFaultError(StationError):
    """The real cell stopped a trial: a watchdog tripped or a driver stopped answering (the arm
    holds). A series on hardware ends at the first one."""
