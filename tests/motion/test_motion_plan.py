"""The planning model, IK and the trial's arm motion plan (motion.plan); the ranking rule that
orders the candidates it tries is tested in tests/planner/test_ranking.py."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.math import RigidTransform, RotationMatrix
from stop_counter import StopAfter  # tests/stop_counter.py

from cell.panda import PANDA_Q_MAX
from motion import (
    ArmCollisionChecker,
    GraspCandidate,
    IkConfig,
    MotionPlanConfig,
    PathPlannerConfig,
    PlanningModel,
    check_command_stream,
    hand_q8,
    plan_grasp_motion,
    plan_joint_motion,
    preshape,
    solve_hand_ik,
)
from motion.errors import MotionInputError
from station.scenario import Scenario

CYLINDER_AT = np.array([0.55, 0.05, 0.075])
"""Centre [m] of a 6 cm x 15 cm cylinder standing on the table."""


@pytest.fixture(scope="module")
def model():
    scenario = Scenario()
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.15, sections=48)
    return PlanningModel(scenario.directives, scenario.board.X_WB.GetDeterministicValue(), mesh,
                         RigidTransform(CYLINDER_AT))


def _top_grasp(height_above_top=0.015):
    """Palm facing down above the cylinder, fingers half closed around it."""
    X_OH = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0, 0, 0.075 + height_above_top])
    q = np.array([0.0, 1.2, 1.2, 1.2, 0.4, 0.4, 0.4])
    return GraspCandidate(X_OH.GetAsMatrix4(), q, q + [0, 0.15, 0.15, 0.15, 0.05, 0.05, 0.05])


def test_ready_configuration_is_free_and_table_collisions_are_found(model):
    checker = ArmCollisionChecker(model, hand_q8(np.zeros(7)))
    assert checker.config_free(model.q_ready)
    down = model.q_ready.copy()
    down[1] = 1.5  # shoulder forward: the hand goes through the table
    assert not checker.config_free(down)
    assert ("bh_base_link", "table_top") in checker.colliding_pairs(down)


def test_hand_object_pairs_are_checked_unless_allowed(model):
    q_hand = hand_q8([0.0, 1.2, 1.2, 1.2, 0.4, 0.4, 0.4])
    X_WH = RigidTransform(RotationMatrix.MakeXRotation(np.pi), CYLINDER_AT + [0, 0, 0.06])
    q = solve_hand_ik(model, X_WH, model.q_ready, q_hand, hand_object_allowed=True).q
    assert q is not None  # the palm 1.5 cm inside the top: only hand-object contact
    assert ArmCollisionChecker(model, q_hand, hand_object_allowed=True).config_free(q)
    assert not ArmCollisionChecker(model, q_hand, hand_object_allowed=False).config_free(q)
    strict = ArmCollisionChecker(model, q_hand, hand_object_allowed=False)
    refused = solve_hand_ik(model, X_WH, model.q_ready, q_hand, hand_object_allowed=True,
                            checker=strict)
    assert refused.status == "in_collision" and "-object" in refused.detail
    # The collision is the hand's pose itself: no restart can help, so none is tried.
    assert refused.attempts == 1


def test_free_motions_keep_clear_of_the_object_and_only_a_touching_hand_may_touch(model):
    """The palm 5 mm above the cylinder's top (nothing touches): inside the free-motion
    clearance (1 cm), outside the touching tolerance; 1 mm inside the top: only a touching hand
    (the approach, the grasp pose) accepts it. The checker's mode may change between calls."""
    config = model.config
    assert config.hand_object_clearance >= 0.005 > 0 > config.hand_object_padding
    q_hand = hand_q8(np.zeros(7))
    poses = {}
    for name, gap in (("above", 0.005), ("inside", -0.001)):
        X_WH = RigidTransform(RotationMatrix.MakeXRotation(np.pi),
                              CYLINDER_AT + [0, 0, 0.075 + gap])
        poses[name] = solve_hand_ik(model, X_WH, model.q_ready, q_hand,
                                    hand_object_allowed=True).q
        assert poses[name] is not None
    free = ArmCollisionChecker(model, q_hand)
    touching = ArmCollisionChecker(model, q_hand, hand_object_touch=True)
    for _ in range(2):  # alternating modes on the one shared model
        assert not free.config_free(poses["above"])
        assert touching.config_free(poses["above"])
        assert touching.config_free(poses["inside"]) and not free.config_free(poses["inside"])


