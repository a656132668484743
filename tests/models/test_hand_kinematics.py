"""Properties of the torch Barrett kinematics layer: gradients, dtypes, devices, limits, errors,
surface samples and couplings (the comparison with Drake is in test_hand_kinematics_drake.py)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from models import HandModelError, KinematicsInputError, ModelsError
from models.kinematics import (
    BarrettKinematics,
    HandKinematicsConfig,
    analytic_area,
    axis_angle_to_matrix,
    default_sdf_path,
    matrix_to_axis_angle,
)

F64 = torch.float64


def _inputs(hand, n: int, seed: int, grasps, dtype=F64, **kw):
    q, t, r = grasps(n, seed, (hand.q_lower.numpy(), hand.q_upper.numpy()))
    return [torch.tensor(a, dtype=dtype, **kw) for a in (q, t, r)]


def _subset(hand: BarrettKinematics, stride: int = 151, poses: bool = True):
    """A function of (q, t, r) returning link poses, tips, approach axis and every stride-th
    surface point and normal: enough to check every output's gradient path, cheaply."""
    def f(q, t, r):
        res = hand(q, t, r)
        out = (res.tip_positions, res.approach_axis, res.points[:, ::stride],
               res.normals[:, ::stride])
        return (res.link_poses, *out) if poses else out
    return f


def test_gradcheck_joints_and_axis_angle_pose(hand, grasps):
    q, t, r = _inputs(hand, 3, 10, grasps)
    r[1] = 1e-7 * torch.tensor([0.3, -0.2, 0.9], dtype=F64)   # near the zero angle
    r[2] = 0.0                                              # exactly zero
    args = [x.clone().requires_grad_(True) for x in (q, t, r)]
    assert torch.autograd.gradcheck(_subset(hand), args, fast_mode=True)
    near_zero = [x[1:].detach().clone().requires_grad_(True) for x in args]
    assert torch.autograd.gradcheck(_subset(hand, 997, poses=False), near_zero, fast_mode=False)


def test_gradcheck_rotation_matrix_input(hand, grasps):
    q, t, r = _inputs(hand, 2, 11, grasps)
    args = [x.requires_grad_(True) for x in (q, t, axis_angle_to_matrix(r))]
    assert torch.autograd.gradcheck(_subset(hand), args, fast_mode=True)


def test_axis_angle_conversions():
    rotvec = Rotation.random(50, random_state=5).as_rotvec()
    rotvec[:4] = [[0, 0, 0], [1e-9, 0, 0], [0, 3e-3, -1e-3], [0, 0, 9.9e-3]]  # around the switch
    v = torch.tensor(rotvec, dtype=F64)
    R = axis_angle_to_matrix(v)
    assert torch.allclose(R, torch.tensor(Rotation.from_rotvec(rotvec).as_matrix()), atol=1e-14)
    assert torch.allclose(matrix_to_axis_angle(R), v, atol=1e-12)
    just_below, just_above = (torch.tensor([[x, 0.0, 0.0]], dtype=F64) for x in (0.00999, 0.01001))
    assert torch.allclose(axis_angle_to_matrix(just_below), torch.tensor(
        Rotation.from_rotvec(just_below.numpy()).as_matrix()), atol=1e-16)
    assert torch.allclose(axis_angle_to_matrix(just_above), torch.tensor(
        Rotation.from_rotvec(just_above.numpy()).as_matrix()), atol=1e-16)
    generic = R[4:7].detach().clone().requires_grad_(True)
    assert torch.autograd.gradcheck(matrix_to_axis_angle, (generic,))
    v32 = torch.tensor([[1e-4, 0.0, 0.0], [0.0, 0.0, 0.0]], requires_grad=True)
    axis_angle_to_matrix(v32).sum().backward()
    assert torch.isfinite(v32.grad).all()


def test_float32_matches_float64_and_pose_forms_agree(hand, grasps):
    q, t, r = _inputs(hand, 64, 12, grasps)
    ref = hand(q, t, r)
    assert ref.points.dtype == F64
    low = hand(q.float(), t.float(), r.float())
    assert low.points.dtype == torch.float32 and low.link_poses.dtype == torch.float32
    assert (low.points.double() - ref.points).abs().max() < 1e-5
    assert (low.tip_positions.double() - ref.tip_positions).abs().max() < 1e-5
    by_matrix = hand(q, t, axis_angle_to_matrix(r))
    assert torch.allclose(by_matrix.points, ref.points, atol=1e-14)
    assert torch.allclose(ref.hand_pose[:, :3, 3], t)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA not available")
