"""The torch kinematics layer equals Drake's MultibodyPlant kinematics of the same SDF file."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from pydrake.geometry import Box, Cylinder

from models.kinematics import BarrettKinematics

N_CONFIGS = 100
POS_TOL = 1e-6   # [m], the contract; float64 results agree to ~1e-15
ROT_TOL = 1e-9   # [1], per rotation-matrix entry


def _layer(hand: BarrettKinematics, q, translation, rotvec):
    as_t = [torch.tensor(a, dtype=torch.float64) for a in (q, translation, rotvec)]
    return hand(*as_t)


def _compare_with_drake(hand: BarrettKinematics, drake, grasps, seed: int) -> None:
    limits = (hand.q_lower.numpy(), hand.q_upper.numpy())
    q, translation, rotvec = grasps(N_CONFIGS, seed, limits)
    result = _layer(hand, q, translation, rotvec)
    for i in range(N_CONFIGS):
        drake.set(q[i], translation[i], rotvec[i])
        for l_idx, link in enumerate(result.link_names):
            X = result.link_poses[i, l_idx].numpy()
            X_ref = drake.link_pose(link)
            assert np.abs(X[:3, 3] - X_ref[:3, 3]).max() <= POS_TOL, (i, link)
            assert np.abs(X[:3, :3] - X_ref[:3, :3]).max() <= ROT_TOL, (i, link)
        for t_idx, tip in enumerate(result.tip_names):
            X_ref = drake.frame_pose(tip)
            assert np.abs(result.tip_positions[i, t_idx].numpy() - X_ref[:3, 3]).max() <= POS_TOL
            assert np.abs(result.tip_poses[i, t_idx, :3, :3].numpy() - X_ref[:3, :3]).max() \
                <= ROT_TOL
        X_OH = drake.frame_pose("bh_palm")
        assert np.allclose(result.approach_axis[i].numpy(), X_OH[:3, 2], atol=ROT_TOL)


def test_link_and_tip_poses_match_drake(hand, drake_hand, grasps):
    assert set(hand.link_names) == {drake_hand.plant.get_body(b).name()
                                    for b in drake_hand.plant.GetBodyIndices(
                                        drake_hand.plant.GetModelInstanceByName("bh282"))}
    _compare_with_drake(hand, drake_hand, grasps, seed=0)


def test_surface_points_follow_drake_link_poses(hand, drake_hand, grasps):
    limits = (hand.q_lower.numpy(), hand.q_upper.numpy())
    q, translation, rotvec = grasps(5, 1, limits)
    result = _layer(hand, q, translation, rotvec)
    index = result.point_link_index.numpy()
    for i in range(5):
        drake_hand.set(q[i], translation[i], rotvec[i])
        for l_idx, link in enumerate(result.link_names):
            X_OL = drake_hand.link_pose(link)
            sel = index == l_idx
            p_ref = hand.points_link[sel].numpy() @ X_OL[:3, :3].T + X_OL[:3, 3]
            n_ref = hand.normals_link[sel].numpy() @ X_OL[:3, :3].T
            assert np.abs(result.points[i, sel].numpy() - p_ref).max() <= POS_TOL
            assert np.abs(result.normals[i, sel].numpy() - n_ref).max() <= ROT_TOL


def _check_on_shape(shape, p: np.ndarray, n: np.ndarray) -> float:
    """Points p and normals n (geometry frame) lie on the shape's surface; returns its area."""
    tol = 1e-12
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        ratio = np.abs(p) / half
        assert np.all(ratio <= 1 + tol)
        face = np.argmax(ratio, axis=1)
        assert np.allclose(ratio[np.arange(len(p)), face], 1.0, atol=tol)
        expected_n = np.zeros_like(n)
        expected_n[np.arange(len(p)), face] = np.sign(p[np.arange(len(p)), face])
        assert np.allclose(n, expected_n, atol=tol)
        w, d, h = 2 * half
        return 2 * (w * d + d * h + h * w)
    assert isinstance(shape, Cylinder)
    r, half_l = shape.radius(), shape.length() / 2
    radial = np.linalg.norm(p[:, :2], axis=1)
    side = np.isclose(radial, r, atol=tol) & (np.abs(p[:, 2]) <= half_l + tol)
    cap = np.isclose(np.abs(p[:, 2]), half_l, atol=tol) & (radial <= r + tol)
    assert np.all(side ^ cap)
    assert np.allclose(n[side, :2], p[side, :2] / r, atol=1e-9) and np.allclose(n[side, 2], 0)
    assert np.allclose(n[cap], np.stack([0 * p[cap, 0], 0 * p[cap, 0], np.sign(p[cap, 2])], 1))
    return 2 * math.pi * r * (r + shape.length())


