"""Contact properties of the station's collision geometry (the model files carry none).

Hand links and the object get ``ContactModelConfig.mu_grasp`` and compliant hydroelastic properties;
every other geometry gets ``mu_environment``. The table top is rigid hydroelastic
(``rigid_hydroelastic_table``), so the object rests on it on a pressure field; every other
geometry stays non-hydroelastic, so with ``hydroelastic_with_fallback`` its contacts use point
contact.
"""

from __future__ import annotations

from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddRigidHydroelasticProperties,
    ProximityProperties,
    RoleAssign,
)
from pydrake.multibody.plant import CoulombFriction

from cell import TABLE_MODEL
from station.scenario import ContactModelConfig

__all__ = ["apply_contact_properties"]


def _with_friction(props: ProximityProperties, mu: float) -> ProximityProperties:
    if props.HasProperty("material", "coulomb_friction"):
        props.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
    else:
        props.AddProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
    return props


def _compliant(props: ProximityProperties, modulus: float, config: ContactModelConfig):
    for name in ("hydroelastic_modulus", "resolution_hint", "compliance_type", "slab_thickness",
                 "hunt_crossley_dissipation"):
        for group in ("hydroelastic", "material"):
            if props.HasProperty(group, name):
                props.RemoveProperty(group, name)
    AddCompliantHydroelasticProperties(config.resolution_hint, modulus, props)
    props.AddProperty("material", "hunt_crossley_dissipation",
                      config.hunt_crossley_dissipation)
    return props


def apply_contact_properties(plant, scene_graph, config: ContactModelConfig, hand_instance,
                             object_instance=None) -> None:
    """Replace the proximity properties of every collision geometry of ``plant`` (before
    ``Finalize``)."""
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    grasp_instances = {int(hand_instance)}
    if object_instance is not None:
        grasp_instances.add(int(object_instance))
    for index in range(plant.num_bodies()):
        body = plant.get_body(type(plant.world_body().index())(index))
        grasping = int(body.model_instance()) in grasp_instances
        for geometry in plant.GetCollisionGeometriesForBody(body):
            props = ProximityProperties(inspector.GetProximityProperties(geometry))
            if grasping:
                props = _with_friction(props, config.mu_grasp)
                modulus = (config.hydroelastic_modulus_hand
                           if int(body.model_instance()) == int(hand_instance)
                           else config.hydroelastic_modulus_object)
                props = _compliant(props, modulus, config)
            else:
                props = _with_friction(props, config.mu_environment)
                if (config.rigid_hydroelastic_table and plant.HasModelInstanceNamed(TABLE_MODEL)
                        and body.model_instance() == plant.GetModelInstanceByName(TABLE_MODEL)):
                    AddRigidHydroelasticProperties(config.resolution_hint, props)
            scene_graph.AssignRole(source, geometry, props, RoleAssign.kReplace)

