"""The cell as the motion planner sees it: a ``RobotDiagram`` of the scenario's directives
(Panda, adapter, BH8-282, table, camera body), the ChArUco board and the estimated object as
an obstacle, with a ``SceneGraphCollisionChecker`` over the arm and hand, and the adapter
:class:`ArmCollisionChecker` the path planner uses (7 arm positions in, hand posture held).

The estimated object enters as the convex hull of its (completed) mesh, welded at ``X_WO``:
conservative for the arm. The hand keeps a clearance from it in free motions, may touch it
within a tolerance where a motion ends at the grasp (``hand_object_touch``), and is not checked
against it where it closes on or holds it (``hand_object_allowed``), as the grasp evaluator
already judged the hand's interpenetration.
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, Convex, GeometrySet, ProximityProperties
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.tree import SpatialInertia
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

from cell.barrett import (
    DISTAL_COUPLING,
    HAND_BASE_LINK,
    HAND_FRAME,
    HAND_JOINTS,
    HAND_MODEL,
    opened_posture,
)
from cell.names import ADAPTER_MODEL, BOARD_MODEL, BOARD_SDF, TABLE_MODEL
from cell.panda import (
    PANDA_BASE_FRAME,
    PANDA_JOINTS,
    PANDA_MODEL,
    PANDA_Q_MAX,
    PANDA_Q_MIN,
    PANDA_READY_Q,
)
from cell.paths import add_project_packages, package_uri
from motion.errors import MotionInputError

__all__ = ["DISTAL_COUPLING", "ArmCollisionChecker", "PlanningModel", "PlanningModelConfig",
           "hand_q8", "preshape"]

LOGGER = logging.getLogger(__name__)
OBJECT_MODEL = "estimated_object"


@dataclass(frozen=True)
class PlanningModelConfig:
    edge_step: float = 0.02
    """[rad] joint-space step at which straight edges are collision-checked."""
    env_padding: float = 0.01
    """[m] padding of robot-environment pairs (table, camera, board, the object for the arm)."""
    self_padding: float = 0.0
    """[m] padding of robot self-collision pairs."""
    hand_table_padding: float = 0.003
    """[m] padding of hand-table pairs: fingertips work close to the table when grasping low
    objects (the annealer keeps the hand 5 mm above it)."""
    hand_object_padding: float = -0.002
    """[m] padding of hand-object pairs where the hand is meant to touch the object (the
    approach line and the grasp pose, ``hand_object_touch``): negative tolerates the contact the
    grasp evaluation accepted (the mesh is the estimate, its hull is used)."""
    hand_object_clearance: float = 0.01
    """[m] padding of hand-object pairs in free motions (to the pre-grasp, any joint move): the
    hand keeps clear of the object as of every other obstacle."""
    joint_limit_margin: float = 0.01
    """[rad] kept from each of Franka's position limits by IK and the path planner (a command at
    the limit leaves no room for tracking overshoot)."""
    time_step: float = 0.001
    """[s] of the planning plant (discrete, as the hand's couplers need; only kinematics used)."""


def preshape(q_grasp, opening: float) -> np.ndarray:
    """The hand posture (grasp vector [rad]) the hand is moved to before the approach: the
    grasp's spread, each proximal joint opened by ``opening`` [rad] (not below 0) and the
    distal joints where the TorqueSwitch puts them for that proximal angle."""
    q = np.asarray(q_grasp, dtype=float).reshape(-1)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise MotionInputError(f"hand joints must be 7 finite values, got {q}")
    return np.array(opened_posture(q, opening))


def hand_q8(q_grasp) -> np.ndarray:
    """The 8 hand joint positions (order ``cell.barrett.HAND_JOINTS``) of the grasp vector
    ``[spread, prox1, prox2, prox3, dist1, dist2, dist3]`` [rad]; both spread joints get the
    spread angle."""
    q = np.asarray(q_grasp, dtype=float).reshape(-1)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise MotionInputError(f"hand joints must be 7 finite values [spread, prox1..3, "
                               f"dist1..3] [rad], got {q}")
    return np.concatenate([[q[0], q[0]], q[1:]])


class PlanningModel:
    """Planning plant, its collision checker and the indices of the arm and hand positions.

    ``directives``: ``ModelDirective`` list of the cell (e.g. ``Scenario.directives``);
    ``board_pose``: X_WB of the ChArUco board (None: no board); ``object_mesh``: a
    ``trimesh.Trimesh`` in the object frame O, welded at ``X_WO`` (None: no object).
    """

    def __init__(self, directives, board_pose: RigidTransform | None = None,
                 object_mesh=None, X_WO: RigidTransform | None = None,
                 config: PlanningModelConfig = PlanningModelConfig()):
        self.config = config
        builder = RobotDiagramBuilder(time_step=config.time_step)
        plant, parser = builder.plant(), builder.parser()
        add_project_packages(parser)
        ProcessModelDirectives(ModelDirectives(directives=list(directives)), parser)
        if board_pose is not None:
            (board,) = parser.AddModels(url=package_uri(BOARD_SDF))
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BOARD_MODEL, board),
                             board_pose)
        self.object_body = None
        self._tmp = None
        if object_mesh is not None:
            self.object_body = self._add_object(plant, object_mesh, X_WO or RigidTransform())
        plant.Finalize()
        self.panda = plant.GetModelInstanceByName(PANDA_MODEL)
        _filter_base_table(plant, builder.scene_graph(), self.panda)
        self.diagram = builder.Build()
        self.plant = plant
        self.scene_graph = self.diagram.scene_graph()
        self.hand = plant.GetModelInstanceByName(HAND_MODEL)
        robots = [self.panda, self.hand]
        if plant.HasModelInstanceNamed(ADAPTER_MODEL):
            robots.append(plant.GetModelInstanceByName(ADAPTER_MODEL))
        robots += _carried_instances(plant, self.hand, robots)
        carried_by_hand = [m for m in robots if m != self.panda]
        self.hand_rigid_body_names = frozenset(
            plant.get_body(i).name() for m in carried_by_hand for i in plant.GetBodyIndices(m))
        """Bodies whose pose the hand pose and posture fix (hand, adapter, carried bodies)."""
        self.robot_body_names = frozenset(
            plant.get_body(i).name() for m in robots for i in plant.GetBodyIndices(m))
        self.arm_index = np.array([plant.GetJointByName(n, self.panda).position_start()
                                   for n in PANDA_JOINTS])
        self.hand_index = np.array([plant.GetJointByName(n, self.hand).position_start()
                                    for n in HAND_JOINTS])
        self.q_default = plant.GetPositions(plant.CreateDefaultContext())
        margin = config.joint_limit_margin
        self.q_min = np.array(PANDA_Q_MIN) + margin
        self.q_max = np.array(PANDA_Q_MAX) - margin
        """[rad] the arm's planning limits: Franka's, less ``joint_limit_margin``."""
        self.q_ready = np.array(PANDA_READY_Q)
        self.shoulder = plant.GetFrameByName("panda_link2", self.panda).CalcPoseInWorld(
            plant.CreateDefaultContext()).translation()
        """[m] origin of panda_link2 (on joint 2's axis) in world."""
        self.checker = SceneGraphCollisionChecker(
            model=self.diagram, robot_model_instances=robots, edge_step_size=config.edge_step,
            env_collision_padding=config.env_padding,
            self_collision_padding=config.self_padding)
        self.hand_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(self.hand)]
        self._hand_object_filtered = False
        self._hand_object_touch = False
        if self.object_body is not None:
            for body in self.hand_bodies:
                self.checker.SetPaddingBetween(body, self.object_body,
                                               config.hand_object_clearance)
        if plant.HasModelInstanceNamed(TABLE_MODEL):
            table = plant.GetModelInstanceByName(TABLE_MODEL)
            for body in self.hand_bodies:
                for index in plant.GetBodyIndices(table):
                    self.checker.SetPaddingBetween(body, plant.get_body(index),
                                                   config.hand_table_padding)

    @classmethod
    def for_scenario(cls, scenario, object_mesh=None, X_WO: RigidTransform | None = None,
                     config: PlanningModelConfig = PlanningModelConfig()) -> PlanningModel:
        """The planning model of a ``station.scenario.Scenario``: its directives and, when the
        scenario adds it, the ChArUco board at ``scenario.board.X_WB``."""
        board = scenario.board.X_WB.GetDeterministicValue() if scenario.board.add else None
        return cls(scenario.directives, board, object_mesh, X_WO, config)

    # Construction ------------------------------------------------------------------------
    def _add_object(self, plant, mesh, X_WO: RigidTransform):
        import trimesh

        hull = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)).convex_hull
        self._tmp = tempfile.TemporaryDirectory(prefix="planning_object_")
        path = Path(self._tmp.name) / "object_hull.obj"
        hull.export(path)
        instance = plant.AddModelInstance(OBJECT_MODEL)
        body = plant.AddRigidBody("object", instance, SpatialInertia.SolidSphereWithMass(0.1,
                                                                                        0.05))
        plant.RegisterCollisionGeometry(body, RigidTransform(), Convex(str(path)), "object_hull",
                                        ProximityProperties())
        plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WO)
        return body

    # Configurations ----------------------------------------------------------------------
    def full_q(self, q_arm, q_hand8=None) -> np.ndarray:
        """The plant's position vector with the arm at ``q_arm`` and the hand at ``q_hand8``
        (8 values, HAND_JOINTS order; default: the plant's default, open)."""
        q = self.q_default.copy()
        q[self.arm_index] = np.asarray(q_arm, dtype=float)
        if q_hand8 is not None:
            q[self.hand_index] = np.asarray(q_hand8, dtype=float)
        return q

    def hand_pose(self, q_arm, q_hand8=None) -> RigidTransform:
        """X_WH of the hand frame ``bh_palm`` at ``q_arm`` [rad]."""
        context = self.plant.CreateDefaultContext()
        self.plant.SetPositions(context, self.full_q(q_arm, q_hand8))
        return self.plant.GetFrameByName(HAND_FRAME).CalcPoseInWorld(context)

    def set_hand_object(self, allowed: bool, touch: bool = False) -> None:
        """Filter (``allowed``) or check hand-object pairs in the collision checker; checked,
        with the padding of a hand meant to touch the object (``touch``:
        ``hand_object_padding``) or of a free motion (``hand_object_clearance``)."""
        if self.object_body is None:
            return
        if allowed != self._hand_object_filtered:
            for body in self.hand_bodies:
                self.checker.SetCollisionFilteredBetween(body, self.object_body, allowed)
            self._hand_object_filtered = allowed
        if not allowed and touch != self._hand_object_touch:
            padding = (self.config.hand_object_padding if touch
                       else self.config.hand_object_clearance)
            for body in self.hand_bodies:
                self.checker.SetPaddingBetween(body, self.object_body, padding)
            self._hand_object_touch = touch

    def filter_hand_object_in_context(self, diagram_context) -> None:
        """Exclude hand-object geometry pairs in a diagram context's scene graph (for IK's
        minimum-distance constraint at the grasp)."""
        if self.object_body is None:
            return
        hand_geoms = [g for b in self.hand_bodies
                      for g in self.plant.GetCollisionGeometriesForBody(b)]
        object_geoms = self.plant.GetCollisionGeometriesForBody(self.object_body)
        sg_context = self.scene_graph.GetMyMutableContextFromRoot(diagram_context)
        self.scene_graph.collision_filter_manager(sg_context).Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(hand_geoms),
                                                        GeometrySet(object_geoms)))


