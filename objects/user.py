"""A user's own object from a mesh file (OBJ, STL, PLY, OFF; metres, or scaled), made into an
object of the set ``user`` the station, the planner and the trial load like any other.

The mesh must be watertight (its inside defines mass, signed distances and interpenetration);
a mesh that is not raises :class:`objects.errors.MeshProcessingError` naming ``repair=True``
(``--repair`` in the apps), which tries the object sets' repair. The object is centred at its
centre of mass (density stated, default :data:`objects.config.DEFAULT_DENSITY`), its convex
collision pieces are made on the fly, and everything is cached under ``root`` by the hash of
the file's content and the options, so the second trial on the same file builds nothing.
"""

from __future__ import annotations

import hashlib
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import trimesh

from objects.builder import MeshObjectSpec, build_mesh_object
from objects.config import DEFAULT_DENSITY, MESH_EXTENT_RANGE, CollisionConfig, HandFitConfig
from objects.errors import MeshProcessingError, MeshUnitsError, ObjectsError, UnknownObjectError
from objects.manifest import MANIFEST_NAME, ObjectRecord, find_object, load_manifest, write_manifest
from objects.mesh_tools import repair_mesh

__all__ = ["DEFAULT_USER_ROOT", "MESH_SUFFIXES", "USER_SET", "UserMeshConfig",
           "check_mesh_units", "is_mesh_path", "read_mesh", "read_user_mesh", "user_object",
           "watertight_mesh"]

_log = logging.getLogger(__name__)

USER_SET = "user"
DEFAULT_USER_ROOT = Path("data/user_objects")
"""Cache of user objects (a manifest of set ``user`` and one folder per object)."""
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")


@dataclass(frozen=True)
class UserMeshConfig:
    scale: float = 1.0
    """Factor applied to the file's coordinates (0.001 for a file in millimetres)."""
    density: float = DEFAULT_DENSITY
    """[kg/m^3] the mass and inertia are computed with."""
    repair: bool = False
    """Try the object sets' repair (fill holes, remove fins, voxel remesh) when the mesh is not
    watertight, instead of refusing it."""
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    hand: HandFitConfig = field(default_factory=HandFitConfig)

    def __post_init__(self) -> None:
        if not self.scale > 0 or not self.density > 0:
            raise ObjectsError(f"scale and density must be > 0, got {self.scale}, "
                               f"{self.density}")


def is_mesh_path(text: str | Path) -> bool:
    """Whether ``text`` names a mesh file (by its suffix) rather than an object name."""
    return Path(text).suffix.lower() in MESH_SUFFIXES


def read_mesh(path: Path) -> trimesh.Trimesh:
    """The triangles of a mesh file; MeshProcessingError for a missing or unreadable file."""
    if not path.is_file():
        raise MeshProcessingError(f"mesh file {path} does not exist")
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as err:  # trimesh raises many types for bad files
        raise MeshProcessingError(f"mesh file {path} is not readable ({err}); use OBJ, STL, "
                                  "PLY or OFF") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshProcessingError(f"mesh file {path} holds no triangles")
    return mesh


def check_mesh_units(mesh: trimesh.Trimesh, path: str | Path, scale: float = 1.0) -> None:
    """MeshUnitsError unless the largest extent of ``mesh`` (already scaled by ``scale``) lies
    in :data:`objects.config.MESH_EXTENT_RANGE`; the message gives the scale that would fix a
    file in millimetres or centimetres."""
    low, high = MESH_EXTENT_RANGE
    largest = float(max(mesh.extents))
    if low <= largest <= high:
        return
    raw = largest / scale
    hint = ""
    for factor, unit in ((0.001, "millimetres"), (0.01, "centimetres"), (1.0, "metres")):
        if low <= raw * factor <= high:
            hint = f"; if the file is in {unit}, pass --scale {factor:g}"
            break
    raise MeshUnitsError(
        f"mesh {path} is {largest:.4g} m across at scale {scale:g} (extents "
        f"{' x '.join(f'{e:.4g}' for e in mesh.extents)}); an object for the hand spans "
        f"{low:g}-{high:g} m{hint}")


def read_user_mesh(path: str | Path, scale: float = 1.0, repair: bool = False
                   ) -> tuple[trimesh.Trimesh, bool, str]:
    """A user's mesh file read, scaled to metres, its size checked (``check_mesh_units``) and
    made watertight: (mesh, whether the file was watertight, the repair step or 'none').
    MeshProcessingError names ``--repair`` when the mesh is not watertight and repair is off."""
    path = Path(path)
    if not scale > 0:
        raise ObjectsError(f"--scale must be > 0, got {scale}")
    mesh = read_mesh(path)
    mesh.apply_scale(scale)
    check_mesh_units(mesh, path, scale)
    watertight = mesh.is_watertight
    mesh, step = watertight_mesh(mesh, path, repair)
    return mesh, watertight, step


def watertight_mesh(mesh: trimesh.Trimesh, path: str | Path, repair: bool = False
                    ) -> tuple[trimesh.Trimesh, str]:
    """``mesh`` if watertight, else (with ``repair``) the object sets' repair of it: (mesh, the
    repair step or 'none'). MeshProcessingError names ``--repair`` when it is off."""
    if mesh.is_watertight:
        return mesh, "none"
    if not repair:
        raise MeshProcessingError(
            f"mesh {path} is not watertight, so its inside (mass, signed distances) is "
            "undefined; rerun with --repair to fill holes and remove stray faces, or fix "
            "the file")
    mesh, step = repair_mesh(mesh)
    if not mesh.is_watertight:
        raise MeshProcessingError(f"mesh {path} could not be made watertight (repair step "
                                  f"{step!r}); fix the file")
    return mesh, step


def _object_name(path: Path, config: UserMeshConfig) -> str:
    digest = hashlib.sha256(path.read_bytes())
    digest.update(repr((config.scale, config.density, config.repair, config.collision,
                        config.hand)).encode())
    stem = re.sub(r"[^A-Za-z0-9_]+", "_", path.stem).strip("_") or "mesh"
    return f"{stem}_{digest.hexdigest()[:12]}"


def user_object(path: str | Path, root: str | Path = DEFAULT_USER_ROOT,
                config: UserMeshConfig = UserMeshConfig()) -> ObjectRecord:
    """The manifest row of the mesh file ``path`` as an object of set ``user`` under
    ``root``, built on first use (see the module docstring)."""
    path, root = Path(path), Path(root)
    if not path.is_file():
        raise MeshProcessingError(f"mesh file {path} does not exist")
    name = _object_name(path, config)
    try:
        record = find_object(name, root, set_name=USER_SET)
        if record.sdf_path.is_file():
            _log.info("user object %s: cached under %s", name, root)
            return record
    except (UnknownObjectError, ObjectsError):
        pass
    mesh, watertight, step = read_user_mesh(path, config.scale, config.repair)
    spec = MeshObjectSpec(USER_SET, name, str(path), watertight, step)
    record = build_mesh_object(mesh, spec, root, config.density, config.hand, config.collision)
    _add_to_manifest(record, root)
    _log.info("user object %s: %.3f kg, %d collision pieces, under %s", name, record.mass,
              record.n_collision_pieces, root)
    return record


def _add_to_manifest(record: ObjectRecord, root: Path) -> None:
    path = root / MANIFEST_NAME
    records = load_manifest(root) if path.is_file() else []
    records = [r for r in records if r.name != record.name] + [record]
    write_manifest(records, path)
