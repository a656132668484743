"""``segment_object``: one RGB-D frame -> the object's points, image mask and network crop.

Pipeline (plain arrays in, so hardware frames work the same as the twin's renders):
valid depth -> world points (``X_WC``) -> workspace box -> RANSAC table plane -> drop the table
(``table_margin``), the board footprint and the exclusion (robot) boxes -> Euclidean clusters
-> the largest cluster is the object, the others are reported -> mask and 256 x 256 RGB-D crop.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from perception.clustering import ClusterInfo, describe_cluster, euclidean_clusters
from perception.config import SegmentationConfig
from perception.crop import CropBox, crop_object, rgb_float
from perception.plane import Plane, fit_table_plane
from perception.point_cloud import as_depth_array, depth_to_points_W, valid_depth

__all__ = ["SEGMENTATION_STATUSES", "SegmentationResult", "segment_object"]

_log = logging.getLogger(__name__)

SEGMENTATION_STATUSES = ("ok", "invalid_depth", "no_table", "no_object")
"""``ok``; ``invalid_depth``: no pixel has a valid depth; ``no_table``: no level plane with
enough inliers in the workspace; ``no_object``: nothing but table, board and robot (no cluster
of ``cluster.min_points``) in the workspace."""


@dataclass
class SegmentationResult:
    """Outcome of :func:`segment_object`. On failure only ``status``, ``timings`` and what was
    computed before the failing phase (``plane``, ``valid_pixels``) are set."""

    success: bool
    status: str
    points_W: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """The object's points (N x 3) [m] in world."""
    pixel_mask: np.ndarray | None = None
    """H x W bool: the object's pixels."""
    crop_rgbd: np.ndarray | None = None
    """S x S x 4 float32 (RGB in [0, 1], depth [m]); see ``perception.crop``."""
    crop_mask: np.ndarray | None = None
    crop_box: CropBox | None = None
    object_cluster: ClusterInfo | None = None
    other_clusters: list[ClusterInfo] = field(default_factory=list)
    """The other clusters (possible further objects), largest first."""
    plane: Plane | None = None
    """The fitted table plane in world."""
    valid_pixels: int = 0
    detail: str = ""
    """Why it failed, in words (e.g. where the points went for ``no_object``); empty on
    success."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per phase: ``points``, ``plane``, ``filter``, ``cluster``, ``crop``, ``total``."""


class _Clock:
    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._start = self._last = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = now - self._last
        self._last = now

    def done(self) -> dict[str, float]:
        self.timings["total"] = time.perf_counter() - self._start
        return self.timings


def _keep(points_W: np.ndarray, index: np.ndarray, plane: Plane,
          config: SegmentationConfig) -> np.ndarray:
    """The entries of ``index`` whose points are above the table, off the board and outside
    every exclusion box (each test runs only on the survivors of the previous ones)."""
    height = plane.height(points_W[index])
    above = height > config.table_margin
    index, height = index[above], height[above]
    if config.board is not None:
        index = index[~config.board.contains(points_W[index], height)]
    for box in config.exclusion_boxes:
        index = index[~box.contains(points_W[index])]
    return index


def _fail(status: str, clock: _Clock, **fields) -> SegmentationResult:
    _log.info("segmentation failed: %s %s", status, fields.get("detail", ""))
    return SegmentationResult(False, status, timings=clock.done(), **fields)


def _box_text(box) -> str:
    return (f"x {box.x[0]:.2f}..{box.x[1]:.2f}, y {box.y[0]:.2f}..{box.y[1]:.2f}, "
            f"z {box.z[0]:.2f}..{box.z[1]:.2f} m")


