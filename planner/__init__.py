"""Grasp analysis and the simulated-annealing baseline.

Signed-distance grids of objects, the hand's geometry from its SDF, close-hand, contacts,
Ferrari-Canny epsilon, interpenetration volume, batch evaluation, the GraspIt!-style annealer,
the grasp file format and the ranking rule. The Panda's collision-free, Franka-limited motions
are planned by the package ``motion`` (same layer; neither imports the other).
"""

from planner.annealing import AnnealingConfig, AnnealingResult, plan_grasps_sa
from planner.close_hand import STOP_REASONS, CloseHandConfig, CloseHandResult, close_hand
from planner.contacts import ContactDetectionConfig, GraspContacts, LinkProximity, link_proximity
from planner.errors import GraspInputError, PlannerError
from planner.evaluate import (
    EvaluationConfig,
    GraspEvaluation,
    ObjectInfo,
    evaluate_grasps,
)
from planner.grasp_io import Grasp, GraspFileError, GraspSet, load_grasps, save_grasps
from planner.hand import HandQueryConfig, PlannerHand
from planner.interpenetration import InterpenetrationConfig, Primitives, interpenetration_volumes
from planner.objects import LoadedObject, load_object
from planner.quality import QualityConfig, QualityResult, contact_wrenches, epsilon_quality
from planner.sdf_grid import MeshError, ObjectSdf, SdfGridConfig
from planner.taxonomy import TaxonomyRule, class_vector, label_grasps

__all__ = [
    "TaxonomyRule",
    "class_vector",
    "label_grasps",
    "STOP_REASONS",
    "AnnealingConfig",
    "AnnealingResult",
    "CloseHandConfig",
    "CloseHandResult",
    "ContactDetectionConfig",
    "EvaluationConfig",
    "Grasp",
    "GraspContacts",
    "GraspEvaluation",
    "GraspFileError",
    "GraspInputError",
    "GraspSet",
    "HandQueryConfig",
    "InterpenetrationConfig",
    "LinkProximity",
    "LoadedObject",
    "MeshError",
    "ObjectInfo",
    "ObjectSdf",
    "PlannerError",
    "PlannerHand",
    "Primitives",
    "QualityConfig",
    "QualityResult",
    "SdfGridConfig",
    "close_hand",
    "contact_wrenches",
    "epsilon_quality",
    "evaluate_grasps",
    "interpenetration_volumes",
    "link_proximity",
    "load_grasps",
    "load_object",
    "plan_grasps_sa",
    "save_grasps",
]
