"""Objects for grasp analysis: by object-set name (``objects`` manifest) or mesh path."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import trimesh

from objects import DEFAULT_OUTPUT_ROOT, find_object
from objects.errors import MeshProcessingError
from objects.user import MESH_SUFFIXES, read_mesh, read_user_mesh, watertight_mesh
from planner.evaluate import ObjectInfo
from planner.sdf_grid import MeshError, ObjectSdf, SdfGridConfig

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LoadedObject:
    """name, mesh file, the mesh (object frame: as in the file), and the analysis data."""

    name: str
    mesh_path: Path
    mesh: trimesh.Trimesh
    info: ObjectInfo


def read_object(spec: str, root: str | Path = DEFAULT_OUTPUT_ROOT, repair: bool = False,
                scale: float = 1.0) -> tuple[str, Path, trimesh.Trimesh]:
    """(name, mesh file, mesh) of ``spec`` as ``load_object`` reads it, without building its
    grid (cheap checks of the mesh against other inputs come first)."""
    path = Path(spec)
    try:
        if path.suffix.lower() in MESH_SUFFIXES or path.exists():
            name = path.stem
            mesh, _, step = read_user_mesh(path, scale, repair)
        else:
            record = find_object(spec, root)
            name, path = record.name, record.obj_path
            mesh, step = watertight_mesh(read_mesh(path), path, repair)
    except MeshProcessingError as err:
        if type(err) is MeshProcessingError:  # unreadable, not watertight: the planner's error
            raise MeshError(str(err)) from err
        raise  # e.g. MeshUnitsError, which names --scale
    if step != "none":
        _log.info("repaired %s: %s", path, step)
    return name, path, mesh


def analysed(name: str, path: Path, mesh: trimesh.Trimesh,
             grid: SdfGridConfig = SdfGridConfig()) -> LoadedObject:
    """The object of ``read_object`` with its analysis data (the SDF grid: the costly part)."""
    return LoadedObject(name, path, mesh, ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh, grid)))


def load_object(spec: str, root: str | Path = DEFAULT_OUTPUT_ROOT, repair: bool = False,
                grid: SdfGridConfig = SdfGridConfig(), scale: float = 1.0) -> LoadedObject:
    """Load ``spec``: a mesh file path (its coordinates times ``scale`` are metres), else an
    object-set name looked up under ``root``.

    Raises ``objects.UnknownObjectError`` (listing valid names) for unknown names,
    ``ManifestError`` when no object sets were made, ``objects.MeshUnitsError`` for a mesh file
    whose size is not that of a graspable object in metres (it suggests ``--scale``), and
    ``MeshError`` for unreadable or non-watertight meshes (with ``repair=True`` the set's repair
    is tried first). The size and watertightness are checked before any grid is built.
    """
    return analysed(*read_object(spec, root, repair, scale), grid)
