"""Shape completion: voxel grid, network shapes, typed errors, committed checkpoint, baselines."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from models.errors import ModelsError
from models.shape_completion import (
    DEFAULT_CHECKPOINT,
    METHODS,
    CheckpointError,
    CompletionInputError,
    CompletionNet,
    CompletionNetConfig,
    VoxelGridConfig,
    VoxelShapeCompleter,
    grid_frame_from_view,
    grid_to_mesh,
    load_checkpoint,
    score_view,
    summarize,
    voxel_centres,
    voxelize_mesh,
    voxelize_points,
)
from models.shape_completion.views import look_at
from models.shape_completion.voxels import GridFrame

REPO = Path(__file__).resolve().parents[2]
X_WC = look_at(np.array([0.5, 0.0, 0.5]), np.zeros(3))


def _frame() -> GridFrame:
    return GridFrame(X_WC[:3, :3], np.array([0.01, -0.02, 0.03]), VoxelGridConfig())


def test_errors_are_models_errors():
    assert issubclass(CompletionInputError, ModelsError)
    assert issubclass(CheckpointError, ModelsError)


def test_grid_frame_is_view_aligned_and_centred():
    points = np.random.default_rng(0).uniform(-0.03, 0.03, (500, 3))
    frame = grid_frame_from_view(points, X_WC)
    np.testing.assert_allclose(frame.R_WG, X_WC[:3, :3])
    assert np.linalg.norm(frame.p_WG) < 0.03
    np.testing.assert_allclose(frame.to_world(frame.to_grid(points)), points, atol=1e-12)


def test_voxelize_points_round_trip():
    frame = _frame()
    rng = np.random.default_rng(1)
    truth = rng.random((40, 40, 40)) < 0.05
    centres_W = frame.to_world(voxel_centres(frame.config).reshape(40, 40, 40, 3)[truth])
    np.testing.assert_array_equal(voxelize_points(centres_W, frame), truth)


def test_mesh_voxels_mesh_round_trip_is_watertight():
    frame = _frame()
    box = trimesh.creation.box((0.09, 0.06, 0.12))
    box.apply_translation(frame.p_WG)
    occupancy = voxelize_mesh(box, frame)
    assert abs(occupancy.sum() * frame.config.pitch**3 - box.volume) < 0.15 * box.volume
    mesh = grid_to_mesh(occupancy.astype(np.float32), frame)
    assert mesh.is_watertight and mesh.volume > 0
    assert abs(mesh.volume - box.volume) < 0.2 * box.volume
    np.testing.assert_allclose(mesh.bounds, box.bounds, atol=frame.config.pitch)


def test_typed_input_errors():
    with pytest.raises(CompletionInputError, match="N x 3"):
        grid_frame_from_view(np.zeros((5, 2)), X_WC)
    with pytest.raises(CompletionInputError, match="NaN"):
        grid_frame_from_view(np.full((20, 3), np.nan), X_WC)
    with pytest.raises(CompletionInputError, match="at least"):
        grid_frame_from_view(np.zeros((3, 3)), X_WC)
    with pytest.raises(CompletionInputError, match="rigid"):
        grid_frame_from_view(np.zeros((20, 3)), np.ones((4, 4)))
    with pytest.raises(CompletionInputError, match="multiple of 8"):
        VoxelGridConfig(resolution=30)
    with pytest.raises(CompletionInputError, match="iso-level"):
        grid_to_mesh(np.zeros((40, 40, 40)), _frame())
    with pytest.raises(CheckpointError, match="no completion checkpoint"):
        load_checkpoint(Path("/nonexistent/ck.pt"))


def test_network_shapes():
    net = CompletionNet(CompletionNetConfig((8, 16, 32), (16, 8, 4), 16), resolution=40)
    out = net(torch.zeros(2, 1, 40, 40, 40))
    assert out.shape == (2, 1, 40, 40, 40)
    with pytest.raises(CompletionInputError, match="expected"):
        net(torch.zeros(2, 40, 40, 40))


def test_committed_checkpoint_is_small_and_recorded():
    assert DEFAULT_CHECKPOINT.stat().st_size <= 20e6
    record = json.loads(DEFAULT_CHECKPOINT.with_suffix(".json").read_text())
    assert record["epochs"] and record["train_data"]["samples"] > 0
    _, _, stored = load_checkpoint()
    assert stored["epochs"] == record["epochs"]


_FRESH = """
import json, numpy as np, trimesh
from models.shape_completion import VoxelShapeCompleter, sample_view
completer = VoxelShapeCompleter.from_checkpoint()
mesh = trimesh.creation.capsule(height=0.08, radius=0.03)
view = sample_view(mesh, np.random.default_rng(3))
result = completer.complete(view.points_W, view.X_WC)
print(json.dumps({"status": result.status, "watertight": bool(result.mesh.is_watertight),
                  "volume": float(result.mesh.volume), "bounds": result.mesh.bounds.tolist()}))
