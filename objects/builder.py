"""Turn one (repaired) mesh into an object folder: OBJ, convex pieces, SDF and manifest row."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from objects.config import CollisionConfig, HandFitConfig
from objects.errors import MeshProcessingError
from objects.manifest import ObjectRecord
from objects.mesh_tools import (
    MassProperties,
    convex_pieces,
    export_obj,
    fits_hand,
    mass_properties,
)
from objects.sdf_writer import mesh_object_sdf, write_sdf
from objects.splits import assign_split

__all__ = ["MeshObjectSpec", "build_mesh_object", "object_folder"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MeshObjectSpec:
    """What the manifest needs to know about a mesh beyond its geometry."""

    set_name: str
    name: str
    source: str
    watertight_original: bool
    repair: str
    complexity: float = float("nan")


def object_folder(root: Path, set_name: str, name: str) -> Path:
    """``<root>/<set>/<name>/``."""
    return root / set_name / name


def _mass_or_hull(mesh: trimesh.Trimesh, density: float, name: str) -> MassProperties:
    try:
        return mass_properties(mesh, density)
    except MeshProcessingError:
        _log.warning("%s: no valid volume; mass properties from its convex hull", name)
        return mass_properties(mesh.convex_hull, density)


def build_mesh_object(
    mesh: trimesh.Trimesh,
    spec: MeshObjectSpec,
    root: Path,
    density: float,
    hand: HandFitConfig,
    collision: CollisionConfig,
) -> ObjectRecord:
    """Centre ``mesh`` at its centre of mass and write the object's folder.

    The object frame keeps the mesh's axes; its origin is the centre of mass. Mass properties of
    a non-watertight mesh are still written (so that the SDF loads) but ``mass_valid`` is false.
    """
    props = _mass_or_hull(mesh, density, spec.name)
    centred = mesh.copy()
    centred.apply_translation(-props.p_MCm)
    pieces, method, seconds = convex_pieces(centred, collision)
    folder = object_folder(root, spec.set_name, spec.name)
    export_obj(centred, folder / f"{spec.name}.obj")
    piece_uris = []
    for k, piece in enumerate(pieces):
        export_obj(piece, folder / f"{spec.name}_col_{k}.obj")
        piece_uris.append(f"{spec.name}_col_{k}.obj")
    sdf_path = folder / f"{spec.name}.sdf"
    write_sdf(
        mesh_object_sdf(spec.name, props.mass, props.I_Cm, f"{spec.name}.obj", piece_uris),
        sdf_path,
    )
    _log.debug(
        "%s/%s: %d pieces by %s in %.1f s", spec.set_name, spec.name, len(pieces), method, seconds
    )
    return _record(centred, spec, root, density, hand, props, method, len(pieces), seconds)


def _record(
    centred: trimesh.Trimesh,
    spec: MeshObjectSpec,
    root: Path,
    density: float,
    hand: HandFitConfig,
    props: MassProperties,
    method: str,
    n_pieces: int,
    seconds: float,
) -> ObjectRecord:
    extents = np.asarray(centred.extents, dtype=float)
    inertia = props.I_Cm
    relative = Path(spec.set_name) / spec.name
    watertight = bool(centred.is_watertight)
    return ObjectRecord(
        set_name=spec.set_name,
        name=spec.name,
        split=assign_split(spec.set_name, spec.name),
        extents_x=float(extents[0]),
        extents_y=float(extents[1]),
        extents_z=float(extents[2]),
        mass=float(props.mass),
        volume=float(props.volume),
        density=float(density),
        ixx=float(inertia[0, 0]),
        iyy=float(inertia[1, 1]),
        izz=float(inertia[2, 2]),
        ixy=float(inertia[0, 1]),
        ixz=float(inertia[0, 2]),
        iyz=float(inertia[1, 2]),
        watertight=watertight,
        watertight_original=spec.watertight_original,
        repair=spec.repair,
        mass_valid=watertight,
        fits_hand=fits_hand(centred, hand),
        complexity=float(spec.complexity),
        source=spec.source,
        collision_method=method,
        n_collision_pieces=n_pieces,
        collision_seconds=round(float(seconds), 3),
        n_faces=len(centred.faces),
        sdf=(relative / f"{spec.name}.sdf").as_posix(),
        obj=(relative / f"{spec.name}.obj").as_posix(),
        root=root,
    )
