"""Per-trial artifacts (``run_grasp_trial.py --artifacts DIR``): the RGB-D frame, the
segmentation mask, the completed mesh, every candidate grasp with its scores, the plan, and the
Meshcat recording when there is one. One folder per trial, named by its log id.

- ``rgb.png`` colour; ``depth.npy`` float32 [m] and ``depth_mm.png`` uint16 [mm] (as the
  D435's Z16 stream), both with 0 where there is no data (the port contract's convention);
  ``depth_preview.png`` the depth to look at (an 8-bit colour map stretched over the measured
  range, near bright; black where there is no data: ``depth_mm.png`` looks black in an image
  viewer, its millimetres filling a sixtieth of 16 bits); ``camera.npz`` K and X_WC;
- ``mask.png``: the object's pixels, one 8-bit channel, 255 object / 0 the rest;
- ``completed_O.obj`` the completed mesh in the estimated object frame, ``X_WO_estimate.txt``;
- ``candidates.json`` (``docs/grasp_schema.md``), ``plan.json``, ``recording.html``."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from planner.grasp_io import save_grasps

__all__ = ["depth_preview", "no_data_as_zero", "write_artifacts"]

LOGGER = logging.getLogger(__name__)


def _png(path: Path, image: np.ndarray) -> None:
    import matplotlib.image

    matplotlib.image.imsave(path, image)


def _raw_png(path: Path, image: np.ndarray) -> None:
    """A single-channel PNG of exactly these values (uint8 or uint16)."""
    import cv2

    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")


def no_data_as_zero(depth: np.ndarray) -> np.ndarray:
    """float32 depth [m] with every pixel without data (NaN, inf, <= 0) at 0."""
    depth = np.array(depth, dtype=np.float32)
    depth[~np.isfinite(depth) | (depth < 0.0)] = 0.0
    return depth


def _plan_json(plan) -> dict:
    return {"success": plan.success, "status": plan.status, "phases": plan.phases,
            "chosen_index": plan.chosen_index, "attempts": plan.attempts,
            "timings": plan.timings,
            "X_WH_grasp": None if plan.X_WH_grasp is None
            else plan.X_WH_grasp.GetAsMatrix4().tolist(),
            "X_WH_pregrasp": None if plan.X_WH_pregrasp is None
            else plan.X_WH_pregrasp.GetAsMatrix4().tolist(),
            "motions": [{"name": m.name, "duration": m.trajectory.duration,
                         "waypoints": np.asarray(m.waypoints).tolist()} for m in plan.motions]}


def depth_preview(depth: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 colour image of ``depth`` [m, 0: no data]: the measured range (1st to
    99th percentile) stretched over a colour map, near bright, no data black."""
    import matplotlib

    valid = depth > 0
    out = np.zeros(depth.shape + (3,), np.uint8)
    if not np.any(valid):
        return out
    near, far = np.percentile(depth[valid], [1, 99])
    scaled = 1.0 - np.clip((depth - near) / max(far - near, 1e-6), 0.0, 1.0)
    colours = matplotlib.colormaps["viridis"](scaled)[..., :3]
    out[valid] = np.round(255 * colours[valid]).astype(np.uint8)
    return out


def write_artifacts(folder: str | Path, result, object_name: str, source: str,
                    recording_html: str | None = None) -> Path:
    """Write what ``result`` (a ``trial.run.TrialResult``) holds into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    capture = result.capture
    if capture is not None:
        _png(folder / "rgb.png", capture.rgb[..., :3])
        depth = no_data_as_zero(capture.depth)
        np.save(folder / "depth.npy", depth)
        _raw_png(folder / "depth_mm.png",
                 np.clip(np.round(depth * 1000.0), 0, 65535).astype(np.uint16))
        _png(folder / "depth_preview.png", depth_preview(depth))
        np.savez(folder / "camera.npz", K=capture.K, X_WC=capture.X_WC)
    estimate = result.estimate
    if estimate is not None and estimate.segmentation is not None:
        mask = estimate.segmentation.pixel_mask
        if mask is not None:
            _raw_png(folder / "mask.png", np.where(mask, 255, 0).astype(np.uint8))
    if estimate is not None and estimate.mesh_O is not None:
        estimate.mesh_O.export(folder / "completed_O.obj")
        np.savetxt(folder / "X_WO_estimate.txt", estimate.X_WO.GetAsMatrix4())
    if result.ranked is not None:
        save_grasps(folder / "candidates.json",
                    result.ranked.grasp_set(result.candidates, source, object_name))
    if result.plan is not None:
        (folder / "plan.json").write_text(json.dumps(_plan_json(result.plan), indent=1))
    if recording_html is not None:
        (folder / "recording.html").write_text(recording_html)
    LOGGER.info("artifacts in %s", folder)
    return folder
