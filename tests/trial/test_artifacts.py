"""The per-trial artifacts people open: a binary mask, depth with 0 as no data."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import trimesh

from trial.artifacts import write_artifacts


def test_mask_is_binary_and_depth_has_zero_for_no_data(tmp_path):
    depth = np.full((6, 8), 0.8, np.float32)
    depth[0] = np.inf
    depth[1, :2] = np.nan
    mask = np.zeros((6, 8), bool)
    mask[3:5, 2:6] = True
    capture = SimpleNamespace(rgb=np.zeros((6, 8, 4), np.uint8), depth=depth, K=np.eye(3),
                              X_WC=np.eye(4))
    estimate = SimpleNamespace(segmentation=SimpleNamespace(pixel_mask=mask),
                               mesh_O=trimesh.creation.box((0.05, 0.05, 0.05)),
                               X_WO=SimpleNamespace(GetAsMatrix4=lambda: np.eye(4)))
    result = SimpleNamespace(capture=capture, estimate=estimate, ranked=None, plan=None)
    folder = write_artifacts(tmp_path / "trial_00001", result, "box", "sa")
    png = cv2.imread(str(folder / "mask.png"), cv2.IMREAD_UNCHANGED)
    assert png.shape == (6, 8) and png.dtype == np.uint8
    assert set(np.unique(png)) == {0, 255} and np.array_equal(png == 255, mask)
    saved = np.load(folder / "depth.npy")
    assert np.all(np.isfinite(saved)) and np.all(saved[0] == 0) and np.all(saved[1, :2] == 0)
    assert np.all(saved[2:] == np.float32(0.8))
    mm = cv2.imread(str(folder / "depth_mm.png"), cv2.IMREAD_UNCHANGED)
    assert mm.dtype == np.uint16 and mm[0, 0] == 0 and mm[3, 3] == 800
    preview = cv2.imread(str(folder / "depth_preview.png"), cv2.IMREAD_UNCHANGED)
    assert preview.dtype == np.uint8 and preview.shape[:2] == (6, 8)
    assert np.all(preview[0, :, :3] == 0) and preview[3, 3, :3].max() > 60  # no data black
    assert (folder / "completed_O.obj").is_file()


def test_recording_overlay_draws_the_completed_mesh_and_the_ranked_hands():
    from pydrake.geometry import Meshcat
    from pydrake.math import RigidTransform

    from planner.hand import PlannerHand
    from trial.overlay import OVERLAY_PATH, draw_trial_overlay

    hand = PlannerHand()
    X = np.tile(np.eye(4), (8, 1, 1))
    X[:, 2, 3] = np.linspace(0.1, 0.2, 8)
    estimate = SimpleNamespace(mesh_O=trimesh.creation.box((0.05, 0.05, 0.05)),
                               X_WO=RigidTransform([0.6, 0.0, 0.05]))
    ranked = SimpleNamespace(order=np.array([5, 1, 7, 0, 2, 3, 4]), q_grasp=np.zeros((8, 7)))
    result = SimpleNamespace(estimate=estimate, ranked=ranked,
                             candidates=SimpleNamespace(X_OH=X),
                             plan=SimpleNamespace(chosen_index=4))
    meshcat = Meshcat()
    assert draw_trial_overlay(meshcat, result, hand, top=3) == 4  # top 3 + the executed one
    assert meshcat.HasPath(f"{OVERLAY_PATH}/completed_mesh")
    for rank in (0, 1, 2):
        assert meshcat.HasPath(f"{OVERLAY_PATH}/candidates/rank_{rank}")
    assert meshcat.HasPath(f"{OVERLAY_PATH}/candidates/rank_6_executed")
    # A trial that ended before the grasps: only the estimate.
    result.ranked = None
    assert draw_trial_overlay(meshcat, result, hand) == 0
    assert not meshcat.HasPath(f"{OVERLAY_PATH}/candidates/rank_0")
    assert meshcat.HasPath(f"{OVERLAY_PATH}/completed_mesh")
