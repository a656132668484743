"""Exception hierarchy of the calibration package."""

from __future__ import annotations

from cell.errors import ProjectError


class CalibrationError(ProjectError):
    """Base class of every error raised by :mod:`calibration`."""


class BoardNotVisibleError(CalibrationError):
    """The ChArUco board is not (or not enough of it is) visible in the image."""


class CameraIntrinsicsError(CalibrationError):
    """Camera intrinsics are missing or inconsistent with the image."""


class HandEyeError(CalibrationError):
    """Hand-eye calibration inputs are unusable (too few poses, no rotation diversity)."""