def test_ik_reaches_the_pose_within_tolerance(model):
    X_WH = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.45, -0.1, 0.3])
    result = solve_hand_ik(model, X_WH, model.q_ready, hand_q8(np.zeros(7)))
    assert result.success, result.status
    # Within Franka's limits less the planning margin.
    assert np.all(result.q >= model.q_min - 1e-9) and np.all(result.q <= model.q_max + 1e-9)
    assert np.all(model.q_max < np.array(PANDA_Q_MAX))
    X = model.hand_pose(result.q)
    assert np.linalg.norm(X.translation() - X_WH.translation()) < 1.5e-3
    angle = RotationMatrix(X.rotation().inverse() @ X_WH.rotation()).ToAngleAxis().angle()
    assert angle < 0.011


def test_ik_rejects_bad_input(model):
    with pytest.raises(MotionInputError):
        solve_hand_ik(model, np.full((4, 4), np.nan), model.q_ready, hand_q8(np.zeros(7)))
    with pytest.raises(MotionInputError):
        hand_q8([0.0, 1.0])


def test_a_stop_ends_an_ik_solve_from_inside_and_changes_nothing_otherwise(model):
    """The stop is read at every evaluation of the solver's program: a stop on the k-th read
    ends the solve there (``stopped``); never requested, the IK gives the same answers bit
    for bit (a pose it reaches, one it cannot: the grasp pose under the table)."""
    q_hand = hand_q8(np.zeros(7))
    reached = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.45, -0.1, 0.3])
    below = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.55, 0.05, -0.1])
    for X_WH in (reached, below):
        plain = solve_hand_ik(model, X_WH, model.q_ready, q_hand)
        never = StopAfter()
        read = solve_hand_ik(model, X_WH, model.q_ready, q_hand, should_stop=never)
        assert never.reads > 1 + read.attempts  # inside the solves, not only between them
        assert (read.status, read.attempts) == (plain.status, plain.attempts)
        assert (read.q is None and plain.q is None) or np.array_equal(read.q, plain.q)
    assert plain.status == "no_solution" and plain.attempts == 1 + IkConfig().restarts
    for k in (1, 2, 40):
        stop = StopAfter(k)
        result = solve_hand_ik(model, below, model.q_ready, q_hand, should_stop=stop)
        assert result.status == "stopped" and not result.success and result.q is None
        assert stop.reads == k
        assert result.attempts == (0 if k == 1 else 1)  # before the first solve, or in it


