"""The Barrett BH8-282 model: joints, couplings, masses, frames and fingertip contact."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from cell.paths import SDF_DIR

HAND = str(SDF_DIR / "barrett" / "bh282.sdf")
# BH8-series kinematics (Barrett): lengths [m], distal bend [rad].
AW, A1, A2, A3, DW, D3, PHI3 = 0.025, 0.050, 0.070, 0.050, 0.084, 0.0095, np.radians(42)
ACTIVE = ["bh_j11_joint", "bh_j21_joint", "bh_j12_joint", "bh_j22_joint", "bh_j32_joint",
          "bh_j13_joint", "bh_j23_joint", "bh_j33_joint"]


def barrett_tip(k: int, spread: float, prox: float, dist: float) -> np.ndarray:
    """Fingertip of finger k in the base frame, from the published per-finger formula."""
    r, j = (-1, 1, 0)[k - 1], (1, 1, -1)[k - 1]
    th1 = r * spread - j * np.pi / 2
    th2, th3 = prox, dist + PHI3
    reach = A1 + A2 * np.cos(th2) + A3 * np.cos(th2 + th3) - D3 * np.sin(th2 + th3)
    height = A2 * np.sin(th2) + A3 * np.sin(th2 + th3) + D3 * np.cos(th2 + th3)
    return np.array([r * AW + reach * np.cos(th1), reach * np.sin(th1), DW + height])


@pytest.fixture(scope="module")
def hand():
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(HAND)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("bh_base_link"))
    plant.Finalize()
    return plant


def _set(plant, context, spread, prox, dist):
    for name, value in [("bh_j11_joint", spread), ("bh_j21_joint", spread)] + [
            (f"bh_j{k}2_joint", prox[k - 1]) for k in (1, 2, 3)] + [
            (f"bh_j{k}3_joint", dist[k - 1]) for k in (1, 2, 3)]:
        plant.GetJointByName(name).set_angle(context, value)


def test_joints_limits_and_couplings(hand):
    assert hand.num_positions() == 8
    assert sorted(hand.GetJointByName(n).name() for n in ACTIVE) == sorted(ACTIVE)
    assert hand.GetJointByName("bh_j31_joint").type_name() == "weld"
    limits = {"1": (0, np.pi), "2": (0, 2.44), "3": (0, 0.84)}
    for name in ACTIVE:
        joint = hand.GetJointByName(name)
        lo, hi = limits[name[5]]
        assert joint.position_lower_limits()[0] == pytest.approx(lo)
        assert joint.position_upper_limits()[0] == pytest.approx(hi)
    assert hand.num_constraints() == 4  # F2 spread = F1 spread; three distal couplings


def test_mass_matches_spec_sheet(hand):
    context = hand.CreateDefaultContext()
    assert hand.CalcTotalMass(context) == pytest.approx(0.98, abs=1e-9)


def test_palm_frame_and_fingertips_follow_published_kinematics(hand, rng):
    context = hand.CreateDefaultContext()
    X_palm = hand.GetFrameByName("bh_palm").CalcPoseInWorld(context)
    np.testing.assert_allclose(X_palm.translation(), [0, 0, DW], atol=1e-12)
    for _ in range(30):
        spread, prox, dist = rng.uniform(0, np.pi), rng.uniform(0, 2.44, 3), rng.uniform(0, .84, 3)
        _set(hand, context, spread, prox, dist)
        for k in (1, 2, 3):
            tip = hand.GetFrameByName(f"bh_finger_{k}_tip").CalcPoseInWorld(context)
            np.testing.assert_allclose(tip.translation(), barrett_tip(k, spread, prox[k - 1],
                                                                      dist[k - 1]), atol=1e-12)


def test_closing_moves_fingertips_towards_the_approach_axis(hand):
    context = hand.CreateDefaultContext()
    _set(hand, context, 0.0, [0, 0, 0], [0, 0, 0])
    open_tip = hand.GetFrameByName("bh_finger_3_tip").CalcPoseInWorld(context).translation()
    _set(hand, context, 0.0, [1.2] * 3, [0.4] * 3)
    closed_tip = hand.GetFrameByName("bh_finger_3_tip").CalcPoseInWorld(context).translation()
    assert closed_tip[2] > open_tip[2] + 0.05  # moves out along +z (approach)
    assert abs(closed_tip[1]) < abs(open_tip[1])  # and in towards the palm axis


def test_sap_enforces_the_couplings_in_simulation():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.002, discrete_contact_approximation="sap"), builder)
    Parser(plant).AddModels(HAND)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("bh_base_link"),
                     RigidTransform([0, 0, 0.3]))
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
    u = np.zeros(plant.num_actuated_dofs())
    for name, torque in [("bh_j11_joint", 0.3), ("bh_j12_joint", 0.5), ("bh_j22_joint", 0.4),
                         ("bh_j32_joint", 0.6)]:
        actuator = plant.GetJointActuatorByName(name)
        u[int(actuator.input_start())] = torque
    plant.get_actuation_input_port().FixValue(context, u)
    simulator.AdvanceTo(0.3)
    q = {n: plant.GetJointByName(n).get_angle(context) for n in ACTIVE}
    assert q["bh_j12_joint"] > 0.2  # it really moved
    assert q["bh_j21_joint"] == pytest.approx(q["bh_j11_joint"], abs=2e-3)
    for k in (1, 2, 3):
        assert q[f"bh_j{k}3_joint"] == pytest.approx(0.84 / 2.44 * q[f"bh_j{k}2_joint"], abs=2e-3)


def test_fingertip_touch_is_a_contact(hand):
    """The tip frame lies on the distal link's collision surface, so a touch there is seen."""
    from pydrake.geometry import SceneGraph

    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    scene_graph = builder.AddSystem(SceneGraph())
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(
        plant.get_source_id()))
    builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
    Parser(plant).AddModels(HAND)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("bh_base_link"))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    _set(plant, plant_context, 0.5, [1.0, 0.8, 0.6], [0.3, 0.2, 0.1])
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    for k in (1, 2, 3):
        tip = plant.GetFrameByName(f"bh_finger_{k}_tip").CalcPoseInWorld(plant_context)
        distances = {inspector.GetName(inspector.GetFrameId(d.id_G)): d.distance
                     for d in query.ComputeSignedDistanceToPoint(tip.translation(), 0.01)}
        assert distances[f"bh282::bh_finger_{k}3_link"] == pytest.approx(0.0, abs=1e-9)
