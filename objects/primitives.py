"""Hand-sized primitives with analytic mass properties (useful for tests).

The fixed list :data:`PRIMITIVES` (dimensions in centimetres in the names, metres in the specs):
boxes 5x5x5, 6x6x12 and 4x8x16 cm; cylinders (axis z) r 3 cm x h 10 cm, r 4 cm x h 15 cm and
r 3 cm x h 15 cm; spheres r 3, 4 and 5 cm. Their SDF uses the analytic ``<box>``,
``<cylinder>`` and ``<sphere>`` for visual and collision; an OBJ mesh is written as well
(``<name>.obj`` and the identical convex piece ``<name>_col_0.obj``) for grasp analysis:
64-sided cylinders and level-4 icospheres, whose mesh-derived volume is within 0.5 % of the
analytic one. The manifest's mass, volume and inertia are the analytic values.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from objects.builder import object_folder
from objects.config import HandFitConfig
from objects.errors import UnknownObjectError
from objects.manifest import ObjectRecord
from objects.mesh_tools import MassProperties, export_obj, fits_hand
from objects.sdf_writer import primitive_sdf, write_sdf
from objects.splits import assign_split

__all__ = [
    "PRIMITIVES",
    "PrimitiveSpec",
    "analytic_properties",
    "build_primitive_object",
    "primitive_mesh",
    "primitive_spec",
]

_CYLINDER_SECTIONS = 64
_ICOSPHERE_SUBDIVISIONS = 4


@dataclass(frozen=True)
class PrimitiveSpec:
    """``shape`` is ``box`` (dims = x, y, z size [m]), ``cylinder`` (radius, length [m], axis z)
    or ``sphere`` (radius [m])."""

    name: str
    shape: str
    dims: tuple[float, ...]


PRIMITIVES: tuple[PrimitiveSpec, ...] = (
    PrimitiveSpec("box_5x5x5", "box", (0.05, 0.05, 0.05)),
    PrimitiveSpec("box_6x6x12", "box", (0.06, 0.06, 0.12)),
    PrimitiveSpec("box_4x8x16", "box", (0.04, 0.08, 0.16)),
    PrimitiveSpec("cylinder_r3_h10", "cylinder", (0.03, 0.10)),
    PrimitiveSpec("cylinder_r4_h15", "cylinder", (0.04, 0.15)),
    PrimitiveSpec("cylinder_r3_h15", "cylinder", (0.03, 0.15)),
    PrimitiveSpec("sphere_r3", "sphere", (0.03,)),
    PrimitiveSpec("sphere_r4", "sphere", (0.04,)),
    PrimitiveSpec("sphere_r5", "sphere", (0.05,)),
)


def primitive_spec(name: str) -> PrimitiveSpec:
    """The spec of primitive ``name``; raises :class:`UnknownObjectError` listing valid ones."""
    for spec in PRIMITIVES:
        if spec.name == name:
            return spec
    raise UnknownObjectError(name, [spec.name for spec in PRIMITIVES])


def analytic_properties(spec: PrimitiveSpec, density: float) -> MassProperties:
    """Exact mass [kg], volume [m^3] and inertia [kg m^2] about the centre (= origin)."""
    if spec.shape == "box":
        x, y, z = spec.dims
        volume = x * y * z
        mass = density * volume
        diagonal = mass / 12.0 * np.array([y**2 + z**2, x**2 + z**2, x**2 + y**2])
    elif spec.shape == "cylinder":
        r, h = spec.dims
        volume = np.pi * r**2 * h
        mass = density * volume
        side = mass * (3.0 * r**2 + h**2) / 12.0
        diagonal = np.array([side, side, mass * r**2 / 2.0])
    else:
        (r,) = spec.dims
        volume = 4.0 / 3.0 * np.pi * r**3
        mass = density * volume
        diagonal = np.full(3, 2.0 / 5.0 * mass * r**2)
    return MassProperties(
        mass=float(mass), volume=float(volume), p_MCm=np.zeros(3), I_Cm=np.diag(diagonal)
    )


def primitive_mesh(spec: PrimitiveSpec) -> trimesh.Trimesh:
    """Triangle mesh of the primitive, centred at the origin (cylinder axis z)."""
    if spec.shape == "box":
        return trimesh.creation.box(extents=spec.dims)
    if spec.shape == "cylinder":
        r, h = spec.dims
        return trimesh.creation.cylinder(radius=r, height=h, sections=_CYLINDER_SECTIONS)
    return trimesh.creation.icosphere(subdivisions=_ICOSPHERE_SUBDIVISIONS, radius=spec.dims[0])


def _sdf_dims(spec: PrimitiveSpec) -> dict[str, str]:
    if spec.shape == "box":
        return {"size": " ".join(repr(float(v)) for v in spec.dims)}
    if spec.shape == "cylinder":
        return {"radius": repr(float(spec.dims[0])), "length": repr(float(spec.dims[1]))}
    return {"radius": repr(float(spec.dims[0]))}


def _analytic_extents(spec: PrimitiveSpec) -> tuple[float, float, float]:
    if spec.shape == "box":
        return spec.dims  # type: ignore[return-value]
    if spec.shape == "cylinder":
        r, h = spec.dims
        return (2 * r, 2 * r, h)
    return (2 * spec.dims[0],) * 3  # type: ignore[return-value]


def build_primitive_object(
    spec: PrimitiveSpec, root: Path, density: float, hand: HandFitConfig
) -> ObjectRecord:
    """Write ``<root>/primitives/<name>/``: SDF with the analytic shape, OBJ mesh, manifest row."""
    props = analytic_properties(spec, density)
    mesh = primitive_mesh(spec)
    folder = object_folder(root, "primitives", spec.name)
    export_obj(mesh, folder / f"{spec.name}.obj")
    export_obj(mesh, folder / f"{spec.name}_col_0.obj")
    sdf = primitive_sdf(spec.name, props.mass, props.I_Cm, spec.shape, _sdf_dims(spec))
    write_sdf(sdf, folder / f"{spec.name}.sdf")
    extents = _analytic_extents(spec)
    inertia = props.I_Cm
    relative = Path("primitives") / spec.name
    return ObjectRecord(
        set_name="primitives",
        name=spec.name,
        split=assign_split("primitives", spec.name),
        extents_x=float(extents[0]),
        extents_y=float(extents[1]),
        extents_z=float(extents[2]),
        mass=props.mass,
        volume=props.volume,
        density=float(density),
        ixx=float(inertia[0, 0]),
        iyy=float(inertia[1, 1]),
        izz=float(inertia[2, 2]),
        ixy=0.0,
        ixz=0.0,
        iyz=0.0,
        watertight=bool(mesh.is_watertight),
        watertight_original=bool(mesh.is_watertight),
        repair="none",
        mass_valid=True,
        fits_hand=fits_hand(mesh, hand),
        complexity=float("nan"),
        source=f"analytic:{spec.shape}{spec.dims}",
        collision_method="analytic",
        n_collision_pieces=1,
        collision_seconds=0.0,
        n_faces=len(mesh.faces),
        sdf=(relative / f"{spec.name}.sdf").as_posix(),
        obj=(relative / f"{spec.name}.obj").as_posix(),
        root=root,
    )
