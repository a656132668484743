"""Exception hierarchy of the `models` package: every error raised here derives from ModelsError."""

from __future__ import annotations

from cell.errors import ComputationStopped, ProjectError


class ModelsError(ProjectError):
    """Base class of all errors raised by the `models` package."""


class ModelsStopped(ModelsError, ComputationStopped):
    """A sampling ended early: its ``should_stop`` returned True."""


class HandModelError(ModelsError):
    """The hand's model file (SDF) is missing, malformed or uses an unsupported feature."""


class KinematicsInputError(ModelsError):
    """A kinematics input has the wrong shape, dtype or device, or contains NaN/inf."""


def first_line(error: BaseException, limit: int = 160) -> str:
    """The first non-empty line of ``error``'s message, at most ``limit`` characters: what a
    one-line error message quotes of a library's exception (torch's unpickling errors run to
    six lines of advice)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    text = lines[0] if lines else type(error).__name__
    return text if len(text) <= limit else text[:limit - 3] + "..."
