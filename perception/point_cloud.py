"""Depth image + intrinsics + camera pose -> point cloud in the world frame (vectorised).

Conventions: pixel ``(u, v)`` = (column, row); the camera frame C is the optical frame (+z along
the view, +x right, +y down), as Drake's ``RgbdSensor`` and librealsense use; depth is the
z coordinate [m] in C (not the ray length); ``K`` is the 3x3 pinhole matrix [px].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.errors import SegmentationInputError

__all__ = ["PointCloud", "as_depth_array", "as_pose_matrix", "depth_to_points_W", "valid_depth"]


@dataclass(frozen=True)
class PointCloud:
    """Valid pixels of one depth image as world-frame points.

    ``points_W`` (N x 3) [m]; ``pixels`` (N x 2) int ``(v, u)`` = (row, column) of each point;
    ``image_shape`` (H, W)."""

    points_W: np.ndarray
    pixels: np.ndarray
    image_shape: tuple[int, int]

    def mask(self, selection: np.ndarray | None = None) -> np.ndarray:
        """H x W bool image of the points (or of ``points[selection]``)."""
        pixels = self.pixels if selection is None else self.pixels[selection]
        image = np.zeros(self.image_shape, dtype=bool)
        image[pixels[:, 0], pixels[:, 1]] = True
        return image


def as_depth_array(depth) -> np.ndarray:
    """``depth`` as an H x W float array [m]: accepts H x W, H x W x 1, or a Drake image."""
    data = getattr(depth, "data", depth)
    array = np.asarray(data)
    if array.ndim == 3 and array.shape[2] == 1:
        array = array[:, :, 0]
    if array.ndim != 2 or array.size == 0:
        raise SegmentationInputError(
            f"depth must be an H x W (or H x W x 1) image [m], got shape {array.shape}")
    if array.dtype == np.uint16:
        raise SegmentationInputError(
            "depth is uint16 (raw z16 units); convert to metres with the device's depth scale")
    return array.astype(np.float64, copy=False)


def as_pose_matrix(X_WC) -> np.ndarray:
    """4x4 homogeneous matrix of ``X_WC`` (a 4x4 array or anything with ``GetAsMatrix4``)."""
    matrix = np.asarray(X_WC.GetAsMatrix4() if hasattr(X_WC, "GetAsMatrix4") else X_WC,
                        dtype=float)
    if matrix.shape != (4, 4):
        raise SegmentationInputError(f"X_WC must be a 4x4 pose, got shape {matrix.shape}")
    R = matrix[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise SegmentationInputError("X_WC's rotation is not orthonormal (det +1)")
    return matrix


def _check_intrinsics(K) -> np.ndarray:
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3) or K[0, 0] <= 0 or K[1, 1] <= 0 or K[2, 2] != 1.0 \
            or np.any(K[1:, 0] != 0) or K[2, 1] != 0:
        raise SegmentationInputError(
            f"K must be a 3x3 pinhole matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy "
            f"> 0 px, got {K.tolist() if K.size < 20 else K.shape}")
    return K


def valid_depth(depth: np.ndarray, depth_range: tuple[float, float]) -> np.ndarray:
    """H x W bool: finite depth inside ``depth_range`` [m] (NaN, inf, 0 are invalid)."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (depth >= depth_range[0]) & (depth <= depth_range[1])


def depth_to_points_W(depth, K, X_WC, depth_range: tuple[float, float]) -> PointCloud:
    """Back-project every valid pixel: ``p_C = z K^-1 [u, v, 1]``, ``p_W = X_WC p_C``
    (K^-1 applied in closed form: upper-triangular K with skew ``K[0, 1]``)."""
    depth = as_depth_array(depth)
    K = _check_intrinsics(K)
    X_WC = as_pose_matrix(X_WC)
    v, u = np.nonzero(valid_depth(depth, depth_range))
    z = depth[v, u]
    y_n = (v - K[1, 2]) / K[1, 1]
    x_n = (u - K[0, 2] - K[0, 1] * y_n) / K[0, 0]
    R, p = X_WC[:3, :3], X_WC[:3, 3]
    p_W = (np.outer(x_n * z, R[:, 0]) + np.outer(y_n * z, R[:, 1]) + np.outer(z, R[:, 2])
           + p)
    return PointCloud(p_W, np.stack([v, u], axis=1), depth.shape)
