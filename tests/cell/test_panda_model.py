"""The Panda model: Franka's DH kinematics, limits and collision geometry."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from cell.paths import SDF_DIR

# Franka Control Interface documentation (Craig DH: a, d, alpha per joint; then the flange).
DH = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]
FLANGE_D = 0.107
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
DQ_MAX = [2.1750] * 4 + [2.6100] * 3
TAU_MAX = [87.0] * 4 + [12.0] * 3


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def craig_dh_flange(q: np.ndarray) -> np.ndarray:
    """X_link0_link8 by Craig's convention, written independently of the model generator."""
    x = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q, strict=True):
        x = x @ _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(qi) @ _trans(0, 0, d)
    return x @ _trans(0, 0, FLANGE_D)


@pytest.fixture(scope="module")
def panda():
    plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    Parser(plant).AddModels(str(SDF_DIR / "panda" / "panda_arm.sdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("panda_link0"))
    plant.Finalize()
    return plant


def test_flange_at_zero_matches_published_pose(panda):
    context = panda.CreateDefaultContext()
    panda.SetPositions(context, np.zeros(7))
    X = panda.GetFrameByName("panda_link8").CalcPoseInWorld(context)
    np.testing.assert_allclose(X.translation(), [0.088, 0, 0.926], atol=1e-12)
    np.testing.assert_allclose(X.rotation().matrix(), np.diag([1, -1, -1]), atol=1e-12)


def test_flange_matches_dh_table_at_random_configurations(panda, rng):
    context = panda.CreateDefaultContext()
    for _ in range(25):
        q = rng.uniform(Q_MIN, Q_MAX)
        panda.SetPositions(context, q)
        X = panda.GetFrameByName("panda_link8").CalcPoseInWorld(context).GetAsMatrix4()
        expected = craig_dh_flange(q)
        np.testing.assert_allclose(X[:3, 3], expected[:3, 3], atol=1e-9, rtol=0)
        np.testing.assert_allclose(X[:3, :3], expected[:3, :3], atol=1e-9, rtol=0)


def test_joint_names_and_limits(panda):
    for i in range(7):
        joint = panda.GetJointByName(f"panda_joint{i + 1}")
        assert joint.position_lower_limits()[0] == pytest.approx(Q_MIN[i])
        assert joint.position_upper_limits()[0] == pytest.approx(Q_MAX[i])
        assert joint.velocity_upper_limits()[0] == pytest.approx(DQ_MAX[i])
        actuator = panda.GetJointActuatorByName(f"panda_joint{i + 1}")
        assert actuator.effort_limit() == pytest.approx(TAU_MAX[i])
    names = {panda.get_body(b).name() for b in panda.GetBodyIndices(
        panda.GetModelInstanceByName("panda"))}
    assert names == {f"panda_link{i}" for i in range(9)}


def test_every_link_has_collision_geometry_and_mass(panda):
    for i in range(9):
        body = panda.GetBodyByName(f"panda_link{i}")
        assert len(panda.GetCollisionGeometriesForBody(body)) >= 1, body.name()
        assert body.default_mass() > 0
    total = sum(panda.GetBodyByName(f"panda_link{i}").default_mass() for i in range(1, 8))
    assert total == pytest.approx(16.062, abs=1e-3)  # Gaz et al. 2019, links 1..7


def test_ready_pose_is_collision_free_on_the_table(build_cell):
    diagram, plant, scene_graph = build_cell(("panda_bh282_table.dmd.yaml",))
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    assert query.ComputePointPairPenetration() == []
    # The arm stretched down into the table must collide: the check is not vacuous.
    plant_context = plant.GetMyContextFromRoot(context)
    q = plant.GetPositions(plant_context)
    q[:7] = [0, 1.5, 0, -0.3, 0, 1.8, 0.8]
    plant.SetPositions(plant_context, q)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    assert len(query.ComputePointPairPenetration()) > 0
