"""Exception hierarchy of the planner package."""

from __future__ import annotations

from cell.errors import ProjectError


class PlannerError(ProjectError):
    """Base class of every error raised by :mod:`planner`."""


class GraspInputError(PlannerError, ValueError):
    """A grasp, contact set or pose given to the planner is malformed (shape, NaN, range)."""

