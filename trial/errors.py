"""Exception hierarchy of the trial package, rooted in :class:`TrialError`."""

from __future__ import annotations

from cell.errors import ProjectError

__all__ = ["GraspSourceError", "ReplayError", "TrialError"]


class TrialError(ProjectError):
    """Base class of every error raised by :mod:`trial`."""


class GraspSourceError(TrialError, ValueError):
    """Unknown or unavailable grasp source; the message lists the registered ones."""


class ReplayError(TrialError):
    """A logged trial cannot be replayed (e.g. it has no stored scenario)."""
