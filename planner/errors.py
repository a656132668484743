"""Exception hierarchy of the planner package."""

from __future__ import annotations

from collections.abc import Callable

from cell.errors import ComputationStopped, ProjectError


class PlannerError(ProjectError):
    """Base class of every error raised by :mod:`planner`."""


class GraspInputError(PlannerError, ValueError):
    """A grasp, contact set or pose given to the planner is malformed (shape, NaN, range)."""


class PlannerStopped(PlannerError, ComputationStopped):
    """A grid build or an evaluation ended early: its ``should_stop`` returned True."""


def check_stop(should_stop: Callable[[], bool] | None, what: str) -> None:
    """Raise :class:`PlannerStopped` ("``what`` stopped") when ``should_stop`` (or None) says
    so: what the planner's long loops call between their chunks."""
    if should_stop is not None and should_stop():
        raise PlannerStopped(f"{what} stopped")
