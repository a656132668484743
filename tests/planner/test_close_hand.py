"""Close-hand stops each finger at contact (with breakaway), never penetrating beyond tolerance."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from grasp_frames import SIDE_GRASP, pose

from planner.close_hand import STOP_REASONS, CloseHandConfig, close_hand
from planner.contacts import link_proximity
from planner.errors import GraspInputError
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.sdf_grid import ObjectSdf


def _finger_distances(hand, sdf, X, q):
    prox = link_proximity(hand, sdf, hand.link_poses(X[None], q[None]))
    names = hand.link_names
    return {n: prox.distance[0, names.index(n)] for n in names}


def test_fingers_wrap_a_cylinder_and_stop_at_contact(hand, cylinder):
    """Palm 5 mm from a 35 mm cylinder, fingers across its axis: all three close to contact."""
    X = pose(SIDE_GRASP, [0.04, 0, 0])
    result = close_hand(hand, cylinder, X[None], np.zeros((1, 7)))
    assert result.success[0]
    assert all("contact" in r for r in result.reasons(0))
    assert np.all(result.q[0, 1:4] > 0.8)  # fingers really closed
    d = _finger_distances(hand, cylinder, X, result.q[0])
    for k in (1, 2, 3):
        touching = min(d[f"bh_finger_{k}2_link"], d[f"bh_finger_{k}3_link"])
        assert -CloseHandConfig().penetration_tolerance <= touching <= 0.0015
    assert result.penetration[0] <= CloseHandConfig().penetration_tolerance


def test_fingers_close_to_their_limits_when_nothing_is_in_reach(hand, cylinder):
    X = pose(SIDE_GRASP, [0.5, 0, 0])
    result = close_hand(hand, cylinder, X[None], np.zeros((1, 7)))
    np.testing.assert_allclose(result.q[0, 1:], hand.q_upper[1:], atol=1e-12)
    assert result.reasons(0) == ("joint_limit",) * 3 and result.success[0]


def test_breakaway_distal_keeps_closing_after_proximal_contact(hand):
    """A thin rod 40 mm out along finger 3's proximal link, 45 degrees into its sweep: only the
    proximal link can reach it, so it stops there and the distal link curls on alone."""
    rod = trimesh.creation.cylinder(0.005, 0.3, sections=48)
    # Hand frame at x = 0.075: finger 3's proximal joint is at (0.075, 0.05, 0) and its link
    # sweeps from +y towards -x; the rod sits at radius 0.04, angle 45 degrees from that joint.
    rod.apply_translation([0.075 - 0.04 * np.sin(np.pi / 4), 0.05 + 0.04 * np.cos(np.pi / 4), 0])
    sdf = ObjectSdf.from_mesh(rod)
    X = pose(SIDE_GRASP, [0.075, 0, 0])
    result = close_hand(hand, sdf, X[None], np.zeros((1, 7)))
    reasons = result.reasons(0)
    assert reasons[2].startswith("breakaway"), reasons
    assert reasons[:2] == ("joint_limit", "joint_limit")  # fingers 1, 2 meet nothing
    assert result.q[0, 6] > hand.distal_coupling[2] * result.q[0, 3] + 0.05
    assert 0.2 < result.q[0, 3] < np.pi / 4
    assert result.success[0]


def test_start_in_collision_is_flagged(hand, cylinder):
    X = pose(SIDE_GRASP, [0.075, 0, 0])
    block = trimesh.creation.box((0.03, 0.03, 0.03))
    block.apply_translation([0.075, 0.085, 0])  # around finger 3's proximal link
    result = close_hand(hand, ObjectSdf.from_mesh(block), X[None], np.zeros((1, 7)))
    assert result.reasons(0)[2] == "start_in_collision"
    assert result.q[0, 3] == 0.0 and not result.success[0]
    palm_inside = close_hand(hand, cylinder, pose(SIDE_GRASP, [0.0, 0, 0])[None],
                             np.zeros((1, 7)))
    assert not palm_inside.success[0] and palm_inside.penetration[0] > 0.01


def test_batch_equals_single_and_rejects_nan(hand, cylinder):
    X = np.stack([pose(SIDE_GRASP, [0.04, 0, z]) for z in (-0.03, 0.0, 0.03)])
    batch = close_hand(hand, cylinder, X, np.zeros((3, 7)))
    single = close_hand(hand, cylinder, X[1:2], np.zeros((1, 7)))
    np.testing.assert_allclose(batch.q[1], single.q[0], atol=1e-12)
    bad = X.copy()
    bad[0, 0, 3] = np.nan
    with pytest.raises(GraspInputError, match="NaN"):
        close_hand(hand, cylinder, bad, np.zeros((3, 7)))


def test_evaluation_of_the_wrap_grasp_is_force_closure(hand, cylinder):
    obj = ObjectInfo.from_sdf(cylinder)
    X = pose(SIDE_GRASP, [0.0358, 0, 0])  # palm 0.8 mm from the surface: a palm contact too
    ev = evaluate_grasps(hand, obj, X[None], np.zeros((1, 7)), EvaluationConfig(close_hand=True))
    contacts = ev.contacts[0]
    assert len(contacts.link) >= 3 and ev.force_closure[0] and ev.epsilon[0] > 0.05
    # Contact points lie on the cylinder's side with radial outward normals.
    radial = contacts.points[:, :2] / np.linalg.norm(contacts.points[:, :2], axis=1,
                                                     keepdims=True)
    side = np.abs(contacts.points[:, 2]) < 0.07
    np.testing.assert_allclose(np.linalg.norm(contacts.points[side, :2], axis=1), 0.035,
                               atol=2e-4)
    np.testing.assert_allclose(contacts.normals[side, :2], radial[side], atol=0.05)
    assert ev.interpenetration_cm3[0] < 0.05
    # Each finger stopped because its distal link touched the cylinder (not a limit).
    closed = close_hand(hand, cylinder, X[None], np.zeros((1, 7)))
    assert closed.reasons(0) == ("distal_contact",) * 3
    assert set(closed.reasons(0)) <= set(STOP_REASONS)


def test_evaluation_is_invariant_under_a_rigid_motion_of_object_and_grasp(hand):
    """Move the object mesh and the grasp by the same rigid motion: same epsilon, volume and
    interpenetration (up to the resampled signed-distance grid). A smooth object: at sharp
    edges the contact normal is ill-defined and epsilon may jump between the two faces."""
    from scipy.spatial.transform import Rotation

    mesh = trimesh.creation.cylinder(0.035, 0.15, sections=96)
    # Palm 0.8 mm from the surface: fingertips and palm are the contacts.
    X = np.stack([pose(SIDE_GRASP, [0.0358, 0, z]) for z in (-0.02, 0.0, 0.02)])
    q = np.zeros((3, 7))
    q[:, 0] = [0.0, 0.3, 0.6]
    motion = pose(Rotation.from_rotvec([0.4, -0.9, 0.3]).as_matrix(), [0.2, -0.1, 0.05])
    moved = mesh.copy()
    moved.apply_transform(motion)
    config = EvaluationConfig(close_hand=True, workers=1)
    base = evaluate_grasps(hand, ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh)), X, q, config)
    other = evaluate_grasps(hand, ObjectInfo.from_sdf(ObjectSdf.from_mesh(moved)), motion @ X, q,
                            config)
    assert base.force_closure.all() and other.force_closure.all()
    np.testing.assert_allclose(other.epsilon, base.epsilon, rtol=0.05)
    np.testing.assert_allclose(other.q, base.q, atol=0.02)
    np.testing.assert_allclose(other.interpenetration_cm3, base.interpenetration_cm3, atol=0.02)


def test_compiled_sweep_equals_numpy_reference(hand):
    """The compiled kernel (default) and the numpy lockstep sweep close 300 random grasps
    around a box-and-cylinder object to the same joints and stop reasons, up to the float32
    rounding of the numpy grid samples."""
    mesh = trimesh.boolean.union([trimesh.creation.box((0.05, 0.08, 0.1)),
                                  trimesh.creation.cylinder(0.03, 0.14, sections=48)],
                                 engine="manifold")
    sdf = ObjectSdf.from_mesh(mesh)
    rng = np.random.default_rng(7)
    n = 300
    X = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        # The palm (+z of H) faces the object's centre from 9-14 cm away, any roll.
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        x = np.cross(z, rng.normal(size=3))
        x /= np.linalg.norm(x)
        X[i, :3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
        X[i, :3, 3] = -z * rng.uniform(0.09, 0.14)
    q = np.zeros((n, 7))
    q[:, 0] = rng.uniform(0.0, np.pi, n)
    compiled = close_hand(hand, sdf, X, q, CloseHandConfig(compiled=True))
    reference = close_hand(hand, sdf, X, q, CloseHandConfig(compiled=False))
    same = np.all(compiled.stop_reason == reference.stop_reason, axis=1)
    assert same.mean() >= 0.99
    close = np.all(np.abs(compiled.q - reference.q) < 1e-4, axis=1)
    assert close.mean() >= 0.99
    contact = np.isin(reference.stop_reason, [0, 1]).any(axis=1)
    assert contact.sum() > 50  # the set exercises contacts, not only open-air closing
    np.testing.assert_array_equal(compiled.q[:, 0], reference.q[:, 0])  # spread is kept


def test_obstacle_plane_stops_the_fingers(hand, cylinder):
    """With nothing in reach the fingers close to their limits; a plane across the way finger
    3's tip moves stops it on the plane, in both sweeps, with none of its samples beyond it."""
    X, q = pose(SIDE_GRASP, [0.3, 0.0, 0.0]), np.zeros(7)
    free = close_hand(hand, cylinder, X, q)
    f3 = hand.fingers[2]

    def samples(qq, links=(f3.proximal, f3.distal)):
        poses = hand.link_poses(X, qq)[0]
        return np.vstack([hand.link_points(li) @ poses[li, :3, :3].T + poses[li, :3, 3]
                          for li in links])

    open_tip = samples(q, (f3.distal,)).mean(axis=0)
    closed_tip = samples(free.q[0], (f3.distal,)).mean(axis=0)
    n = -(closed_tip - open_tip) / np.linalg.norm(closed_tip - open_tip)
    plane = np.r_[n, 0.01 - (samples(q) @ n).min()]  # 1 cm ahead of the open finger
    assert closed_tip @ n + plane[3] < -0.02  # the free finger ends well beyond it
    for compiled in (True, False):
        blocked = close_hand(hand, cylinder, X, q, CloseHandConfig(compiled=compiled), plane)
        assert (samples(blocked.q[0]) @ plane[:3] + plane[3]).min() >= -1e-6
        assert blocked.q[0, 3] < free.q[0, 3] - 0.05  # finger 3's proximal joint
    with pytest.raises(GraspInputError):
        close_hand(hand, cylinder, X, q, obstacle_plane=[0.0, 0.0, 2.0, 0.0])


def test_an_empty_batch_evaluates_to_empty_results(hand, cylinder):
    info = ObjectInfo.from_sdf(cylinder)
    for compiled in (True, False):
        ev = evaluate_grasps(hand, info, np.zeros((0, 4, 4)), np.zeros((0, 7)),
                             EvaluationConfig(close_hand=True, workers=1,
                                              close=CloseHandConfig(compiled=compiled)))
        assert ev.q.shape == (0, 7) and ev.epsilon.shape == (0,) and len(ev.contacts) == 0
        assert ev.close.stop_reason.shape == (0, 3) and ev.interpenetration_cm3.shape == (0,)
