"""ChArUco board detection and pose: ``cv2.aruco.CharucoDetector`` finds the markers and
interpolates the chessboard corners, ``cv2.solvePnP`` (IPPE for planar targets, refined by
Levenberg-Marquardt) gives ``X_CB``, the pose of the board frame B (see cell.board) in the
camera's optical frame C (+z forward, +x right, +y down)."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import cv2
import numpy as np
from pydrake.math import RigidTransform

from calibration.errors import BoardNotVisibleError
from calibration.intrinsics import CameraIntrinsics
from calibration.poses import rigid_from_rvec
from cell.board import DEFAULT_BOARD, CharucoBoardSpec, make_board

__all__ = ["BoardDetectionConfig", "BoardPoseResult", "detect_board_pose", "to_gray"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BoardDetectionConfig:
    """Thresholds of board detection and pose estimation."""

    min_corners: int = 6
    """Fewest interpolated chessboard corners accepted for a pose [-] (PnP needs >= 4)."""
    max_reprojection_error_px: float = 2.0
    """Largest RMS reprojection error [px] of an accepted pose."""
    subpixel_markers: bool = True
    """Refine marker corners to sub-pixel accuracy before corner interpolation."""


@dataclass(frozen=True)
class BoardPoseResult:
    """Outcome of :func:`detect_board_pose`.

    status: ``ok``, ``board_not_visible`` (no marker found), ``too_few_corners``,
    ``pnp_failed`` or ``reprojection_error_too_large``.
    X_CB: board pose in the camera (None unless success); reprojection_error_px: RMS [px];
    n_corners: chessboard corners used; corner_ids (N,), image_points (N, 2) [px],
    object_points (N, 3) [m, board frame] of those corners.
    """

    success: bool
    status: str
    X_CB: RigidTransform | None = None
    reprojection_error_px: float = float("nan")
    n_corners: int = 0
    n_markers: int = 0
    corner_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    image_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    object_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def require(self) -> BoardPoseResult:
        """Return ``self`` if successful, else raise :class:`BoardNotVisibleError` saying why."""
        if not self.success:
            raise BoardNotVisibleError(
                f"ChArUco board pose not found: {self.status} ({self.n_markers} markers, "
                f"{self.n_corners} corners, RMS {self.reprojection_error_px:.2f} px); check that "
                "the board is in the camera's view, lit and not occluded")
        return self


def to_gray(image) -> np.ndarray:
    """Grey uint8 image from a Drake image (``.data``) or an array: grey, RGB or RGBA."""
    data = np.asarray(getattr(image, "data", image))
    if data.ndim == 3 and data.shape[2] == 1:
        data = data[:, :, 0]
    if data.ndim == 3:
        data = cv2.cvtColor(np.ascontiguousarray(data[:, :, :3]), cv2.COLOR_RGB2GRAY)
    return np.ascontiguousarray(data, dtype=np.uint8)


def _detector(spec: CharucoBoardSpec, intrinsics: CameraIntrinsics,
              config: BoardDetectionConfig) -> cv2.aruco.CharucoDetector:
    charuco = cv2.aruco.CharucoParameters()
    charuco.cameraMatrix = intrinsics.K
    charuco.distCoeffs = intrinsics.dist
    markers = cv2.aruco.DetectorParameters()
    if config.subpixel_markers:
        markers.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.CharucoDetector(make_board(spec), charuco, markers)


def _solve_pnp(object_points, image_points, intrinsics):
    ok, rvec, tvec = cv2.solvePnP(object_points, image_points, intrinsics.K, intrinsics.dist,
                                  flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(object_points, image_points, intrinsics.K,
                                      intrinsics.dist, rvec, tvec)
    projected, _ = cv2.projectPoints(object_points, rvec, tvec, intrinsics.K, intrinsics.dist)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - image_points) ** 2, 1))))
    return rvec, tvec, rms


def detect_board_pose(image, intrinsics: CameraIntrinsics,
                      spec: CharucoBoardSpec = DEFAULT_BOARD,
                      config: BoardDetectionConfig = BoardDetectionConfig()) -> BoardPoseResult:
    """Detect the board in ``image`` (grey, RGB(A) array or Drake image) and estimate ``X_CB``.

    Never raises for a missing board: returns ``success=False`` with the reason in ``status``
    (call ``.require()`` to raise :class:`BoardNotVisibleError`).
    """
    gray = to_gray(image)
    intrinsics.check_image(gray.shape)
    corners, ids, _, marker_ids = _detector(spec, intrinsics, config).detectBoard(gray)
    n_markers = 0 if marker_ids is None else len(marker_ids)
    if n_markers == 0:
        return BoardPoseResult(False, "board_not_visible")
    n_corners = 0 if ids is None else len(ids)
    if n_corners < max(4, config.min_corners):
        return BoardPoseResult(False, "too_few_corners", n_corners=n_corners, n_markers=n_markers)
    ids = ids.reshape(-1).astype(int)
    image_points = corners.reshape(-1, 2).astype(float)
    object_points = make_board(spec).getChessboardCorners()[ids].astype(float)
    solved = _solve_pnp(object_points, image_points, intrinsics)
    if solved is None:
        return BoardPoseResult(False, "pnp_failed", n_corners=n_corners, n_markers=n_markers)
    rvec, tvec, rms = solved
    status = "ok" if rms <= config.max_reprojection_error_px else "reprojection_error_too_large"
    _log.debug("board: %d markers, %d corners, RMS %.3f px", n_markers, n_corners, rms)
    return BoardPoseResult(status == "ok", status, rigid_from_rvec(rvec, tvec), rms, n_corners,
                           n_markers, ids, image_points, object_points)