def test_a_stop_ends_grasp_planning_between_preshapes_and_inside_ik(model):
    """The grasp pose under the table: IK fails for every pre-shape. A stop before the first
    candidate, inside its first IK or after the first pre-shape failed ends planning there
    (``stopped``, at the read that said so); the failed pre-shapes before it are kept."""
    below = RigidTransform([0.55, 0.05, -0.2])
    never = StopAfter()
    plain = plan_grasp_motion(model, model.q_ready, below, [_top_grasp()],
                              should_stop=never)
    assert plain.status.startswith("no_reachable_grasp") and len(plain.attempts) == 3
    for k, failed in ((1, 0), (3, 0), (never.reads // 2, None)):
        stop = StopAfter(k)
        result = plan_grasp_motion(model, model.q_ready, below, [_top_grasp()],
                                   should_stop=stop)
        assert result.status == "stopped" and not result.success and stop.reads == k
        assert result.attempts == plain.attempts[:len(result.attempts)]
        assert failed is None or len(result.attempts) == failed


def test_preshape_opens_the_fingers_and_couples_the_distal_joints():
    q = preshape([0.3, 1.2, 0.2, 0.9, 0.5, 0.5, 0.5], opening=0.5)
    np.testing.assert_allclose(q[:4], [0.3, 0.7, 0.0, 0.4])
    np.testing.assert_allclose(q[4:], q[1:4] * 0.84 / 2.44)


def test_goal_in_collision_or_out_of_limits_is_a_typed_failure(model):
    down = model.q_ready.copy()
    down[1] = 1.5
    result = plan_joint_motion(model, model.q_ready, down)
    assert not result.success and result.status == "goal_in_collision"
    assert result.motions == []
    beyond = model.q_ready.copy()
    beyond[3] = 0.5  # joint 4 must stay below -0.0698 rad
    result = plan_joint_motion(model, model.q_ready, beyond)
    assert not result.success and result.status == "goal_out_of_limits"
    assert result.motions == []


def test_unreachable_grasp_is_reported_per_candidate(model):
    far = RigidTransform([1.6, 0.0, 0.3])  # 1.6 m away: beyond the Panda's reach
    result = plan_grasp_motion(model, model.q_ready, far, [_top_grasp()])
    assert not result.success
    assert result.status.startswith("no_reachable_grasp")
    # Screened out once for all pre-shapes (opening None), before any IK.
    assert [(a["phase"], a["opening"]) for a in result.attempts] == [("approach", None)]
    assert result.attempts[0]["reason"].startswith("out_of_reach")
    # Within the reach radius but not in that orientation (palm down at 0.85 m, level with
    # the base): kinematics alone rule it out, no collision-checked IK is run.
    result = plan_grasp_motion(model, model.q_ready, RigidTransform([0.85, 0.0, 0.2]),
                               [_top_grasp()])
    assert result.attempts == [{"index": 0, "opening": None, "phase": "approach",
                                "reason": "ik: unreachable (kinematics alone)"}]
    assert "1 screened out by kinematics" in result.status
    # Reachable by kinematics but only through the table: the full IK fails per pre-shape.
    below = RigidTransform([0.55, 0.05, -0.2])  # under the table
    result = plan_grasp_motion(model, model.q_ready, below, [_top_grasp()])
    assert not result.success
    assert [a["opening"] for a in result.attempts] == list(MotionPlanConfig().preshape_openings)
    assert {a["reason"] for a in result.attempts} == {"ik: no_solution"}
    assert result.chosen_index is None and result.motions == []
    # Without the screen the same unreachable pose costs a full IK per pre-shape.
    result = plan_grasp_motion(model, model.q_ready, RigidTransform([0.85, 0.0, 0.2]),
                               [_top_grasp()], config=MotionPlanConfig(screen=False))
    assert len(result.attempts) == 3 and all(a["opening"] is not None for a in result.attempts)


def test_preshape_whose_hand_is_in_the_table_is_skipped_without_ik(model):
    # The palm of the top grasp sits at the table's surface (away from the model's cylinder and
    # the board): reachable by kinematics, but the hand itself intersects the table, whatever
    # the arm does.
    in_table = RigidTransform([0.45, 0.25, -0.075 - 0.015])
    result = plan_grasp_motion(model, model.q_ready, in_table, [_top_grasp()])
    assert not result.success
    assert [a["opening"] for a in result.attempts] == list(MotionPlanConfig().preshape_openings)
    for attempt in result.attempts:
        assert attempt["reason"].startswith("ik: hand pose in collision (")
        assert "table" in attempt["reason"]
    assert result.timings["ik"] == 0.0  # no collision-checked IK was run


def test_top_grasp_plan_has_every_phase_and_respects_franka_limits(model):
    candidates = [_top_grasp(height_above_top=-0.30), _top_grasp()]  # first: palm inside
    config = MotionPlanConfig()
    result = plan_grasp_motion(model, model.q_ready, RigidTransform(CYLINDER_AT), candidates,
                               order=[0, 1], config=config)
    assert result.success, (result.status, result.attempts)
    assert result.chosen_index == 1 and result.attempts[0]["index"] == 0
    assert all(result.phases.values())
    names = [m.name for m in result.motions]
    assert names == ["pregrasp", "approach", "lift", "return", "rotate_plus", "rotate_back",
                     "rotate_minus", "rotate_home"]
    motions = {m.name: m for m in result.motions}
    np.testing.assert_allclose(motions["pregrasp"].trajectory.q_start, model.q_ready)
    np.testing.assert_allclose(motions["rotate_home"].trajectory.q_end, model.q_ready)
    # The approach is a straight line of the hand ending at the grasp pose.
    _, Q = motions["approach"].trajectory.sample(0.01)
    p = np.array([model.hand_pose(q).translation() for q in Q])
    start, end = p[0], result.X_WH_grasp.translation()
    assert np.linalg.norm(p[-1] - end) < 2e-3
    axis = (end - start) / np.linalg.norm(end - start)
    off_line = np.linalg.norm((p - start) - np.outer((p - start) @ axis, axis), axis=1)
    assert off_line.max() < 3e-3
    assert np.linalg.norm(end - start) == pytest.approx(config.pregrasp_distance, abs=2e-3)
    # The lift rises by lift_height.
    lift_end = model.hand_pose(motions["lift"].trajectory.q_end).translation()
    assert lift_end[2] - end[2] == pytest.approx(config.lift_height, abs=2e-3)
    # Every motion's 1 kHz command stream, and all of them back to back, within the limits.
    streams = [m.trajectory.sample(1e-3)[1] for m in result.motions]
    for motion, Q in zip(result.motions, streams, strict=True):
        check = check_command_stream(np.arange(len(Q)) * 1e-3, Q)
        assert check.success, (motion.name, check.status)
    Q = np.vstack(streams)
    assert check_command_stream(np.arange(len(Q)) * 1e-3, Q).success


def _free_configuration(model, checker, rng) -> np.ndarray:
    """A uniformly drawn collision-free arm configuration within the planning limits."""
    while True:
        q = rng.uniform(model.q_min, model.q_max)
        if checker.config_free(q):
            return q


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_random_collision_free_moves_stay_free_and_within_franka_limits(model, seed):
    """Property: for random collision-free start/goal pairs, a successful plan (RRT-Connect path
    + timing) is collision-free along its samples and its 1 kHz stream within every limit; a
    failure is a typed status with no motion."""
    rng = np.random.default_rng(seed)
    checker = ArmCollisionChecker(model, hand_q8(np.zeros(7)))
    start, goal = (_free_configuration(model, checker, rng) for _ in range(2))
    config = MotionPlanConfig(path=PathPlannerConfig(timeout=2.0, attempts=1, seed=seed % 1000))
    result = plan_joint_motion(model, start, goal, config=config)
    if not result.success:
        assert result.status in ("no_path", "invalid_path") and result.motions == []
        return
    trajectory = result.motions[0].trajectory
    np.testing.assert_array_equal(trajectory.q_start, start)
    np.testing.assert_array_equal(trajectory.q_end, goal)
    t, Q = trajectory.sample(1e-3)
    check = check_command_stream(t, Q)
    assert check.success, check.status
    # Edges are checked at discrete steps (0.02 rad), so between two checks the padded
    # geometry may be grazed; the padding (1 cm to the environment) is the margin for that.
    # Along the samples, the padded clearance stays above -1 mm: the real geometry is >= 9 mm
    # from the environment and never penetrates itself by more than 1 mm.
    clearance = [min(model.checker.CalcRobotClearance(model.full_q(q, checker.q_hand8),
                                                      0.02).distances(),
                     default=np.inf) for q in Q[::20]]
    assert min(clearance) > -1e-3


def test_random_moves_mostly_plan(model):
    """The property test above accepts a typed failure; this bounds how often that happens:
    of 30 seeded random collision-free start/goal pairs in the cell, at least 27 plan (a
    planner that fails everything passes the property, not this)."""
    rng = np.random.default_rng(2026)
    checker = ArmCollisionChecker(model, hand_q8(np.zeros(7)))
    results = []
    for k in range(30):
        start, goal = (_free_configuration(model, checker, rng) for _ in range(2))
        config = MotionPlanConfig(path=PathPlannerConfig(timeout=2.0, attempts=1, seed=k))
        results.append(plan_joint_motion(model, start, goal, config=config))
    planned = sum(r.success for r in results)
    assert planned >= 27, [r.status for r in results if not r.success]