"""


def test_fresh_process_inference_returns_watertight_world_mesh():
    out = subprocess.run([sys.executable, "-c", _FRESH], cwd=REPO, capture_output=True,
                         text=True, timeout=120, check=True)
    answer = json.loads(out.stdout.strip().splitlines()[-1])
    assert answer["status"] == "ok" and answer["watertight"] and answer["volume"] > 0
    centre = np.mean(answer["bounds"], axis=0)
    assert np.linalg.norm(centre) < 0.04  # the capsule is centred at the world origin


def test_completed_mesh_feeds_the_planner_sdf():
    from planner.sdf_grid import ObjectSdf

    completer = VoxelShapeCompleter.from_checkpoint()
    from models.shape_completion import sample_view
    view = sample_view(trimesh.creation.box((0.05, 0.07, 0.10)), np.random.default_rng(4))
    result = completer.complete(view.points_W, view.X_WC)
    assert result.success and set(result.timings) >= {"network", "mesh", "total"}
    sdf = ObjectSdf.from_mesh(result.mesh)
    # Zero on the completed surface (to the grid's resolution), negative inside, positive out.
    on_surface = sdf.distance(np.asarray(result.mesh.vertices))
    assert np.abs(on_surface).max() < 2.0 * sdf.spacing
    inside = trimesh.sample.volume_mesh(result.mesh, 50)
    assert len(inside) and np.all(sdf.distance(inside) < 0.0)
    lo, hi = result.mesh.bounds
    assert np.all(sdf.distance(np.array([hi + 0.02, lo - 0.02])) > 0.0)


def test_too_few_points_is_a_result_not_an_error():
    result = VoxelShapeCompleter.from_checkpoint().complete(np.zeros((3, 3)), X_WC)
    assert not result.success and result.status == "too_few_points"


@pytest.fixture(scope="module")
def held_out_scores():
    """Network and baselines on 8 EGAD-like shapes of an unseen seed (7), two views each
    (the committed checkpoint's held-out figures are in models/checkpoints/shape_completion.md).
    """
    from objects import EgadConfig
    from objects.egad import generate_egad_mesh

    completer = VoxelShapeCompleter.from_checkpoint()
    rng = np.random.default_rng(11)
    scores = []
    for index in range(8):
        mesh = generate_egad_mesh(7, index, EgadConfig()).mesh
        for _ in range(2):
            score = score_view(completer, f"egad7_{index}", mesh, rng)
            if score is not None:
                scores.append(score)
    assert len(scores) >= 12
    return summarize(scores)


def test_held_out_chamfer_network_below_both_baselines(held_out_scores):
    chamfer = {m: held_out_scores[m]["chamfer_mm"] for m in METHODS}
    assert chamfer["network"] < chamfer["convex_hull"], chamfer
    assert chamfer["network"] < chamfer["mirror"], chamfer


def test_training_resumes_where_it_stopped_and_stops_when_converged():
    from models.shape_completion import (
        CompletionNetConfig,
        EpochStats,
        TrainConfig,
        TrainStart,
        converged,
        train,
    )

    rng = np.random.default_rng(0)
    grids = rng.random((6, 8, 8, 8)) > 0.7
    data = (grids, grids | np.roll(grids, 1, axis=1))
    tiny = CompletionNetConfig((4, 4, 4), (4, 4, 4), 8)
    config = TrainConfig(net=tiny, epochs=2, batch_size=3, patience=50)
    net, first = train(data, data, config)
    assert [h.epoch for h in first] == [1, 2]
    resumed, history = train(data, data, TrainConfig(net=tiny, epochs=4, batch_size=3,
                                                     patience=50),
                             start=TrainStart(net, None, first))
    assert resumed is net and [h.epoch for h in history] == [1, 2, 3, 4]

    def flat(losses):
        return [EpochStats(k + 1, 0.0, v, 0.0, 0.0) for k, v in enumerate(losses)]

    five = TrainConfig(patience=5, min_improvement=0.005)
    assert not converged(flat([1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4]), five)
    assert converged(flat([1.0, 0.5, 0.499, 0.5, 0.501, 0.498, 0.5]), five)
    assert not converged(flat([1.0, 0.5, 0.499, 0.5, 0.501, 0.498, 0.49]), five)


def test_procedural_training_shapes_are_watertight_and_hand_sized():
    from models.shape_completion.shapes import SHAPE_KINDS, procedural_shape, procedural_shapes

    for kind in SHAPE_KINDS:
        for index in range(40):
            mesh = procedural_shape(kind, 1000, index)
            assert mesh.is_watertight and mesh.volume > 0, (kind, index)
            assert 0.02 < mesh.extents.max() <= 0.165, (kind, index, mesh.extents)
    a, b = procedural_shapes(18, seed=1000), procedural_shapes(18, seed=3000)
    assert [n for n, _ in a] == [n for n, _ in b] and len({n for n, _ in a}) == 18
    assert not np.allclose(a[0][1].extents, b[0][1].extents)  # other seed, other shapes
    with pytest.raises(ValueError, match="valid"):
        procedural_shape("torus", 0, 0)


def test_baselines_are_shape_completers_and_chosen_by_name():
    from models.shape_completion import (
        COMPLETION_METHODS,
        DEFAULT_COMPLETION,
        HullCompleter,
        ShapeCompleter,
        make_completer,
    )
    from models.shape_completion.errors import CompletionInputError

    assert DEFAULT_COMPLETION in COMPLETION_METHODS
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    rng = np.random.default_rng(4)
    front = sphere.vertices[sphere.vertices[:, 2] > 0.0] + [0.6, 0.0, 0.1]
    X_WC = np.eye(4)  # camera at the origin looking along +z... turned to face the points
    X_WC[:3, 3] = [0.6, 0.0, 0.6]
    X_WC[:3, :3] = np.diag([1.0, -1.0, -1.0])
    for method in ("convex_hull", "mirror"):
        completer = make_completer(method)
        assert isinstance(completer, HullCompleter) and isinstance(completer, ShapeCompleter)
        result = completer.complete(front + rng.normal(0, 1e-4, front.shape), X_WC)
        assert result.success and result.mesh.is_watertight and completer.name == method
    hull = make_completer("convex_hull").complete(front, X_WC).mesh.volume
    mirrored = make_completer("mirror").complete(front, X_WC).mesh.volume
    assert mirrored > 1.5 * hull  # the mirror adds the hidden half
    assert not make_completer("mirror").complete(front[:3], X_WC).success
    with pytest.raises(CompletionInputError, match="valid: network, convex_hull, mirror"):
        make_completer("poisson")
