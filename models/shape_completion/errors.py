"""Errors of :mod:`models.shape_completion`; all derive from :class:`models.errors.ModelsError`."""

from __future__ import annotations

from models.errors import ModelsError


class ShapeCompletionError(ModelsError):
    """Base class of the shape-completion errors."""


class CompletionInputError(ShapeCompletionError, ValueError):
    """A point cloud, pose, grid or config has the wrong shape, dtype or value."""


class CheckpointError(ShapeCompletionError):
    """A completion checkpoint is missing, unreadable or does not match the network config."""
