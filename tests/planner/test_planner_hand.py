"""The grasp-analysis hand: its numpy link poses are the kinematics layer's."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from planner.hand import PlannerHand


def test_numpy_link_poses_equal_the_kinematics_layer(rng):
    hand = PlannerHand()
    B = 64
    X = np.tile(np.eye(4), (B, 1, 1))
    X[:, :3, :3] = Rotation.random(B, random_state=2).as_matrix()
    X[:, :3, 3] = rng.normal(size=(B, 3))
    q = rng.uniform(hand.q_lower - 0.2, hand.q_upper + 0.2, (B, 7))  # some beyond the limits
    with torch.no_grad():
        layer = hand.kinematics.link_poses(torch.from_numpy(q),
                                           torch.from_numpy(X[:, :3, 3].copy()),
                                           torch.from_numpy(X[:, :3, :3].copy())).numpy()
    np.testing.assert_allclose(hand.link_poses(X, q), layer, atol=1e-12)
    single = hand.link_poses(X[5], q[5])
    np.testing.assert_allclose(single[0], layer[5], atol=1e-12)


def test_distance_and_gradient_in_one_query_equal_the_two(rng):
    import trimesh

    from planner.sdf_grid import ObjectSdf

    sdf = ObjectSdf.from_mesh(trimesh.creation.box((0.05, 0.08, 0.1)))
    points = rng.uniform(-0.15, 0.15, (500, 3))  # inside, outside, and beyond the grid
    d, g = sdf.distance_gradient(points)
    np.testing.assert_allclose(d, sdf.distance(points), atol=1e-7)
    np.testing.assert_allclose(g, sdf.gradient(points), atol=1e-7)