def _no_object_detail(points_W: np.ndarray, in_box: np.ndarray, kept: np.ndarray,
                      plane: Plane, config: SegmentationConfig) -> str:
    """Where the points went: how many are left above the table inside the workspace box, and
    the largest cluster above the table outside the box, if there is one."""
    text = (f"{len(kept)} points above the table inside the workspace box "
            f"({_box_text(config.workspace)}), no cluster of >= {config.cluster.min_points}")
    outside = np.flatnonzero(~in_box)
    outside = outside[plane.height(points_W[outside]) > config.table_margin]
    if len(outside) > config.max_outside_points:
        rng = np.random.default_rng(config.seed)
        outside = rng.choice(outside, config.max_outside_points, replace=False)
    clusters = euclidean_clusters(points_W[outside], config.cluster) if len(outside) else []
    if clusters:
        info = describe_cluster(points_W[outside][clusters[0]])
        centre = ", ".join(f"{v:.2f}" for v in info.centroid_W)
        text += (f"; the largest cluster above the table outside it has {info.size} points at "
                 f"({centre}) m: move the object into the box or widen "
                 "SegmentationConfig.workspace")
    return text


def segment_object(depth, K, X_WC, rgb=None,
                   config: SegmentationConfig | None = None) -> SegmentationResult:
    """Segment the object on the table in one frame.

    ``depth``: H x W [m] (float; NaN/inf/0 invalid) or a Drake ``ImageDepth32F``; ``K``: 3x3
    intrinsics [px]; ``X_WC``: pose of the camera's optical frame in world (4x4 or
    ``RigidTransform``); ``rgb``: optional H x W x 3/4 uint8 (or Drake image) aligned to the
    depth. Raises SegmentationInputError on malformed arrays; failures of the scene (no valid
    depth, no table, no object) come back as ``success=False`` with a status.
    """
    config = config or SegmentationConfig()
    clock = _Clock()
    depth = as_depth_array(depth)
    colour = rgb_float(rgb, depth.shape)
    cloud = depth_to_points_W(depth, K, X_WC, config.depth_range)
    clock.lap("points")
    if len(cloud.points_W) == 0:
        low, high = config.depth_range
        return _fail("invalid_depth", clock,
                     detail=f"no pixel has a depth in {low}..{high} m")
    in_box = config.workspace.contains(cloud.points_W)
    fit = fit_table_plane(cloud.points_W[in_box], config.ransac,
                          np.random.default_rng(config.seed))
    clock.lap("plane")
    if fit.plane is None:
        detail = (f"{int(in_box.sum())} of {len(cloud.points_W)} points inside the workspace "
                  f"box ({_box_text(config.workspace)}); no plane within "
                  f"{np.degrees(config.ransac.max_tilt):.0f} deg of level holds "
                  f"{config.ransac.min_inlier_fraction:.0%} of them")
        return _fail("no_table", clock, valid_pixels=len(cloud.points_W), detail=detail)
    index = _keep(cloud.points_W, np.flatnonzero(in_box), fit.plane, config)
    clock.lap("filter")
    clusters = [index[c] for c in euclidean_clusters(cloud.points_W[index], config.cluster)]
    clock.lap("cluster")
    if not clusters:
        detail = _no_object_detail(cloud.points_W, in_box, index, fit.plane, config)
        return _fail("no_object", clock, plane=fit.plane, valid_pixels=len(cloud.points_W),
                     detail=detail)
    mask = cloud.mask(clusters[0])
    crop = crop_object(colour, depth, valid_depth(depth, config.depth_range), mask, config.crop)
    clock.lap("crop")
    others = [describe_cluster(cloud.points_W[c]) for c in clusters[1:]]
    if others:
        _log.info("segmentation: %d further clusters (sizes %s); picked the largest (%d)",
                  len(others), [o.size for o in others], len(clusters[0]))
    return SegmentationResult(
        True, "ok", points_W=cloud.points_W[clusters[0]], pixel_mask=mask,
        crop_rgbd=crop.rgbd, crop_mask=crop.mask, crop_box=crop.box,
        object_cluster=describe_cluster(cloud.points_W[clusters[0]]), other_clusters=others,
        plane=fit.plane, valid_pixels=len(cloud.points_W), timings=clock.done())