def _carried_instances(plant, hand, robots) -> list:
    """Model instances welded to the hand that are not robots yet (e.g. the ChArUco board the
    hand holds during calibration): they move with the arm, so they are robot bodies."""
    palm = plant.GetBodyByName(HAND_BASE_LINK, hand)
    carried = []
    for body in plant.GetBodiesWeldedTo(palm):
        instance = body.model_instance()
        if instance not in robots and instance not in carried:
            carried.append(instance)
    return carried


def _filter_base_table(plant, scene_graph, panda) -> None:
    """The base links stand on the table (link 1 only turns about the vertical axis; its
    capsule reaches below the padded table surface): exclude those pairs in the scene graph,
    so IK's distance constraint and the collision checker both ignore them."""
    if not plant.HasModelInstanceNamed(TABLE_MODEL):
        return
    table = plant.GetModelInstanceByName(TABLE_MODEL)
    table_geoms = [g for i in plant.GetBodyIndices(table)
                   for g in plant.GetCollisionGeometriesForBody(plant.get_body(i))]
    base_geoms = [g for name in (PANDA_BASE_FRAME, "panda_link1")
                  for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, panda))]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(base_geoms),
                                                    GeometrySet(table_geoms)))


class ArmCollisionChecker:
    """7-DoF view of a :class:`PlanningModel`'s checker with the hand held at ``q_hand8``
    (``motion.path_planner.ArmChecker``). Hand-object pairs are left out
    (``hand_object_allowed``: the hand holds the object or closes on it), or checked with the
    padding of a hand meant to touch the object (``hand_object_touch``: the approach and the
    grasp pose) or, by default, with the clearance of a free motion."""

    def __init__(self, model: PlanningModel, q_hand8, hand_object_allowed: bool = False,
                 hand_object_touch: bool = False):
        self.model = model
        self.q_hand8 = np.asarray(q_hand8, dtype=float)
        self.hand_object_allowed = hand_object_allowed
        self.hand_object_touch = hand_object_touch
        self.q_min, self.q_max = model.q_min, model.q_max

    def _full(self, q_arm) -> np.ndarray:
        self.model.set_hand_object(self.hand_object_allowed, self.hand_object_touch)
        return self.model.full_q(q_arm, self.q_hand8)

    def config_free(self, q) -> bool:
        return bool(self.model.checker.CheckConfigCollisionFree(self._full(q)))

    def configs_free(self, Q) -> np.ndarray:
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        full = [self._full(q) for q in Q]
        return np.array(self.model.checker.CheckConfigsCollisionFree(full), dtype=bool)

    def edge_free(self, qa, qb) -> bool:
        return bool(self.model.checker.CheckEdgeCollisionFree(self._full(qa), self._full(qb)))

    def colliding_pairs(self, q) -> list[tuple[str, str]]:
        """Names of the body pairs in collision at ``q`` (for error messages)."""
        report = self.model.checker.CalcRobotClearance(self._full(q), 0.0)
        plant = self.model.plant
        pairs = []
        for a, b, d in zip(report.robot_indices(), report.other_indices(), report.distances(),
                           strict=True):
            if d <= 0.0:
                pairs.append((plant.get_body(a).name(), plant.get_body(b).name()))
        return pairs
