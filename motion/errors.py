"""Exception hierarchy of the motion package."""

from __future__ import annotations

from cell.errors import ProjectError


class MotionError(ProjectError):
    """Base class of every error raised by :mod:`motion`."""


class MotionInputError(MotionError, ValueError):
    """A joint configuration, pose or path given to the motion planner is malformed (shape,
    NaN, outside the joint limits where that is not a planning outcome)."""
