"""Exception hierarchy of the cell package."""

from __future__ import annotations

__all__ = ["BoardSpecError", "CellError", "ProjectError"]


class ProjectError(Exception):
    """The root of every error this project raises on purpose: each package's own root error
    (``CellError``, ``ObjectsError``, ..., ``GraspDataError``) derives from it, so the apps'
    exit handling (``trial.cli.run_app``) catches them all without importing the packages."""


class CellError(ProjectError):
    """Base class of every error raised by :mod:`cell`."""


class BoardSpecError(CellError, ValueError):
    """A ChArUco board specification is inconsistent (sizes, counts or dictionary)."""
