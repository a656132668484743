"""The scenario's object: model loading (primitives from their analytic spec, other sets from
their materialized folder), its pose (fixed or seeded random on the table) and the placement
check (no penetration at the initial state)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from objects import find_object, primitive_spec
from objects.primitives import analytic_properties
from objects.sdf_writer import primitive_sdf
from station.errors import StationError
from station.scenario import ObjectConfig

__all__ = ["ObjectPlacementError", "add_object", "check_object_placement", "object_extents"]

PENETRATION_TOLERANCE = 1.0e-4
"""[m] deeper initial penetration of the object into anything is a placement error."""


class ObjectPlacementError(StationError):
    """The object starts in collision; the message names the colliding geometries."""


def _primitive_dims_xml(shape: str, dims) -> dict[str, str]:
    if shape == "box":
        return {"size": " ".join(repr(float(v)) for v in dims)}
    if shape == "cylinder":
        return {"radius": repr(float(dims[0])), "length": repr(float(dims[1]))}
    return {"radius": repr(float(dims[0]))}


def object_extents(config: ObjectConfig) -> np.ndarray:
    """Axis-aligned extents [m] of the object in its frame."""
    if config.set == "primitives":
        spec = primitive_spec(config.name)
        if spec.shape == "box":
            return np.array(spec.dims, dtype=float)
        if spec.shape == "cylinder":
            r, h = spec.dims
            return np.array([2 * r, 2 * r, h])
        return np.full(3, 2 * spec.dims[0])
    return find_object(config.name, config.resolved_root(), set_name=config.set).extents


def object_pose(config: ObjectConfig) -> RigidTransform:
    """X_WO: the fixed pose, or a seeded upright pose resting on the table."""
    placement = config.random_on_table
    if placement is None:
        return config.X_WO.GetDeterministicValue()
    rng = np.random.default_rng(placement.seed)
    x = rng.uniform(*placement.x)
    y = rng.uniform(*placement.y)
    yaw = rng.uniform(-np.pi, np.pi) if placement.random_yaw else 0.0
    z = config.table_z + object_extents(config)[2] / 2.0
    return RigidTransform(RollPitchYaw(0.0, 0.0, yaw), [x, y, z])


def add_object(parser, config: ObjectConfig):
    """Add the object's model; returns ``(model_instance, body)``. Raises UnknownObjectError
    (listing valid names) for an unknown object."""
    plant = parser.plant()
    if config.set == "primitives":
        spec = primitive_spec(config.name)
        props = analytic_properties(spec, config.density)
        text = primitive_sdf(spec.name, props.mass, props.I_Cm, spec.shape,
                             _primitive_dims_xml(spec.shape, spec.dims))
        (instance,) = parser.AddModelsFromString(text, "sdf")
    else:
        record = find_object(config.name, config.resolved_root(), set_name=config.set)
        (instance,) = parser.AddModels(str(record.sdf_path))
    bodies = plant.GetBodyIndices(instance)
    body = plant.get_body(bodies[0])
    plant.SetDefaultFloatingBaseBodyPose(body, object_pose(config))
    return instance, body


def check_object_placement(plant, scene_graph, diagram, object_body) -> None:
    """Raise ObjectPlacementError if the object penetrates anything in the default state."""
    context = diagram.CreateDefaultContext()
    sg_context = scene_graph.GetMyContextFromRoot(context)
    query = scene_graph.get_query_output_port().Eval(sg_context)
    inspector = query.inspector()
    mine = set(plant.GetCollisionGeometriesForBody(object_body))
    offenders = []
    for pair in query.ComputePointPairPenetration():
        if pair.depth <= PENETRATION_TOLERANCE or not ({pair.id_A, pair.id_B} & mine):
            continue
        other = pair.id_B if pair.id_A in mine else pair.id_A
        offenders.append(f"{inspector.GetName(other)} ({pair.depth * 1000:.1f} mm)")
    if offenders:
        pose = plant.GetFreeBodyPose(plant.GetMyContextFromRoot(context), object_body)
        raise ObjectPlacementError(
            f"object {object_body.name()!r} placed at p_WO = {np.round(pose.translation(), 4)} m "
            f"is in collision with: {', '.join(sorted(offenders))}; move it (object.X_WO or "
            "object.random_on_table)")