def test_cuda_matches_cpu(hand, grasps):
    q, t, r = _inputs(hand, 16, 13, grasps)
    ref = hand(q, t, r)
    gpu = BarrettKinematics.from_sdf().to("cuda")
    for dtype, tol in ((F64, 1e-12), (torch.float32, 1e-5)):
        args = [x.to("cuda", dtype).requires_grad_(True) for x in (q, t, r)]
        res = gpu(*args)
        assert res.points.device.type == "cuda" and res.palm_mask.device.type == "cuda"
        assert (res.points.double().cpu() - ref.points).abs().max() < tol
        res.points.sum().backward()
        assert torch.isfinite(args[0].grad).all()


def test_joint_limits_read_from_sdf_and_policy(hand):
    assert hand.q_lower.tolist() == [0.0] * 7
    assert hand.q_upper.tolist() == pytest.approx([math.pi] + [2.44] * 3 + [0.84] * 3)
    q = torch.tensor([[-0.2, 1.0, 2.6, 0.5, 0.9, 0.3, -0.1]], dtype=F64, requires_grad=True)
    zeros = torch.zeros(1, 3, dtype=F64)
    assert not hand.within_limits(q).item()
    clamped = hand.clamp_to_limits(q)
    assert clamped.tolist() == [pytest.approx([0.0, 1.0, 2.44, 0.5, 0.84, 0.3, 0.0])]
    assert hand.within_limits(clamped).item()
    # forward() does not clamp: out-of-limit q gives other poses and gradients reach every joint
    free = hand(q, zeros, zeros)
    assert not torch.allclose(free.tip_positions, hand(clamped, zeros, zeros).tip_positions)
    free.tip_positions.sum().backward()
    assert (q.grad[0, [0, 2, 4, 6]] != 0).all()
    excess = torch.tensor([0.2, 0.0, 0.16, 0.0, 0.06, 0.0, 0.1], dtype=F64)
    penalty = hand.limit_violation(q)
    assert penalty.item() == pytest.approx(float((excess ** 2).sum()))
    (grad,) = torch.autograd.grad(penalty.sum(), q)
    assert torch.allclose(grad[0], 2 * excess * torch.tensor([-1, 0, 1, 0, 1, 0, -1.0], dtype=F64))
    assert hand.limit_violation(clamped).item() == 0.0
    clamping = BarrettKinematics.from_sdf(config=HandKinematicsConfig(clamp_joints=True))
    assert torch.allclose(clamping(q, zeros, zeros).points, hand(clamped, zeros, zeros).points)


def test_coupled_joints_use_sdf_multiplier(hand, modified_sdf):
    assert hand.distal_multiplier == pytest.approx((0.84 / 2.44,) * 3)
    proximal = torch.tensor([[0.5, 1.0, 2.0]], dtype=F64)
    q = hand.coupled_joints(torch.tensor([0.3], dtype=F64), proximal)
    expected = [0.3, 0.5, 1.0, 2.0, *(0.84 / 2.44 * proximal[0]).tolist()]
    assert q.tolist() == [pytest.approx(expected)]
    path = modified_sdf([('<drake:mimic joint="bh_j32_joint" multiplier="0.3442622950819672"',
                          '<drake:mimic joint="bh_j32_joint" multiplier="0.25"')])
    other = BarrettKinematics.from_sdf(path)
    assert other.coupled_joints(torch.zeros(1, 1, dtype=F64), proximal)[0, 6].item() == 0.5


def test_surface_groups_masks_and_areas(hand, grasps):
    for link in hand.link_names:
        sel = hand.link_point_mask(link)
        area = sum(analytic_area(c) for c in hand.spec.collisions[link])
        assert hand.point_area[sel].sum().item() == pytest.approx(area, rel=1e-12)
    parts = [hand.finger_point_mask(k, p) for k in (1, 2, 3)
             for p in ("knuckle", "proximal", "distal")]
    palm = hand.link_point_mask("bh_base_link")
    assert int(sum(m.sum() for m in parts) + palm.sum()) == hand.num_points
    assert hand.palm_mask.any() and not (hand.palm_mask & ~palm).any()
    assert not (hand.pad_mask & (palm | parts[0] | parts[3] | parts[6])).any()
    q, t, r = _inputs(hand, 4, 14, grasps)
    res = hand(q, t, r)
    palm_n = res.normals[:, res.palm_mask]
    assert torch.allclose(palm_n, res.approach_axis[:, None].expand_as(palm_n), atol=1e-12)
    # palm front face: in the plane of H, i.e. zero height along the approach axis
    height = ((res.points[:, res.palm_mask] - t[:, None]) * res.approach_axis[:, None]).sum(-1)
    assert height.abs().max() < 1e-12
    pad_y = res.link_poses[:, res.point_link_index[res.pad_mask], :3, 1]
    assert torch.allclose(res.normals[:, res.pad_mask], pad_y, atol=1e-12)
    finer = BarrettKinematics.from_sdf(config=HandKinematicsConfig(point_spacing=0.002))
    assert finer.num_points > 3 * hand.num_points
    assert finer.point_area.sum().item() == pytest.approx(hand.point_area.sum().item())


