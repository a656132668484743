"""Contacts: face patches give their corners, fingers wrap with force closure, and the
coarse-to-fine queries find what querying every sample finds."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from grasp_frames import SIDE_GRASP, TOP_DOWN, pose

from planner.close_hand import close_hand
from planner.contacts import PATCH_KINDS, ContactDetectionConfig, all_grasp_contacts, link_proximity
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.proximity import sample_distances
from planner.quality import QualityConfig
from planner.sdf_grid import ObjectSdf


@pytest.fixture(scope="module")
def box():
    return ObjectSdf.from_mesh(trimesh.creation.box((0.06, 0.06, 0.10)))


def test_palm_flat_on_a_box_face_gives_its_corners(hand, box):
    """Palm 0.8 mm above the 6 x 6 cm top face, fingers open beside the box: one face patch on
    the palm with 3-4 contacts spread over the face, all on the top with normal +z."""
    X = pose(TOP_DOWN, [0.0, 0.0, 0.0508])
    prox = link_proximity(hand, box, hand.link_poses(X[None], np.zeros((1, 7))))
    palm = hand.link_names.index("bh_base_link")
    assert PATCH_KINDS[prox.patch_kind[0, palm]] == "face"
    contacts = all_grasp_contacts(prox)[0]
    on_palm = contacts.link == palm
    assert 3 <= on_palm.sum() <= 4
    pts = contacts.points[on_palm]
    np.testing.assert_allclose(pts[:, 2], 0.05, atol=1e-6)
    np.testing.assert_allclose(contacts.normals[on_palm], np.tile([0, 0, 1.0], (len(pts), 1)),
                               atol=1e-6)
    spread = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    assert spread.max() > 0.05  # corners of the face, not one point
    # The point-contact model keeps one contact per link.
    single = link_proximity(hand, box, hand.link_poses(X[None], np.zeros((1, 7))),
                            ContactDetectionConfig(extreme_points=False))
    assert np.sum(single.contact_link == palm) == 1


def test_symmetric_three_finger_wrap_of_a_cylinder_is_force_closure(hand, cylinder):
    """Approach along the axis of a 35 mm cylinder, spread 60 degrees (the fingers about 120
    degrees apart), palm 15 mm above the top face: the three distal links close on the side,
    no palm contact, and the grasp is force closure at mu = 0.5 from the fingers alone."""
    X = pose(TOP_DOWN, [0.0, 0.0, 0.09])
    q = np.zeros((1, 7))
    q[0, 0] = np.pi / 3
    config = EvaluationConfig(close_hand=True, workers=1, quality=QualityConfig(mu=0.5))
    ev = evaluate_grasps(hand, ObjectInfo.from_sdf(cylinder), X[None], q, config)
    contacts = ev.contacts[0]
    names = [hand.link_names[li] for li in contacts.link]
    assert set(names) == {f"bh_finger_{k}3_link" for k in (1, 2, 3)}
    angles = np.sort(np.degrees(np.arctan2(contacts.points[:, 1], contacts.points[:, 0])))
    assert np.max(np.diff(np.r_[angles, angles[0] + 360])) < 180  # they surround the axis
    assert ev.force_closure[0] and ev.epsilon[0] > 0
    # With the palm 12.5 cm above the top the fingertips close over nothing: not a grasp.
    X[2, 3] = 0.2
    high = evaluate_grasps(hand, ObjectInfo.from_sdf(cylinder), X[None], q, config)
    assert not high.force_closure[0]


def test_coarse_to_fine_distances_match_querying_every_sample(hand, cylinder, rng):
    """Random hands around the cylinder: the clusters' bound never exceeds the true minimum,
    and wherever the minimum is within the threshold it is the all-samples minimum."""
    B = 200
    X = np.stack([pose(SIDE_GRASP, [x, 0, z]) for x, z in
                  zip(rng.uniform(0.03, 0.12, B), rng.uniform(-0.1, 0.1, B), strict=True)])
    q = rng.uniform(hand.q_lower, hand.q_upper, (B, 7))
    poses = hand.link_poses(X, q)
    threshold = 0.004
    sd = sample_distances(hand, cylinder, poses, threshold)
    every = cylinder.distance(hand.surface_points(poses).reshape(-1, 3)).reshape(B, -1)
    for li in range(len(hand.link_names)):
        truth = every[:, hand.point_link == li].min(axis=1)
        assert np.all(sd.minimum[:, li] <= truth + 1e-12)
        within = truth <= threshold
        np.testing.assert_allclose(sd.minimum[within, li], truth[within], atol=1e-12)
        assert np.all(sd.near[within, li])
    assert sd.near.any() and not sd.near.all()  # both paths were taken


def test_contacts_batched_equal_single(hand, cylinder):
    X = np.stack([pose(SIDE_GRASP, [0.0358, 0, z]) for z in (-0.02, 0.0, 0.02)])
    q = close_hand(hand, cylinder, X, np.zeros((3, 7))).q
    batch = all_grasp_contacts(link_proximity(hand, cylinder, hand.link_poses(X, q)))
    for i in range(3):
        single = all_grasp_contacts(link_proximity(hand, cylinder,
                                                   hand.link_poses(X[i:i + 1], q[i:i + 1])))[0]
        np.testing.assert_array_equal(batch[i].link, single.link)
        np.testing.assert_allclose(batch[i].points, single.points, atol=1e-12)