def test_points_lie_on_drake_collision_geometry_with_exact_areas(hand, drake_hand):
    index = hand.point_link_index.numpy()
    for l_idx, link in enumerate(hand.link_names):
        shapes = drake_hand.collision_shapes(link)
        assert len(shapes) == 1, link
        shape, X_LG = shapes[0]
        sel = index == l_idx
        p_L, n_L = hand.points_link[sel].numpy(), hand.normals_link[sel].numpy()
        p_G = (p_L - X_LG[:3, 3]) @ X_LG[:3, :3]
        area = _check_on_shape(shape, p_G, n_L @ X_LG[:3, :3])
        assert hand.point_area[sel].sum().item() == pytest.approx(area, rel=1e-12)
        assert np.all(hand.point_area[sel].numpy() <= hand.config.point_spacing ** 2 * 1.01)


def _modified_replacements() -> list[tuple[str, str]]:
    """Finger 1's distal link moved and tilted, a tilted and shifted palm frame, a joint frame
    offset from its child link (finger 2 proximal), another distal coupling for finger 1."""
    return [
        ('<pose relative_to="bh_finger_12_link">0.07 0 0 0 0 0.7330382858376184</pose>',
         '<pose relative_to="bh_finger_12_link">0.09 0.004 0 0 0.1 0.7</pose>'),
        ('<pose>0 0 0.084 0 0 0</pose>\n    </frame>',
         '<pose>0.01 0 0.09 0.2 0 0.1</pose>\n    </frame>'),
        ('<child>bh_finger_22_link</child>',
         '<child>bh_finger_22_link</child>\n      <pose>0.01 0.002 0 0 0 0</pose>'),
        ('<drake:mimic joint="bh_j12_joint" multiplier="0.3442622950819672" offset="0"/>',
         '<drake:mimic joint="bh_j12_joint" multiplier="0.5" offset="0.1"/>'),
    ]


def test_modified_sdf_is_followed_and_matches_drake(hand, modified_sdf, drake_factory, grasps):
    path = modified_sdf(_modified_replacements())
    changed = BarrettKinematics.from_sdf(path)
    assert changed.distal_multiplier[0] == 0.5 and changed.distal_offset[0] == 0.1
    zeros = [torch.zeros(1, n, dtype=torch.float64) for n in (7, 3, 3)]
    tips_orig, tips_new = hand(*zeros).tip_positions, changed(*zeros).tip_positions
    assert (tips_orig[0, 0] - tips_new[0, 0]).norm() > 0.01
    _compare_with_drake(changed, drake_factory(path), grasps, seed=2)


def test_equivalent_pose_rewrites_give_same_kinematics(hand, modified_sdf, drake_factory, grasps):
    """Poses relative to the model frame (implicit and explicit), via a chain of frames, and an
    axis expressed in the model frame describe the same hand."""
    c, s = math.cos(0.2), math.sin(0.2)
    rewrites = [
        ('<pose relative_to="bh_base_link">0 0 0.084 0 0 1.5707963267948966</pose>',
         '<pose>0 0 0.084 0 0 1.5707963267948966</pose>'),
        ('<pose relative_to="bh_base_link">0.025 0 0.084 0 0 -1.5707963267948966</pose>',
         '<pose relative_to="__model__">0.025 0 0.084 0 0 -1.5707963267948966</pose>'),
        ('<pose relative_to="bh_finger_12_link">0.07 0 0 0 0 0.7330382858376184</pose>',
         f'<pose relative_to="aux_b">{0.04 * c} {-0.04 * s} 0 0 0 {0.7330382858376184 - 0.2}'
         '</pose>'),
        ('<frame name="bh_finger_1_tip"',
         '<frame name="aux_a" attached_to="bh_finger_12_link"><pose>0.01 0 0 0 0 0</pose></frame>\n'
         '    <frame name="aux_b" attached_to="aux_a"><pose>0.02 0 0 0 0 0.2</pose></frame>\n'
         '    <frame name="bh_finger_1_tip"'),
        ('<child>bh_finger_32_link</child>\n      <axis>\n        <xyz>0 0 1.0</xyz>',
         '<child>bh_finger_32_link</child>\n      <axis>\n'
         '        <xyz expressed_in="__model__">1 0 0</xyz>'),
    ]
    path = modified_sdf(rewrites)
    rewritten = BarrettKinematics.from_sdf(path)
    q, translation, rotvec = grasps(20, 3, (hand.q_lower.numpy(), hand.q_upper.numpy()))
    ref, new = _layer(hand, q, translation, rotvec), _layer(rewritten, q, translation, rotvec)
    assert torch.allclose(ref.link_poses, new.link_poses, atol=1e-12)
    assert torch.allclose(ref.points, new.points, atol=1e-12)
    _compare_with_drake(rewritten, drake_factory(path), grasps, seed=4)
