"""The grasp-shape numbers: approach kinds against the table's up, the palm's gap to the surface,
the shares of classes and palm contacts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planner.errors import GraspInputError
from planner.grasp_stats import approach_kind, grasp_shape_stats, palm_gap
from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf


def _pose(z_axis, position=(0.0, 0.0, 0.0)) -> np.ndarray:
    z = np.asarray(z_axis, float) / np.linalg.norm(z_axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, 0], X[:3, 1], X[:3, 2], X[:3, 3] = x, np.cross(z, x), z, position
    return X


def test_approach_kinds_split_at_45_degrees_from_vertical():
    down, up = [0, 0, -1], [0, 0, 1]
    X = np.stack([_pose(down), _pose([1, 0, -1.01]), _pose([1, 0, -0.99]), _pose([1, 0, 0]),
                  _pose([1, 0, 1.01]), _pose(up)])
    assert approach_kind(X, [0, 0, 1]).tolist() == [0, 0, 1, 1, 2, 2]
    # Another up direction turns the kinds with it.
    assert approach_kind(X[:1], [1, 0, 0]).tolist() == [1]
    with pytest.raises(GraspInputError, match="up direction"):
        approach_kind(X, [0, 0, 0])


def test_palm_gap_is_the_palm_faces_distance_to_the_object():
    hand = PlannerHand()
    sdf = ObjectSdf.from_mesh(trimesh.creation.icosphere(3, 0.04))
    X = np.stack([_pose([0, 0, -1], (0, 0, 0.04 + gap)) for gap in (0.01, 0.03)])
    q = np.zeros((2, 7))
    gaps = palm_gap(hand, sdf, X, q)
    np.testing.assert_allclose(gaps, [0.01, 0.03], atol=0.002)
    assert len(palm_gap(hand, sdf, np.zeros((0, 4, 4)), np.zeros((0, 7)))) == 0


def test_shape_stats_shares():
    X = np.stack([_pose([0, 0, -1]), _pose([0, 0, -1]), _pose([1, 0, 0]), _pose([0, 0, 1])])
    out = grasp_shape_stats(X, [0, 0, 1], np.array([0.0, 0.01, 0.02, 0.03]),
                            np.array([True, False, False, False]), np.array([0, 0, 6, 6]))
    assert out["n"] == 4
    assert (out["from_above"], out["from_side"], out["from_below"]) == (0.5, 0.25, 0.25)
    assert out["palm_contact"] == 0.25
    assert out["palm_gap_m"]["q50"] == pytest.approx(0.015)
    assert out["classes"]["small_wrap"] == 0.5 and out["classes"]["pinch"] == 0.5
    empty = grasp_shape_stats(np.zeros((0, 4, 4)), [0, 0, 1])
    assert empty["n"] == 0 and empty["from_above"] is None and empty["classes"] is None
