"""Exception hierarchy of the planner package."""

from __future__ import annotations

from cell.errors import ProjectError


class PlannerError(ProjectError):
    """Base class of every error raised by :mod:`planner`."""


class GraspInputError(PlannerError, ValueError):
    """A grasp, contact set or pose given to the planner is malformed (shape, NaN, range)."""


class MotionInputError(PlannerError, ValueError):
    """A joint configuration, pose or path given to the motion planner is malformed (shape,
    NaN, outside the joint limits where that is not a planning outcome)."""
