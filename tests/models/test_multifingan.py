"""Multi-FinGAN's parts: the SDF volumes, the finger refinement layer, the losses, the networks,
sampling and the checkpoint. Training end to end on made data: tests/grasp_data."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import trimesh
from stop_counter import StopAfter  # tests/stop_counter.py

from cell.barrett import DISTAL_COUPLING, HAND_BASE_LINK, PROXIMAL_MAX
from cell.taxonomy import CLASS_AVERAGE_RAD
from models.errors import ModelsStopped
from models.kinematics import BarrettKinematics, HandKinematicsConfig
from models.multifingan import (
    MultiFinGan,
    MultiFinGanCheckpointError,
    MultiFinGanConfig,
    MultiFinGanConfigError,
    RefinementConfig,
    SamplingConfig,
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


def test_refinement_stops_the_fingers_on_the_table_as_on_the_object(kinematics):
    """A 4 cm cube on the table, the palm 3 cm above it: open flat fingers sweep down into the
    table before they reach the cube; with the table given they stop within the offset above
    it, in any frame the hand is expressed in."""
    mesh = trimesh.creation.box((0.04, 0.04, 0.04))
    volume = SdfVolumes.from_sdfs([ObjectSdf.from_mesh(mesh)])
    refine = FingerRefinement(kinematics, RefinementConfig())
    T, q0 = torch.tensor([[0.0, 0.0, 0.05]]), torch.zeros(1, 7)
    table = torch.tensor([[0.0, 0.0, 1.0, 0.02]])  # z = -0.02, under the cube
    free = refine(q0, DOWN[None], T, volume)
    stopped = refine(q0, DOWN[None], T, volume, table_O=table)
    low_free = kinematics(free, T, DOWN[None]).points[0, :, 2].min().item()
    low = kinematics(stopped, T, DOWN[None]).points[0, :, 2].min().item()
    assert low_free < -0.03  # without the table the fingers pass through it
    assert -0.02 - 0.0015 < low < -0.02 + RefinementConfig().offset
    assert torch.all(stopped[0, 1:4] < free[0, 1:4])
    # The same hand in a frame F turned and shifted against O: the same fingers.
    X_OF = torch.eye(4)[None]
    c, s_ = math.cos(0.7), math.sin(0.7)
    X_OF[0, :3, :3] = torch.tensor([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
    X_OF[0, :3, 3] = torch.tensor([0.01, -0.02, 0.03])
    R_F = X_OF[0, :3, :3].T @ DOWN
    T_F = (X_OF[0, :3, :3].T @ (T[0] - X_OF[0, :3, 3]))[None]
    in_F = refine(q0, R_F[None], T_F, volume, None, X_OF, table)
    np.testing.assert_allclose(in_F.numpy(), stopped.numpy(), atol=0.06)  # one sweep step


def test_losses(sphere, kinematics):
    _, volume = sphere
    d = torch.tensor([[0.02, -0.01, 0.001], [0.0, 0.0, 0.03]])
    near = torch.tensor([[0.001, 0.02, 0.001], [0.002, 0.03, 0.04], [-0.001, 0.0, 0.01]])
    assert contact_vertices(near, 0.005, 0.6).tolist() == [0]      # near in 3 of 3 grasps
    assert contact_vertices(near, 0.005, 0.3).tolist() == [0, 1, 2]  # each in >= 1 of 3
    np.testing.assert_allclose(contact_loss(d, torch.tensor([0, 2])).numpy(), [0.0105, 0.015])
    # Within the dead zone a vertex counts as touching; beyond it, the distance past it.
    np.testing.assert_allclose(contact_loss(d, torch.tensor([0, 2]), 0.01).numpy(),
                               [0.005, 0.01], atol=1e-9)
    area = torch.tensor([1e-4, 2e-4, 1e-4])
    np.testing.assert_allclose(interpenetration_loss(d, area).numpy(), [0.02, 0.0], atol=1e-9)
    R = DOWN[None]
    assert orientation_loss(R, torch.tensor([[0.0, 0.0, 0.1]]), torch.zeros(1, 3)).item() \
        == pytest.approx(0.0, abs=1e-6)
    assert orientation_loss(R, torch.tensor([[0.0, 0.0, -0.1]]), torch.zeros(1, 3)).item() \
        == pytest.approx(2.0, abs=1e-6)
    # A linear critic w . x has the gradient w everywhere: the penalty is (|w| - 1)^2, 0 when
    # the critic is 1-Lipschitz exactly; the network's own critic gives a finite penalty.
    real, fake = torch.randn(8, 7), torch.randn(8, 7)
    for norm in (3.0, 1.0, 0.5):
        w = torch.zeros(7)
        w[2] = norm
        assert gradient_penalty(lambda x, w=w: x @ w, real, fake).item() == \
            pytest.approx((norm - 1.0) ** 2, abs=1e-6)
    critic = Discriminator(MultiFinGanConfig().network)
    assert torch.isfinite(gradient_penalty(critic, real, fake))


def _view_image():
    """A made-up crop: depth 0.8 m, a 5 cm square of object; its 5-channel image and mask."""
    crop = np.zeros((256, 256, 4), np.float32)
    crop[..., 3] = 0.8
    mask = np.zeros((256, 256), bool)
    mask[100:150, 100:150] = True
    return prepare_image(crop, mask, 0.05), mask


def test_sampling_gives_grasps_on_the_object_in_its_frame(sphere):
    _, volume = sphere
    model = MultiFinGan(MultiFinGanConfig())
    image, mask = _view_image()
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
    # The pre-grasp: the refined posture, each proximal joint opened by the gap, the distal
    # joints where the TorqueSwitch puts them.
    gap = SamplingConfig().pregrasp_gap
    np.testing.assert_array_equal(out.q_pregrasp[:, 0], out.q[:, 0])
    np.testing.assert_allclose(out.q_pregrasp[:, 1:4], np.maximum(0.0, out.q[:, 1:4] - gap),
                               atol=1e-12)
    np.testing.assert_allclose(out.q_pregrasp[:, 4:], DISTAL_COUPLING * out.q_pregrasp[:, 1:4],
                               atol=1e-12)
    assert np.any(out.q_pregrasp[:, 1:4] > 0.1)  # not the open hand
    wide = model.sample(np.stack([image]), np.array([[0.0, 0.0, 0.8]]),
                        np.array([[0.08] * 3]), np.stack([X_OV]), volume, 6,
                        np.random.default_rng(0), sampling=SamplingConfig(pregrasp_gap=0.3))
    np.testing.assert_allclose(wide.q_pregrasp[:, 1:4], np.maximum(0.0, wide.q[:, 1:4] - 0.3),
                               atol=1e-12)
    assert set(out.timings) >= {"encode", "generate", "refine", "total"}
    averages = np.array(CLASS_AVERAGE_RAD)
    assert np.all(np.isin(out.grasp_class, np.arange(len(averages))))


def test_sphere_rotations_cover_the_sphere():
    R = sphere_rotations(110, np.random.default_rng(1))
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (110, 1, 1)),
                               atol=1e-9)
    assert abs(R[:, :, 2].mean(axis=0)).max() < 0.05  # approach axes all around


@pytest.mark.parametrize("cone", [90.0, 60.0, 120.0])
def test_sphere_rotations_on_a_cap_come_from_within_the_cone(cone):
    up = np.array([0.3, -0.5, 0.8])
    up /= np.linalg.norm(up)
    R = sphere_rotations(200, np.random.default_rng(2), up, cone)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (200, 1, 1)),
                               atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    from_object = -R[:, :, 2]  # where the hand is, seen from the object
    angle = np.degrees(np.arccos(np.clip(from_object @ up, -1.0, 1.0)))
    assert angle.max() <= cone + 1e-6
    assert angle.max() > cone - 5.0 and angle.min() < 5.0  # the whole cap, not a part of it
    # Area-uniform: half the directions lie above the cap's median height.
    median = np.degrees(np.arccos(0.5 * (1.0 + np.cos(np.radians(cone)))))
    assert abs(np.mean(angle <= median) - 0.5) < 0.02


def test_sampling_with_the_table_up_never_approaches_from_below(sphere):
    _, volume = sphere
    model = MultiFinGan(MultiFinGanConfig())
    image, mask = _view_image()
    X_OV = np.eye(4)
    X_OV[:3, :3] = DOWN.numpy()
    up_O = np.array([0.0, 0.0, 1.0])
    up_V = X_OV[:3, :3].T @ up_O
    out = model.sample(image[None], np.array([[0.0, 0.0, 0.8]]), np.array([[0.08] * 3]),
                       X_OV[None], volume, 60, np.random.default_rng(0), up_V[None])
    # Untrained, the approach axis is R0's: never pointing up (from below the table), within
    # the default cap about straight down, and the whole cap used.
    from models.multifingan import SamplingConfig
    edge = -np.cos(np.radians(SamplingConfig().approach_cone_deg))
    along_up = out.X_OH[:, :3, 2] @ up_O
    assert np.all(along_up <= 1e-6) and np.all(along_up <= edge + 1e-6)
    assert np.any(along_up < -0.99) and np.any(along_up > edge - 0.05)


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
    with pytest.raises(MultiFinGanCheckpointError, match="train_multifingan") as missing:
        MultiFinGan.load(tmp_path / "missing.pt")
    assert "pass --checkpoint" not in str(missing.value)  # the user just passed one
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(MultiFinGanCheckpointError, match="not a readable"):
        MultiFinGan.load(tmp_path / "bad.pt")
    with pytest.raises(MultiFinGanConfigError):
        TrainingConfig(epochs=2, constant_epochs=3)


@pytest.fixture(scope="module")
def box():
    sdf = ObjectSdf.from_mesh(trimesh.creation.box((0.06, 0.06, 0.12)))
    return sdf, SdfVolumes.from_sdfs([sdf])


SIDE = torch.tensor([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach +x


def test_refinement_stops_half_a_centimetre_from_a_box_face(box, kinematics):
    _, volume = box
    refine = FingerRefinement(kinematics, RefinementConfig())
    T = torch.tensor([[-0.1, 0.0, 0.0]])  # palm 7 cm from the -x face, fingers around the box
    q0 = torch.zeros(1, 7)
    q = refine(q0, SIDE[None], T, volume)
    hand = kinematics(q, T, SIDE[None])
    d = volume.distance(hand.points.contiguous())[0]
    touching = 0
    for finger in (1, 2, 3):
        mask = kinematics.finger_point_mask(finger, "proximal") | \
            kinematics.finger_point_mask(finger, "distal")
        gap = d[mask].min().item()
        assert gap > -0.002, (finger, gap)  # the sweep's samples keep it off the box
        touching += gap < RefinementConfig().offset
    assert touching >= 2  # the fingers that reach the box stop at the offset


def test_refined_hand_gradient_matches_finite_differences(sphere, kinematics):
    _, volume = sphere
    refine = FingerRefinement(kinematics, RefinementConfig())
    q0 = torch.zeros(1, 7, dtype=torch.float64)
    q0[0, 0] = 0.4
    R = DOWN[None].double()
    T0 = torch.tensor([[0.004, -0.003, 0.105]], dtype=torch.float64)
    kin64 = BarrettKinematics.from_sdf(config=HandKinematicsConfig(check_inputs=False))
    vol64 = SdfVolumes(volume.values.double(), volume.lo.double(), volume.side.double())

    def loss(T, spread):
        q = refine(torch.cat([spread, q0[:, 1:]], 1), R, T, vol64)
        points = kin64(q, T, R).points.contiguous()
        return torch.nn.functional.softplus(vol64.distance(points) * 200.0).mean(), q

    T = T0.clone().requires_grad_(True)
    spread = q0[:, :1].clone().requires_grad_(True)
    value, q_ref = loss(T, spread)
    value.backward()
    h = 1e-5
    for i in range(3):
        step = torch.zeros_like(T0)
        step[0, i] = h
        plus, q_plus = loss(T0 + step, q0[:, :1])
        minus, q_minus = loss(T0 - step, q0[:, :1])
        assert torch.equal(q_plus[:, 1:], q_ref[:, 1:]) and torch.equal(q_minus[:, 1:],
                                                                         q_ref[:, 1:])
        fd = (plus - minus).item() / (2 * h)
        assert T.grad[0, i].item() == pytest.approx(fd, rel=1e-3, abs=1e-6), i
    ds = torch.tensor([[h]], dtype=torch.float64)
    fd_s = (loss(T0, q0[:, :1] + ds)[0] - loss(T0, q0[:, :1] - ds)[0]).item() / (2 * h)
    assert spread.grad[0, 0].item() == pytest.approx(fd_s, rel=1e-3, abs=1e-6)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.004, -0.003)])
def test_contact_gradient_pulls_a_palm_outside_the_dead_zone_towards_the_object(
        sphere, kinematics, offset):
    """Fingertips refined to the offset and a palm 2 cm from a 4 cm ball: the contact loss's
    gradient on T (fingers at their refined angles, as training sees it; checked by finite
    differences) must move the palm towards the object, and the fingertips within the dead zone
    must add nothing to it."""
    _, volume = sphere
    kin64 = BarrettKinematics.from_sdf(config=HandKinematicsConfig(check_inputs=False))
    vol64 = SdfVolumes(volume.values.double(), volume.lo.double(), volume.side.double())
    R = DOWN[None].double()
    T0 = torch.tensor([[offset[0], offset[1], 0.06]], dtype=torch.float64)  # palm 2 cm off
    q0 = torch.zeros(1, 7, dtype=torch.float64)
    q0[0, 0] = 0.4
    q = FingerRefinement(kin64, RefinementConfig())(q0, R, T0, vol64).detach()
    palm = kin64.link_point_mask(HAND_BASE_LINK)
    d0 = vol64.distance(kin64(q, T0, R).points.contiguous())[0]
    front = palm & (d0 < d0[palm].min() + 0.003)  # the palm's face
    # Contact vertices as the data makes them: the fingers' samples near the object (here the
    # refined fingertips) and the palm's face.
    touching = ~palm & (d0.abs() < RefinementConfig().offset)
    assert int(touching.sum()) >= 3
    vertices = torch.nonzero(front | touching).view(-1)
    dead_zone = TrainingConfig().contact_dead_zone
    assert dead_zone > 0.0

    def loss(T, which):
        d = vol64.distance(kin64(q, T, R).points.contiguous())
        return contact_loss(d, which, dead_zone)[0]

    palm_gap = d0[front].min().item()
    assert dead_zone < palm_gap < 0.03
    to_object = -T0[0] / T0[0].norm()
    T = T0.clone().requires_grad_(True)
    loss(T, vertices).backward()
    h = 1e-5
    for i in range(3):
        step = torch.zeros_like(T0)
        step[0, i] = h
        fd = (loss(T0 + step, vertices) - loss(T0 - step, vertices)).item() / (2 * h)
        # ~1000 samples on a trilinear grid: a few cross a cell face within +-h.
        assert T.grad[0, i].item() == pytest.approx(fd, rel=1e-2, abs=1e-5), i
    assert float(-T.grad[0] @ to_object) > 0.0  # descent moves the palm towards the object
    # The fingertips within the dead zone add nothing: the gradient is the palm face's alone.
    T_palm = T0.clone().requires_grad_(True)
    palm_only = torch.nonzero(front).view(-1)
    (loss(T_palm, palm_only) * len(palm_only) / len(vertices)).backward()
    np.testing.assert_allclose(T.grad.numpy(), T_palm.grad.numpy(), rtol=1e-9, atol=1e-12)


def _tiny_set(volume, mesh):
    from models.multifingan import TrainingSet
    g = torch.Generator().manual_seed(0)
    X_OH = torch.eye(4, dtype=torch.float64).repeat(3, 1, 1)
    X_OH[:, :3, :3] = DOWN.double()
    X_OH[:, 2, 3] = torch.tensor([0.09, 0.1, 0.11], dtype=torch.float64)
    return TrainingSet(
        names=["sphere"], images=torch.randn(4, 5, 256, 256, generator=g).half(),
        view_object=torch.zeros(4, dtype=torch.long),
        X_OV=torch.eye(4, dtype=torch.float64).repeat(4, 1, 1),
        centre_C=torch.tensor([[0.0, 0.0, 0.7]] * 4, dtype=torch.float64),
        extent=torch.full((4, 3), 0.08, dtype=torch.float64), grasp_X_OH=X_OH,
        grasp_q=torch.zeros(3, 7, dtype=torch.float64), grasp_class=torch.tensor([0, 3, 6]),
        grasp_start=torch.tensor([0, 3]), class_vector=torch.tensor([[1.0, 0, 0, 1, 0, 0, 1]]),
        volumes=volume, meshes=[mesh])


@pytest.mark.parametrize("term", ["classification", "contact", "interpenetration",
                                  "orientation", "table"])
def test_a_training_step_lowers_each_loss_on_a_tiny_batch(sphere, term):
    from models.kinematics import axis_angle_to_matrix
    from models.multifingan.training import generator_terms
    sdf, volume = sphere
    data = _tiny_set(volume, sdf.mesh)
    model = MultiFinGan(MultiFinGanConfig())
    model.contact_index = torch.arange(0, model.kinematics.num_points, 7)
    net = model.net
    if term == "orientation":  # start off-centre so that there is something to learn
        net.generator.head.bias.data[3:6] = torch.tensor([0.03, -0.02, 0.0])
    if term == "interpenetration":  # start inside the sphere
        net.generator.head.bias.data[3:6] = torch.tensor([0.0, 0.0, 0.05])
    if term == "table":  # a table (here a wall at x = -2 cm) that part of the hand reaches into
        data.table_O = torch.tensor([[1.0, 0.0, 0.0, 0.02]] * 4, dtype=torch.float64)
    views = torch.arange(4)
    R0 = axis_angle_to_matrix(torch.tensor([[0.3, 0.2, 0.1]] * 4)) @ DOWN
    area = model.kinematics.point_area.float()
    optimiser = torch.optim.Adam(net.parameters(), lr=1e-3)

    def value():
        feature = net.encoder(data.images[views].float())
        if term == "classification":
            return torch.nn.functional.binary_cross_entropy_with_logits(
                net.classifier(feature), data.class_vector[data.view_object[views]])
        terms = generator_terms(model, data, views, feature, torch.tensor([0, 3, 6, 0]), R0,
                                data.centre_C[views].float(), data.extent[views].float(), area)
        return terms[term]

    first = value()
    for _ in range(8):
        optimiser.zero_grad()
        loss = value()
        loss.backward()
        optimiser.step()
    assert value().item() < 0.9 * first.item(), (term, first.item(), value().item())


def test_the_table_loss_is_how_deep_the_hand_reaches_into_the_table(kinematics):
    from models.multifingan.losses import table_loss
    q = torch.zeros(1, 7)
    R = DOWN[None]
    plane = torch.tensor([[0.0, 0.0, 1.0, 0.0]])  # the table z = 0

    def loss(z, margin=0.0):
        hand = kinematics(q, torch.tensor([[0.0, 0.0, z]]), R)
        return table_loss(hand.points, plane, margin)[0]

    assert loss(0.30).item() == 0.0  # the whole hand above the table
    low = kinematics(q, torch.tensor([[0.0, 0.0, 0.30]]), R).points[0, :, 2].min().item()
    clear = 0.30 - low  # the height at which the lowest sample touches the table
    assert loss(clear + 1e-4).item() == 0.0
    assert loss(clear - 0.005).item() == pytest.approx(0.005, abs=1e-6)
    assert loss(clear + 0.001, margin=0.002).item() == pytest.approx(0.001, abs=1e-6)
    # A tilted table: the depth is measured along its normal.
    n = torch.tensor([0.6, 0.0, 0.8])
    points = kinematics(q, torch.tensor([[0.0, 0.0, 0.1]]), R).points
    depth = -(points[0] @ n).min().item()
    assert table_loss(points, torch.cat([n, torch.zeros(1)])[None])[0].item() == \
        pytest.approx(max(depth, 0.0), abs=1e-7)
    # Its gradient lifts the hand.
    T = torch.tensor([[0.0, 0.0, clear - 0.01]], requires_grad=True)
    table_loss(kinematics(q, T, R).points, plane)[0].backward()
    assert T.grad[0, 2].item() == pytest.approx(-1.0, abs=1e-6)
    assert abs(T.grad[0, 0].item()) < 1e-9 and abs(T.grad[0, 1].item()) < 1e-9


def test_the_training_set_carries_each_views_table():
    from models.multifingan.data import resting_table_plane
    box = trimesh.creation.box((0.1, 0.2, 0.3))
    X_WO = np.eye(4)
    X_WO[:3, :3] = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])[:3, :3]
    X_WO[:3, 3] = [0.5, 0.0, 0.1]
    plane = resting_table_plane(X_WO, box.vertices)
    # Lying on its side (O's y up in W): the table is the plane y = -0.1 of O.
    np.testing.assert_allclose(plane, [0.0, 1.0, 0.0, 0.1], atol=1e-12)
    heights = box.vertices @ plane[:3] + plane[3]
    assert heights.min() == pytest.approx(0.0, abs=1e-12)


def test_training_grasps_are_drawn_class_balanced(sphere):
    sdf, volume = sphere
    data = _tiny_set(volume, sdf.mesh)
    data.grasp_X_OH = data.grasp_X_OH[[0, 0, 0, 0, 0, 0, 0, 0, 1, 2]]
    data.grasp_q = torch.zeros(10, 7, dtype=torch.float64)
    data.grasp_class = torch.tensor([6] * 8 + [0, 3])  # 8 pinches, one of two other classes
    data.grasp_start = torch.tensor([0, 10])
    rows = data.sample_grasps(torch.zeros(3000, dtype=torch.long), torch.Generator()
                              .manual_seed(0))
    share = torch.bincount(data.grasp_class[rows], minlength=7).float() / 3000
    np.testing.assert_allclose(share[[0, 3, 6]].numpy(), [1 / 3] * 3, atol=0.03)


def test_older_checkpoints_keep_the_settings_they_were_trained_with():
    data = MultiFinGanConfig().to_dict()
    del data["network"]["critic_translation_scale"], data["training"]["contact_dead_zone"]
    data["refinement"].update(pregrasp_open=True, pregrasp_backoff=0.1)  # retired settings
    old = MultiFinGanConfig.from_dict(data)
    assert old.network.critic_translation_scale == 1.0
    assert old.training.contact_dead_zone == 0.0
    new = MultiFinGanConfig.from_dict(MultiFinGanConfig().to_dict())
    assert new == MultiFinGanConfig() and new.network.critic_translation_scale == 0.05
    # The critic reads T in units of the scale.
    R, T, s = torch.eye(3)[None], torch.tensor([[0.01, 0.0, -0.02]]), torch.tensor([0.5])
    np.testing.assert_allclose(Discriminator.features(R, T, s, 0.05)[0, 4:].numpy(),
                               [0.2, 0.0, -0.4], atol=1e-6)


def _poses_around(n: int, seed: int):
    """n hands at 6-10 cm from the origin, approaching it, spreads 0-0.5 rad (float32)."""
    rng = np.random.default_rng(seed)
    R = sphere_rotations(n, rng)
    T = -R[:, :, 2] * rng.uniform(0.06, 0.10, (n, 1))
    q0 = np.zeros((n, 7))
    q0[:, 0] = rng.uniform(0.0, 0.5, n)
    return (torch.tensor(q0, dtype=torch.float32), torch.tensor(R, dtype=torch.float32),
            torch.tensor(T, dtype=torch.float32))


def test_refinement_in_chunks_is_the_same_bit_for_bit(sphere, box, kinematics):
    """Two objects (each row its own, in a frame of its own) with the table: the sweeps on
    chunks of 7 rows, a stop read before each, give every row's joints bit for bit."""
    volumes = SdfVolumes.from_sdfs([sphere[0], box[0]])
    refine = FingerRefinement(kinematics, RefinementConfig())
    q0, R, T = _poses_around(60, 4)
    rng = np.random.default_rng(5)
    index = torch.tensor(rng.integers(0, 2, 60))
    X_OF = torch.tensor(np.stack([np.eye(4)] * 60), dtype=torch.float32)
    X_OF[:, :3, 3] = torch.tensor(rng.uniform(-0.01, 0.01, (60, 3)), dtype=torch.float32)
    table = torch.tensor([[0.0, 0.0, 1.0, 0.05]] * 60)
    whole = refine(q0, R, T, volumes, index, X_OF, table)
    never = StopAfter()
    chunked = refine(q0, R, T, volumes, index, X_OF, table, chunk=7, should_stop=never)
    assert never.reads == 9  # before each of the 9 chunks
    assert torch.equal(chunked, whole)
    assert torch.any(whole[:, 1:4] < PROXIMAL_MAX - 1e-3)  # some fingers met something
    one = SdfVolumes.from_sdfs([sphere[0]])  # and the one-object case (index None)
    assert torch.equal(refine(q0, R, T, one, chunk=7), refine(q0, R, T, one))


