"""Exception hierarchy of the `models` package: every error raised here derives from ModelsError."""

from __future__ import annotations


class ModelsError(Exception):
    """Base class of all errors raised by the `models` package."""


class HandModelError(ModelsError):
    """The hand's model file (SDF) is missing, malformed or uses an unsupported feature."""


class KinematicsInputError(ModelsError):
    """A kinematics input has the wrong shape, dtype or device, or contains NaN/inf."""
