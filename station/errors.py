"""Root of the exception hierarchy of the ``station`` package."""

from __future__ import annotations


class StationError(Exception):
    """Base class of every error raised by the ``station`` package."""
