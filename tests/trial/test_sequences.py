"""Close-until-stall, lift 15 cm, rotate joint 7 by +90 and -90 degrees, every arm motion planned
and checked by ``motion`` and streamed at 1 kHz: the object stays in the hand (ground
truth ``sim.object_pose``); with the hand open the object is not lifted."""

from __future__ import annotations

import numpy as np
import pytest

from cell.barrett import DISTAL_COUPLING, HAND_FRAME
from motion import PlanningModel, check_command_stream
from motion.setup import pose_hand_over_object
from station.hand_primitives import hand_close_until_stall, hand_open
from station.scenario import load_scenario
from station.scene_object import object_extents
from station.streaming import CommandStream, UncheckedMotionError
from station.twin.runner import StationSimulation
from trial.judge import SimJudge
from trial.sequences import SequenceConfig, close_lift_rotate, lift_hand, rotate_joint7

XY = (0.55, 0.05)
PALM_CLEARANCE = 0.012  # [m] palm face above the top (open knuckles and links reach 10 mm below)
LIFT = 0.15


def _posed_around(name: str, clearance: float = PALM_CLEARANCE, density: float | None = None):
    scenario = load_scenario("no_camera")
    scenario.object.name = name
    if density is not None:
        scenario.object.density = density
    height = object_extents(scenario.object)[2]
    scenario.object.X_WO.translation = [*XY, height / 2]
    sim = StationSimulation(scenario)
    model = PlanningModel.for_scenario(scenario)
    # Hand frame +z (approach) pointing down, palm just above the object's top face.
    ik = pose_hand_over_object(sim, scenario, clearance, model)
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
    judge = SimJudge(sim, name, phases=("lift", "rotate_plus", "rotate_minus"))
    judge.observe("close")
    lift = lift_hand(sim, model, stream, config)
    assert lift.success, lift.status
    assert sim.object_pose().translation()[2] - z0 == pytest.approx(LIFT, abs=0.02)
    judge.observe("lift")
    result = close_lift_rotate(sim, model, stream, SequenceConfig(lift=0.0), judge)
    assert result.success, result.status  # closing again keeps the stall; rotations
    verdict = judge.result()  # a wrap: held through every phase
    assert verdict.success and verdict.status == "held", verdict.status
    assert all(judge.phases[p].hand_links >= 3 for p in ("lift", "rotate_plus", "rotate_minus"))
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
    from motion import plan_joint_motion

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


def test_judge_fails_a_two_finger_pinch_that_pivots_in_the_fingers():
    """Fingers 1 and 3 pinch a 1.3 kg box near its top: as point contacts epsilon is 0 (two
    points cannot resist a torque about the line through them), with the pads' contact patches
    small (only the patches' width resists that torque); lifting, the box swings about that line but
    stays between the fingertips above the table, which a judge looking only at the height and
    the distance to the palm at the end calls a success. The protocol's judge sees it turn in
    the hand and fails the lift."""
    from planner.contacts import ContactDetectionConfig
    from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
    from planner.hand import PlannerHand
    from planner.sdf_grid import ObjectSdf
    from trial.perception_stage import true_object_mesh

    sim, model = _posed_around("box_6x6x12", clearance=0.02, density=3000.0)
    judge = SimJudge(sim, "box_6x6x12")
    closed = hand_close_until_stall(sim, fingers=(1, 3))
    assert closed.success and closed.state.grasp_q[2] == pytest.approx(0.0, abs=0.01)
    judge.observe("close")
    X_OH = (sim.object_pose().inverse() @ sim.frame_pose(HAND_FRAME)).GetAsMatrix4()
    scenario = load_scenario("no_camera")
    scenario.object.name = "box_6x6x12"
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(true_object_mesh(scenario.object)))
    hand, q = PlannerHand(), np.array([closed.state.grasp_q])
    points = evaluate_grasps(hand, info, X_OH[None], q, EvaluationConfig(
        close_hand=False, contact=ContactDetectionConfig(extreme_points=False)))
    assert points.epsilon[0] == 0.0 and not points.force_closure[0]
    patches = evaluate_grasps(hand, info, X_OH[None], q, EvaluationConfig(close_hand=False))
    assert patches.epsilon[0] < 0.05  # a weak grasp (a wrap of a cylinder scores ~0.2)

    stream, config = CommandStream(sim), SequenceConfig(lift=LIFT)
    assert lift_hand(sim, model, stream, config).success
    for phase in ("lift", "return"):  # no return move in this short protocol
        judge.observe(phase)
    for phase, angle in (("rotate_plus", np.pi / 2), ("rotate_back", -np.pi / 2),
                         ("rotate_minus", -np.pi / 2)):
        assert rotate_joint7(sim, model, stream, angle, config).success
        judge.observe(phase)
    result = judge.result()
    assert not result.success and result.failed_phase == "lift", result.status
    assert "slipped" in result.status and judge.phases["lift"].slip_rotation > 1.0
    end = judge.phases["rotate_minus"]  # what an end-only judge would have seen: success
    assert end.rise > 0.05 and end.palm_distance < 0.25 and end.hand_links >= 2