@pytest.mark.parametrize("k", [1, 3])
def test_a_stop_during_the_refinement_ends_it_at_that_read(sphere, kinematics, k):
    q0, R, T = _poses_around(40, 6)
    stop = StopAfter(k)
    with pytest.raises(ModelsStopped, match="refinement stopped"):
        FingerRefinement(kinematics, RefinementConfig())(q0, R, T, sphere[1], chunk=10,
                                                         should_stop=stop)
    assert stop.reads == k


def test_sampling_reads_the_stop_before_the_networks_and_between_refinement_chunks(sphere):
    model = MultiFinGan(MultiFinGanConfig())
    image, _ = _view_image()
    X_OV = np.eye(4)
    X_OV[:3, :3] = DOWN.numpy()
    args = (image[None], np.array([[0.0, 0.0, 0.8]]), np.array([[0.08] * 3]), X_OV[None],
            sphere[1], 12)
    chunks = SamplingConfig(refine_chunk=4)
    plain = model.sample(*args, np.random.default_rng(0))
    never = StopAfter()
    read = model.sample(*args, np.random.default_rng(0), sampling=chunks, should_stop=never)
    assert never.reads == 1 + 3  # before the networks, before each of the 3 chunks
    np.testing.assert_array_equal(read.X_OH, plain.X_OH)
    np.testing.assert_array_equal(read.q, plain.q)
    for k in (1, 3):
        stop = StopAfter(k)
        with pytest.raises(ModelsStopped, match="stopped"):
            model.sample(*args, np.random.default_rng(0), sampling=chunks, should_stop=stop)
        assert stop.reads == k
