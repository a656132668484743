"""Close-until-stall, lift 15 cm, rotate joint 7 by +90 and -90 degrees, every arm motion planned
and checked by ``planner.motion`` and streamed at 1 kHz: the object stays in the hand (ground
truth ``sim.object_pose``); with the hand open the object is not lifted."""

from __future__ import annotations

import numpy as np
import pytest

from cell.barrett import DISTAL_COUPLING, HAND_FRAME
from planner.motion import PlanningModel, check_command_stream
from planner.motion.setup import pose_hand_over_object
from station.hand_primitives import hand_close_until_stall, hand_open
from station.runner import StationSimulation
from station.scenario import load_scenario
from station.scene_object import object_extents
from station.streaming import CommandStream, UncheckedMotionError
from trial.sequences import SequenceConfig, close_lift_rotate, lift_hand

XY = (0.55, 0.05)
PALM_CLEARANCE = 0.012  # [m] palm face above the top (open knuckles and links reach 10 mm below)
LIFT = 0.15


def _posed_around(name: str):
    scenario = load_scenario("no_camera")
    scenario.object.name = name
    height = object_extents(scenario.object)[2]
    scenario.object.X_WO.translation = [*XY, height / 2]
    sim = StationSimulation(scenario)
    model = PlanningModel.for_scenario(scenario)
    # Hand frame +z (approach) pointing down, palm just above the object's top face.
    ik = pose_hand_over_object(sim, scenario, PALM_CLEARANCE, model)
    assert ik.success, ik.status
    sim.advance(0.05)
    return sim, model


def _offset_in_hand(sim) -> np.ndarray:
    X_WH = sim.plant.GetFrameByName(HAND_FRAME).CalcPoseInWorld(
        sim.plant.GetMyContextFromRoot(sim.context))
    return (X_WH.inverse() @ sim.object_pose()).translation()


@pytest.mark.parametrize("name", ["cylinder_r3_h15", "box_6x6x12"])
def test_object_stays_in_hand_through_lift_and_rotations(name):
    sim, model = _posed_around(name)
    z0 = sim.object_pose().translation()[2]
    closed = hand_close_until_stall(sim)
    assert closed.success, closed.status
    assert all(closed.state.stalled[1:]), closed.state  # every finger stopped on the object
    assert all(closed.state.done)
    grip = _offset_in_hand(sim)

    stream = CommandStream(sim)
    config = SequenceConfig(lift=LIFT)
    lift = lift_hand(sim, model, stream, config)
    assert lift.success, lift.status
    assert sim.object_pose().translation()[2] - z0 == pytest.approx(LIFT, abs=0.02)
    result = close_lift_rotate(sim, model, stream, SequenceConfig(lift=0.0))
    assert result.success, result.status  # closing again keeps the stall; rotations
    assert np.linalg.norm(_offset_in_hand(sim) - grip) < 0.02  # slipped < 2 cm
    assert sim.object_pose().translation()[2] - z0 > LIFT - 0.03
    t, Q = stream.arrays()  # every command sent passes Franka's limits at 1 kHz
    assert check_command_stream(t, Q).success


def test_torque_switch_breaks_away_on_contact():
    sim, _ = _posed_around("cylinder_r3_h15")
    state = hand_close_until_stall(sim).state
    broke = [k for k in range(3) if state.breakaway[k]]
    assert broke, state
    for k in broke:  # distal closed further than the coupled ratio
        assert state.q[5 + k] > DISTAL_COUPLING * state.q[2 + k] + 0.01


def test_open_hand_does_not_lift_the_object():
    sim, model = _posed_around("cylinder_r3_h15")
    z0 = sim.object_pose().translation()[2]
    assert hand_open(sim).success
    assert lift_hand(sim, model, CommandStream(sim), SequenceConfig(lift=LIFT)).success
    sim.advance(0.3)
    assert sim.object_pose().translation()[2] == pytest.approx(z0, abs=0.01)


def test_stream_refuses_a_trajectory_not_checked_at_its_period():
    sim, model = _posed_around("cylinder_r3_h15")
    from planner.motion import plan_joint_motion

    goal = sim.panda_q() + np.array([0, 0, 0, 0, 0, 0, 0.2])
    (motion,) = plan_joint_motion(model, sim.panda_q(), goal).motions
    stream = CommandStream(sim, period=2e-3)  # checked at 1 kHz, not at 500 Hz
    with pytest.raises(UncheckedMotionError, match="refusing"):
        stream.play(motion.trajectory, 0.0)
    motion.trajectory.checked_period = None
    with pytest.raises(UncheckedMotionError):
        CommandStream(sim).play(motion.trajectory, 0.0)
    t, Q = stream.arrays()
    assert np.all(Q == Q[0])  # nothing was sent
