"""Exception hierarchy of the calibration package."""

from __future__ import annotations


class CalibrationError(Exception):
    """Base class of every error raised by :mod:`calibration`."""


class BoardSpecError(CalibrationError):
    """A ChArUco board specification is inconsistent (sizes, counts or dictionary)."""
