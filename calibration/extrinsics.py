"""Camera extrinsics ``X_WC`` from one image of the board at a known pose ``X_WB`` in the robot
base/world frame: ``X_WC = X_WB X_CB^-1``."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.math import RigidTransform

from calibration.detection import BoardDetectionConfig, BoardPoseResult, detect_board_pose
from calibration.intrinsics import CameraIntrinsics
from cell.board import DEFAULT_BOARD, CharucoBoardSpec

__all__ = ["ExtrinsicsResult", "camera_pose_from_board"]


@dataclass(frozen=True)
class ExtrinsicsResult:
    """success/status as in ``board`` (the detection result); X_WC: camera optical frame in
    world (None unless success); reprojection_error_px: RMS [px] of the board corners."""

    success: bool
    status: str
    X_WC: RigidTransform | None
    board: BoardPoseResult

    @property
    def reprojection_error_px(self) -> float:
        return self.board.reprojection_error_px


def camera_pose_from_board(image, intrinsics: CameraIntrinsics, X_WB: RigidTransform,
                           spec: CharucoBoardSpec = DEFAULT_BOARD,
                           config: BoardDetectionConfig = BoardDetectionConfig(),
                           require: bool = True) -> ExtrinsicsResult:
    """``X_WC`` from ``image`` of the board at ``X_WB`` [m].

    ``require=True`` raises :class:`BoardNotVisibleError` when the board's pose is not found;
    with ``False`` the failure is returned (``success=False``, ``X_WC=None``).
    """
    board = detect_board_pose(image, intrinsics, spec, config)
    if require:
        board.require()
    if not board.success:
        return ExtrinsicsResult(False, board.status, None, board)
    return ExtrinsicsResult(True, "ok", X_WB @ board.X_CB.inverse(), board)
