"""Exception hierarchy of the cell package."""

from __future__ import annotations

__all__ = ["BoardSpecError", "CellError", "ComputationStopped", "ProjectError"]


class ProjectError(Exception):
    """The root of every error this project raises on purpose: each package's own root error
    (``CellError``, ``ObjectsError``, ..., ``GraspDataError``) derives from it, so the apps'
    exit handling (``trial.cli.run_app``) catches them all without importing the packages."""


class ComputationStopped(ProjectError):
    """A long computation ended early because the ``should_stop`` callable it was given returned
    True (a Ctrl-C or SIGTERM of the trial, ``trial.stop``); it has no result. Each package
    that reads a ``should_stop`` raises its own subclass (``planner.errors.PlannerStopped``,
    ``models.errors.ModelsStopped``), so that a caller catches them all as this one."""


class CellError(ProjectError):
    """Base class of every error raised by :mod:`cell`."""


class BoardSpecError(CellError, ValueError):
    """A ChArUco board specification is inconsistent (sizes, counts or dictionary)."""
