"""The training data's table checks use the postures the hand really has (pre-flexed where open
fingers would reach into the table; the arrival posture opened by the gap), and the symmetry
augmentation finds the turns an object is symmetric under."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from cell.barrett import DISTAL_COUPLING, opened_posture
from grasp_data.config import GraspSearchConfig
from grasp_data.symmetry import rotated_about_vertical, vertical_symmetry
from grasp_data.table_checks import (
    arrival_clear,
    lowest_height,
    preflex_to_clear,
    upright_table_plane,
)
from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf

CONFIG = GraspSearchConfig()


@pytest.fixture(scope="module")
def hand():
    return PlannerHand()


def _side_grasp(height: float, roll: float = 0.0) -> np.ndarray:
    """A hand approaching along +x (palm at x = -0.06), its palm centre ``height`` above the
    table plane z = 0; ``roll`` about the approach axis."""
    z = np.array([1.0, 0.0, 0.0])
    x = np.array([0.0, math.cos(roll), math.sin(roll)])
    X = np.eye(4)
    X[:3, 0], X[:3, 1], X[:3, 2] = x, np.cross(z, x), z
    X[:3, 3] = [-0.06, 0.0, height]
    return X


def test_a_side_approach_low_on_the_table_is_pre_flexed_not_dropped(hand):
    plane = np.array([0.0, 0.0, 1.0, 0.0])
    # Open flat, the fingers stand out in the palm's plane: with the palm's centre 8 cm above
    # the table (its edge 3.5 cm), a finger reaches 7.7 cm into it, or the spread knuckles a
    # few mm when rolled a quarter turn; pre-flexed, both clear it.
    X = np.stack([_side_grasp(0.08, roll) for roll in (0.0, math.pi / 2)])
    q = np.zeros((2, 7))
    q[:, 0] = 0.3
    assert np.any(lowest_height(hand, X, q, plane) < CONFIG.table_clearance)
    X_kept, q_kept = preflex_to_clear(hand, plane, X, q, CONFIG)
    assert len(X_kept) == 2
    gap = lowest_height(hand, X_kept, q_kept, plane)
    assert np.all(gap >= CONFIG.table_clearance)
    flexed = q_kept[:, 1:4].min(axis=1)
    assert np.all((flexed == 0.0) | (flexed >= CONFIG.table_preflex_step - 1e-12))
    # Pre-flexed by the least step that clears: one step less does not.
    for Xi, qi in zip(X_kept, q_kept, strict=True):
        level = qi[1:4].max()
        np.testing.assert_allclose(qi[4:], np.where(qi[1:4] > 0, DISTAL_COUPLING * qi[1:4], 0))
        if level > 0:
            less = qi.copy()
            less[1:4] = np.maximum(0.0, level - CONFIG.table_preflex_step)
            less[4:] = DISTAL_COUPLING * less[1:4]
            assert lowest_height(hand, Xi[None], less[None], plane)[0] < CONFIG.table_clearance
    # A hand whose palm is below the table cannot be saved by the fingers: dropped.
    X_low, _ = preflex_to_clear(hand, plane, _side_grasp(0.03)[None], q[:1], CONFIG)
    assert len(X_low) == 0


def test_the_arrival_posture_is_checked_at_the_approach_start_too(hand):
    plane = np.array([0.0, 0.0, 1.0, 0.0])
    # A top grasp, palm 15 cm above the table, approaching straight down: clear both ways.
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X[:3, 3] = [0.0, 0.0, 0.15]
    q = np.array([[0.3, 1.2, 1.2, 1.2, 0.5, 0.5, 0.5]])
    assert arrival_clear(hand, plane, X[None], q, CONFIG).tolist() == [True]
    # The same hand approaching upwards from below the table: its approach starts below it.
    X_up = X.copy()
    X_up[:3, :3] = np.eye(3)
    X_up[:3, 3] = [0.0, 0.0, 0.02]
    assert arrival_clear(hand, plane, X_up[None], q, CONFIG).tolist() == [False]
    no_backoff = GraspSearchConfig(approach_backoff=0.0)
    assert arrival_clear(hand, plane + [0, 0, 0, 0.1], X_up[None], q, no_backoff).tolist() == \
        [True]
    # The arrival posture is the closed one opened by the gap.
    opened = np.array(opened_posture(q[0], CONFIG.pregrasp_gap))
    np.testing.assert_allclose(opened[1:4], q[0, 1:4] - CONFIG.pregrasp_gap)


@pytest.mark.parametrize("shape, expected", [
    ("cylinder", "revolution"), ("square_box", 4), ("long_box", 2), ("wedge", 0)])
def test_vertical_symmetry_of_primitives(shape, expected):
    meshes = {
        "cylinder": lambda: trimesh.creation.cylinder(0.03, 0.12, sections=64),
        "square_box": lambda: trimesh.creation.box((0.05, 0.05, 0.1)),
        "long_box": lambda: trimesh.creation.box((0.04, 0.09, 0.06)),
        "wedge": lambda: trimesh.convex.convex_hull(np.array(
            [[0, 0, 0], [0.09, 0, 0], [0, 0.05, 0], [0, 0, 0.07], [0.02, 0.03, 0.07],
             [0.05, 0.01, 0.02]], dtype=float)),
    }
    mesh = meshes[shape]()
    sdf = ObjectSdf.from_mesh(mesh)
    centre, angles = vertical_symmetry(sdf, mesh, CONFIG, np.random.default_rng(0))
    if expected == "revolution":
        assert len(angles) == CONFIG.symmetry_copies
        np.testing.assert_allclose(np.diff(angles), np.diff(angles)[0])
    elif expected == 0:
        assert len(angles) == 0
    else:
        np.testing.assert_allclose(angles, 2 * np.pi * np.arange(1, expected) / expected)
    # A grasp copied by one of the turns sits on the surface just as the original does.
    X = np.eye(4)
    X[:3, 3] = centre + [0.045, 0.01, 0.0]
    for a in angles:
        Y = rotated_about_vertical(X[None], centre, a)[0]
        assert abs(sdf.distance(Y[:3, 3][None])[0] - sdf.distance(X[:3, 3][None])[0]) < 0.003
        np.testing.assert_allclose(Y[2, 3], X[2, 3])
        np.testing.assert_allclose(Y[:3, :3] @ Y[:3, :3].T, np.eye(3), atol=1e-12)


def test_upright_table_plane_is_under_the_lowest_vertex():
    mesh = trimesh.creation.box((0.05, 0.05, 0.1))
    plane = upright_table_plane(mesh.vertices)
    np.testing.assert_allclose(plane, [0, 0, 1, 0.05])


def test_palm_candidates_whose_fingers_start_inside_the_object_are_dropped(hand):
    """The open fingers lie in the palm's plane, the spread knuckles standing 1 cm out of it: a
    palm on a sphere's surface has them clear (the surface falls away) and is kept as it is; a
    palm on a box's face has the knuckles in the box and is dropped."""
    from grasp_data.grasps import fingers_clear_of_object
    from planner.proximity import sample_distances

    fingers = [i for i, n in enumerate(hand.link_names) if n != "bh_base_link"]
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.03)
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.06))
    X = np.tile(np.eye(4), (2, 1, 1))
    q = np.zeros((2, 7))
    q[1, 0] = 0.8  # a wider spread too
    for mesh, kept in ((sphere, 2), (box, 0)):
        sdf = ObjectSdf.from_mesh(mesh)
        X[:, :3, 3] = [0.0, 0.0, mesh.bounds[0, 2] - 0.001]  # palm 1 mm below, facing +z
        before = sample_distances(hand, sdf, hand.link_poses(X, q), 0.0).minimum
        X_kept, q_kept = fingers_clear_of_object(hand, sdf, X, q)
        assert len(X_kept) == kept
        if mesh is sphere:
            assert before[:, fingers].min() >= 0.0
            np.testing.assert_array_equal(q_kept, q)
            np.testing.assert_array_equal(X_kept, X)
        else:
            assert before[:, fingers].min() < -0.005


def test_the_sampler_stops_after_stale_batches_when_batches_keep_nothing(hand):
    """With an interpenetration limit no grasp meets, no batch keeps a grasp, so the search
    ends after ``stale_batches`` batches, not ``max_batches``; with 0 it tries them all."""
    from grasp_data.grasps import find_object_grasps
    from planner.evaluate import ObjectInfo

    mesh = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh))
    for stale, batches in ((1, 1), (0, 3)):
        config = GraspSearchConfig(target=5, batch=20, max_batches=3, stale_batches=stale,
                                   max_interpenetration_cm3=-1.0, symmetry_copies=0)
        found = find_object_grasps(hand, info, mesh, config, np.random.default_rng(0))
        assert len(found) == 0
        assert found.candidates["sampler"] <= batches * config.batch
        assert found.candidates["sampler"] > (batches - 1) * config.batch
    with pytest.raises(Exception, match="stale_kept"):
        GraspSearchConfig(stale_kept=0)
