"""Exception hierarchy of :mod:`objects`, rooted in :class:`ObjectsError`."""

from __future__ import annotations

from collections.abc import Sequence

from cell.errors import ProjectError

__all__ = [
    "ManifestError",
    "MeshProcessingError",
    "ObjectSetConfigError",
    "ObjectsError",
    "UnknownObjectError",
]

_MAX_LISTED_NAMES = 8


class ObjectsError(ProjectError):
    """Base class of the errors of :mod:`objects`."""


class ObjectSetConfigError(ObjectsError, ValueError):
    """An :class:`~objects.config.ObjectSetConfig` field has an invalid value."""


class MeshProcessingError(ObjectsError):
    """A mesh could not be converted (loading, repair, decomposition or export failed)."""


class MeshUnitsError(MeshProcessingError):
    """A mesh's size says its file is not in metres (the message suggests the scale)."""


class ManifestError(ObjectsError):
    """A manifest file is missing or malformed."""


class UnknownObjectError(ObjectsError, KeyError):
    """An object name is not in the manifest; the message lists some valid names."""

    def __init__(self, name: str, valid_names: Sequence[str]) -> None:
        self.name = name
        self.valid_names = list(valid_names)
        shown = ", ".join(self.valid_names[:_MAX_LISTED_NAMES])
        more = len(self.valid_names) - _MAX_LISTED_NAMES
        suffix = f", ... ({more} more)" if more > 0 else ""
        message = (
            f"unknown object {name!r}; {len(self.valid_names)} objects are known, "
            f"e.g. {shown}{suffix}"
        )
        super().__init__(message)

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return str(self.args[0])