def test_input_errors(hand):
    z = torch.zeros(2, 3, dtype=F64)
    q = torch.zeros(2, 7, dtype=F64)
    with pytest.raises(KinematicsInputError, match=r"expected shape B×7, got \(2, 6\)"):
        hand(torch.zeros(2, 6, dtype=F64), z, z)
    with pytest.raises(KinematicsInputError, match=r"translation: expected shape 2×3"):
        hand(q, torch.zeros(3, 3, dtype=F64), z)
    with pytest.raises(KinematicsInputError, match=r"rotation \(matrices\): expected shape 2×3×3"):
        hand(q, z, torch.zeros(2, 4, 4, dtype=F64))
    with pytest.raises(KinematicsInputError, match="one dtype"):
        hand(q.float(), z, z)
    with pytest.raises(KinematicsInputError, match=r"NaN/inf.*\['q'\]"):
        hand(torch.full((2, 7), math.nan, dtype=F64), z, z)
    with pytest.raises(KinematicsInputError, match="proximal"):
        hand.coupled_joints(torch.zeros(2, dtype=F64), torch.zeros(2, 2, dtype=F64))
    with pytest.raises(ModelsError):
        hand(q, z, torch.tensor([[math.inf, 0, 0], [0, 0, 0]], dtype=F64))


def test_model_errors(tmp_path, modified_sdf):
    missing = tmp_path / "nope.sdf"
    with pytest.raises(HandModelError, match=str(missing)):
        BarrettKinematics.from_sdf(missing)
    with pytest.raises(HandModelError, match="unknown joint 'bh_j99_joint'"):
        BarrettKinematics.from_sdf(config=HandKinematicsConfig(
            q_joints=("bh_j99_joint", *HandKinematicsConfig().q_joints[1:])))
    with pytest.raises(HandModelError, match="unknown frame 'no_palm'"):
        BarrettKinematics.from_sdf(config=HandKinematicsConfig(hand_frame="no_palm"))
    knuckle = re.search(r'<collision name="bh_finger_11_link_collision">.*?</collision>',
                        default_sdf_path().read_text(), re.S).group(0)
    as_mesh = re.sub(r"<geometry>.*?</geometry>",
                     "<geometry><mesh><uri>x.obj</uri></mesh></geometry>", knuckle, flags=re.S)
    cases = [
        ((knuckle, as_mesh), "bh_finger_11_link_collision"),
        (('<joint name="bh_j31_joint" type="fixed">', '<joint name="bh_j31_joint" type="ball">'),
         "bh_j31_joint"),
        (('<pose relative_to="bh_finger_12_link">0.07', '<pose relative_to="nowhere">0.07'),
         "nowhere"),
        (('<drake:mimic joint="bh_j11_joint" multiplier="1.0" offset="0"/>', ''), "bh_j21_joint"),
    ]
    for i, ((old, new), needle) in enumerate(cases):
        with pytest.raises(HandModelError, match=needle):
            BarrettKinematics.from_sdf(modified_sdf([(old, new)], name=f"bad{i}.sdf"))


def test_buffers_follow_module_to_and_results_are_deterministic(hand):
    other = BarrettKinematics.from_sdf()
    assert torch.equal(other.points_link, hand.points_link)
    single = BarrettKinematics.from_sdf().to(torch.float32)
    assert single.points_link.dtype == torch.float32
    assert single.point_link_index.dtype == torch.long
    assert np.isclose(single.point_area.sum().item(), hand.point_area.sum().item(), rtol=1e-6)
    assert hand.state_dict() == {} and list(hand.parameters()) == []


def test_spread_limits_intersect_mimicking_joint(modified_sdf):
    """bh_j21 mimics the spread with multiplier 1: its tighter limit bounds q[0] too."""
    old = ("<upper>3.141592653589793</upper>\n          <effort>1.0</effort>\n"
           "          <velocity>3.14</velocity>\n        </limit>\n        <dynamics>\n"
           "          <damping>0.05</damping>\n        </dynamics>\n      </axis>\n"
           '      <drake:mimic joint="bh_j11_joint"')
    path = modified_sdf([(old, old.replace("3.141592653589793", "1.5", 1))])
    hand = BarrettKinematics.from_sdf(path)
    assert hand.q_upper[0].item() == 1.5 and hand.q_lower[0].item() == 0.0


def test_link_poses_only_equals_forward(hand):
    gen = torch.Generator().manual_seed(5)
    q = torch.rand(6, 7, generator=gen, dtype=F64)
    t = torch.rand(6, 3, generator=gen, dtype=F64)
    r = torch.rand(6, 3, generator=gen, dtype=F64)
    assert torch.equal(hand.link_poses(q, t, r), hand(q, t, r).link_poses)
