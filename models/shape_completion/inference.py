"""Inference: observed object points (world) -> completed watertight mesh (world)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
import torch
import trimesh

from models.shape_completion.checkpoint import DEFAULT_CHECKPOINT, load_checkpoint
from models.shape_completion.config import CompletionConfig
from models.shape_completion.errors import CompletionInputError
from models.shape_completion.meshing import grid_to_mesh
from models.shape_completion.network import CompletionNet
from models.shape_completion.voxels import (
    GridFrame,
    check_points,
    check_pose,
    grid_frame_from_view,
    voxelize_points,
)

_log = logging.getLogger(__name__)


@dataclass
class CompletionResult:
    """Outcome of :meth:`ShapeCompleter.complete`.

    ``status``: ``ok``; ``too_few_points`` (under ``grid.min_points`` observed points);
    ``empty_prediction`` (no voxel above the threshold); ``not_watertight`` (meshing failed to
    close the surface; ``mesh`` is still set).
    """

    success: bool
    status: str
    mesh: trimesh.Trimesh | None = None
    """Completed surface [m] in world."""
    voxels: np.ndarray | None = None
    """Merged boolean R^3 occupancy in ``frame``."""
    probabilities: np.ndarray | None = None
    """Network output R^3 in [0, 1]."""
    frame: GridFrame | None = None
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per phase: ``voxelize``, ``network``, ``mesh``, ``total``."""


@runtime_checkable
class ShapeCompleter(Protocol):
    """The shape-completion seam the trial uses: observed points in, a closed mesh out."""

    name: str
    """What the trial log calls it (``network``, ``convex_hull``, ``mirror``)."""

    def complete(self, points_W: np.ndarray, X_WC: np.ndarray) -> CompletionResult:
        """Complete the object seen as ``points_W`` (N x 3 [m], world) by the camera at
        ``X_WC`` (4 x 4); a result with ``success=False`` and a ``status`` when it cannot."""
        ...


class VoxelShapeCompleter:
    """The 40^3 voxel network (a :class:`ShapeCompleter`): a loaded completion network plus
    its grid; ``complete(points_W, X_WC)`` per object."""

    name = "network"

    def __init__(self, net: CompletionNet, config: CompletionConfig = CompletionConfig(),
                 record: dict | None = None) -> None:
        if net.resolution != config.grid.resolution:
            raise CompletionInputError(f"net resolution {net.resolution} != grid resolution "
                                       f"{config.grid.resolution}")
        self.net, self.config, self.record = net.eval(), config, record or {}

    @classmethod
    def from_checkpoint(cls, path: Path = DEFAULT_CHECKPOINT, threshold: float = 0.5,
                        merge_observed: bool = True) -> VoxelShapeCompleter:
        net, grid, record = load_checkpoint(path)
        return cls(net, CompletionConfig(grid=grid, threshold=threshold,
                                         merge_observed=merge_observed), record)

    def predict(self, observed: np.ndarray) -> np.ndarray:
        """Occupancy probabilities (R^3) of one boolean observed grid."""
        if self.config.num_threads is not None:
            torch.set_num_threads(self.config.num_threads)
        x = torch.from_numpy(np.asarray(observed, np.float32))[None, None]
        with torch.inference_mode():
            return self.net.probabilities(x)[0, 0].numpy()

    def complete(self, points_W: np.ndarray, X_WC: np.ndarray) -> CompletionResult:
        """Complete the object seen as ``points_W`` (N x 3 [m], world) by camera ``X_WC``."""
        points_W, X_WC = check_points(points_W), check_pose(X_WC)
        cfg, t0 = self.config, time.perf_counter()
        if len(points_W) < cfg.grid.min_points:
            return CompletionResult(False, "too_few_points")
        frame = grid_frame_from_view(points_W, X_WC, cfg.grid)
        observed = voxelize_points(points_W, frame)
        t1 = time.perf_counter()
        prob = self.predict(observed)
        t2 = time.perf_counter()
        values = np.maximum(prob, observed.astype(np.float32)) if cfg.merge_observed else prob
        voxels = values > cfg.threshold
        timings = {"voxelize": t1 - t0, "network": t2 - t1}
        if not voxels.any():
            return CompletionResult(False, "empty_prediction", None, voxels, prob, frame,
                                    timings)
        mesh = grid_to_mesh(values, frame, cfg.threshold)
        timings["mesh"] = time.perf_counter() - t2
        timings["total"] = time.perf_counter() - t0
        status = "ok" if mesh.is_watertight else "not_watertight"
        return CompletionResult(status == "ok", status, mesh, voxels, prob, frame, timings)
