"""Multi-FinGAN's parts: the SDF volumes, the finger refinement layer, the losses, the networks,
sampling and the checkpoint. Training end to end on made data: tests/grasp_data."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from cell.barrett import PROXIMAL_MAX
from cell.taxonomy import CLASS_AVERAGE_RAD
from models.kinematics import BarrettKinematics, HandKinematicsConfig
from models.multifingan import (
    MultiFinGan,
    MultiFinGanCheckpointError,
    MultiFinGanConfig,
    MultiFinGanConfigError,
    RefinementConfig,
    SdfVolumes,
    TrainingConfig,
    prepare_image,
    sphere_rotations,
)
from models.multifingan.losses import (
    contact_loss,
    contact_vertices,
    gradient_penalty,
    interpenetration_loss,
    orientation_loss,
)
from models.multifingan.network import Discriminator
from models.multifingan.refinement import FingerRefinement
from planner.sdf_grid import ObjectSdf

DOWN = torch.tensor([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # approach -z


@pytest.fixture(scope="module")
def sphere():
    sdf = ObjectSdf.from_mesh(trimesh.creation.icosphere(3, 0.04))
    return sdf, SdfVolumes.from_sdfs([sdf])


@pytest.fixture(scope="module")
def kinematics():
    return BarrettKinematics.from_sdf(config=HandKinematicsConfig(check_inputs=False)).float()


def test_volume_matches_the_sdf_and_grows_outside(sphere):
    sdf, volume = sphere
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.1, 0.1, (500, 3))
    d = volume.distance(torch.tensor(points, dtype=torch.float32)[None])[0].numpy()
    np.testing.assert_allclose(d, sdf.distance(points), atol=0.002)  # 48^3 over 0.24 m
    far = volume.distance(torch.tensor([[[0.0, 0.0, 1.0]]]))[0, 0].item()
    assert far == pytest.approx(0.96, abs=0.01)


def test_refinement_closes_each_finger_to_the_offset(sphere, kinematics):
    _, volume = sphere
    refine = FingerRefinement(kinematics, RefinementConfig())
    T = torch.tensor([[0.0, 0.0, 0.11], [0.0, 0.0, 0.5]], requires_grad=True)
    R = DOWN.repeat(2, 1, 1)
    q0 = torch.zeros(2, 7)
    q0[:, 0] = 0.3
    spread = q0[:, :1].clone().requires_grad_(True)
    q = refine(torch.cat([spread, q0[:, 1:]], 1), R, T, volume)
    near, far = q[0].detach(), q[1].detach()
    assert torch.all(near[1:4] > 0.5) and torch.all(near[1:4] < PROXIMAL_MAX)
    np.testing.assert_allclose(far[1:4].numpy(), PROXIMAL_MAX, atol=1e-6)  # nothing in reach
    hand = kinematics(q[:1], T[:1], R[:1])
    d = volume.distance(hand.points.contiguous())[0]
    for finger in (1, 2, 3):
        mask = kinematics.finger_point_mask(finger, "proximal") | \
            kinematics.finger_point_mask(finger, "distal")
        gap = d[mask].min().item()
        assert -0.0015 < gap < RefinementConfig().offset, (finger, gap)
    # Gradients reach the pose and the spread through the refined hand, not the chosen angles.
    assert torch.autograd.grad(q[:, 1:].sum(), T, retain_graph=True, allow_unused=True)[0] \
        is None
    d.min().backward()
    assert T.grad is not None and torch.any(T.grad[0] != 0) and spread.grad is not None


def test_losses(sphere, kinematics):
    _, volume = sphere
    d = torch.tensor([[0.02, -0.01, 0.001], [0.0, 0.0, 0.03]])
    near = torch.tensor([[0.001, 0.02, 0.001], [0.002, 0.03, 0.04], [-0.001, 0.0, 0.01]])
    assert contact_vertices(near, 0.005, 0.6).tolist() == [0]      # near in 3 of 3 grasps
    assert contact_vertices(near, 0.005, 0.3).tolist() == [0, 1, 2]  # each in >= 1 of 3
    np.testing.assert_allclose(contact_loss(d, torch.tensor([0, 2])).numpy(), [0.0105, 0.015])
    area = torch.tensor([1e-4, 2e-4, 1e-4])
    np.testing.assert_allclose(interpenetration_loss(d, area).numpy(), [0.02, 0.0], atol=1e-9)
    R = DOWN[None]
    assert orientation_loss(R, torch.tensor([[0.0, 0.0, 0.1]]), torch.zeros(1, 3)).item() \
        == pytest.approx(0.0, abs=1e-6)
    assert orientation_loss(R, torch.tensor([[0.0, 0.0, -0.1]]), torch.zeros(1, 3)).item() \
        == pytest.approx(2.0, abs=1e-6)
    critic = Discriminator(MultiFinGanConfig().network)
    real, fake = torch.randn(8, 7), torch.randn(8, 7)
    assert gradient_penalty(critic, real, fake).item() >= 0.0


def test_sampling_gives_grasps_on_the_object_in_its_frame(sphere):
    _, volume = sphere
    model = MultiFinGan(MultiFinGanConfig())
    crop = np.zeros((256, 256, 4), np.float32)
    crop[..., 3] = 0.8
    mask = np.zeros((256, 256), bool)
    mask[100:150, 100:150] = True
    image = prepare_image(crop, mask, 0.05)
    assert image.shape == (5, 256, 256) and np.all(image[4][mask] == 1.0)
    X_OV = np.eye(4)
    X_OV[:3, :3] = DOWN.numpy()  # the view's frame turned against the object's
    out = model.sample(np.stack([image, image]), np.array([[0.0, 0.0, 0.8]] * 2),
                       np.array([[0.08] * 3] * 2), np.stack([X_OV, X_OV]), volume, 6,
                       np.random.default_rng(0))
    assert len(out) == 12 and out.X_OH.shape == (12, 4, 4) and out.q.shape == (12, 7)
    np.testing.assert_allclose(out.X_OH[:, :3, :3].transpose(0, 2, 1) @ out.X_OH[:, :3, :3],
                               np.tile(np.eye(3), (12, 1, 1)), atol=1e-5)
    # Untrained, each palm starts in front of the object along its approach axis.
    approach = out.X_OH[:, :3, 2]
    to_centre = -out.X_OH[:, :3, 3]
    cos = np.sum(approach * to_centre, 1) / np.linalg.norm(to_centre, axis=1)
    assert np.all(cos > 0.9)
    assert np.all(out.q_pregrasp[:, 1:] <= out.q[:, 1:]) and np.all(out.q_pregrasp >= 0.0)
    assert set(out.timings) >= {"encode", "generate", "refine", "total"}
    averages = np.array(CLASS_AVERAGE_RAD)
    assert np.all(np.isin(out.grasp_class, np.arange(len(averages))))


def test_sphere_rotations_cover_the_sphere():
    R = sphere_rotations(110, np.random.default_rng(1))
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (110, 1, 1)),
                               atol=1e-9)
    assert abs(R[:, :, 2].mean(axis=0)).max() < 0.05  # approach axes all around


def test_checkpoint_round_trip_and_errors(tmp_path):
    model = MultiFinGan(MultiFinGanConfig())
    model.contact_index = torch.tensor([1, 5, 9])
    path = model.save(tmp_path / "m.pt", {"note": "test"})
    loaded = MultiFinGan.load(path)
    assert loaded.record == {"note": "test"} and loaded.contact_index.tolist() == [1, 5, 9]
    image = torch.randn(2, 5, 256, 256)
    with torch.no_grad():
        a = model.net.classifier(model.net.encoder(image))
        b = loaded.net.classifier(loaded.net.encoder(image))
    np.testing.assert_allclose(a.numpy(), b.numpy(), atol=0.05)  # half-precision weights
    with pytest.raises(MultiFinGanCheckpointError, match="train_multifingan"):
        MultiFinGan.load(tmp_path / "missing.pt")
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(MultiFinGanCheckpointError, match="not a readable"):
        MultiFinGan.load(tmp_path / "bad.pt")
    with pytest.raises(MultiFinGanConfigError):
        TrainingConfig(epochs=2, constant_epochs=3)
