"""Exception hierarchy of the cell package."""

from __future__ import annotations

__all__ = ["BoardSpecError", "CellError"]


class CellError(Exception):
    """Base class of every error raised by :mod:`cell`."""


class BoardSpecError(CellError, ValueError):
    """A ChArUco board specification is inconsistent (sizes, counts or dictionary)."""
