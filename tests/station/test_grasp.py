"""Close-until-stall, lift 15 cm, rotate joint 7 by +90 and -90 degrees: the object stays in the
hand (ground truth ``sim.object_pose``); with the hand open the object is not lifted."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from station.arm_motion import ArmMotionConfig, arm_lift, arm_rotate_joint7, solve_hand_ik
from station.hand_primitives import hand_close_until_stall, hand_open
from station.model_authoring.panda import PANDA_READY_Q
from station.runner import StationSimulation
from station.scenario import load_scenario
from station.scene_object import object_extents

XY = (0.55, 0.05)
PALM_CLEARANCE = 0.012  # [m] palm face above the top (open knuckles and links reach 10 mm below)
LIFT = 0.15
FAST = ArmMotionConfig(speed_fraction=0.5)


def _posed_around(name: str) -> StationSimulation:
    scenario = load_scenario("no_camera")
    scenario.object.name = name
    height = object_extents(scenario.object)[2]
    scenario.object.X_WO.translation = [*XY, height / 2]
    sim = StationSimulation(scenario)
    # Hand frame +z (approach) pointing down, palm just above the object's top face.
    X_WH = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [*XY, height + PALM_CLEARANCE])
    q = solve_hand_ik(sim.plant, X_WH, PANDA_READY_Q)
    assert q is not None
    sim.set_arm_positions(q)
    sim.advance(0.05)
    return sim


def _offset_in_hand(sim) -> np.ndarray:
    X_WH = sim.plant.GetFrameByName("bh_palm").CalcPoseInWorld(
        sim.plant.GetMyContextFromRoot(sim.context))
    return (X_WH.inverse() @ sim.object_pose()).translation()


@pytest.mark.parametrize("name", ["cylinder_r3_h15", "box_6x6x12"])
def test_object_stays_in_hand_through_lift_and_rotations(name):
    sim = _posed_around(name)
    z0 = sim.object_pose().translation()[2]
    closed = hand_close_until_stall(sim)
    assert closed.success, closed.status
    assert all(closed.state.stalled[1:]), closed.state  # every finger stopped on the object
    assert all(closed.state.done)
    grip = _offset_in_hand(sim)

    lift = arm_lift(sim, LIFT, FAST)
    assert lift.success, lift.status
    assert sim.object_pose().translation()[2] - z0 == pytest.approx(LIFT, abs=0.02)
    for angle in (np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2):
        rotate = arm_rotate_joint7(sim, angle, FAST)
        assert rotate.success, rotate.status
        assert np.linalg.norm(_offset_in_hand(sim) - grip) < 0.02  # slipped < 2 cm
    assert sim.object_pose().translation()[2] - z0 > LIFT - 0.03


def test_torque_switch_breaks_away_on_contact():
    sim = _posed_around("cylinder_r3_h15")
    state = hand_close_until_stall(sim).state
    coupling = 0.84 / 2.44
    broke = [k for k in range(3) if state.breakaway[k]]
    assert broke, state
    for k in broke:  # distal closed further than the coupled ratio
        assert state.q[5 + k] > coupling * state.q[2 + k] + 0.01


def test_open_hand_does_not_lift_the_object():
    sim = _posed_around("cylinder_r3_h15")
    z0 = sim.object_pose().translation()[2]
    assert hand_open(sim).success
    assert arm_lift(sim, LIFT, FAST).success
    sim.advance(0.3)
    assert sim.object_pose().translation()[2] == pytest.approx(z0, abs=0.01)
