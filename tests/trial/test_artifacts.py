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
    assert (folder / "completed_O.obj").is_file()
