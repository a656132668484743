"""Camera calibration: the ChArUco board specification, board detection and pose, camera
extrinsics from the board at a known pose, eye-to-hand calibration with the board held by the
hand, and the scenario YAML fragment / report they produce. The board itself (specification,
printed image) is a fact of the cell: ``cell.board``, re-exported here."""

from calibration.collect import CollectionConfig, collect_hand_eye_samples, gripper_pose
from calibration.detection import (
    BoardDetectionConfig,
    BoardPoseResult,
    detect_board_pose,
    to_gray,
)
from calibration.errors import (
    BoardNotVisibleError,
    CalibrationError,
    CameraIntrinsicsError,
    HandEyeError,
)
from calibration.extrinsics import ExtrinsicsResult, camera_pose_from_board
from calibration.hand_eye import (
    HandEyeConfig,
    HandEyeResult,
    HandEyeSample,
    PoseResidual,
    solve_eye_to_hand,
)
from calibration.intrinsics import CameraIntrinsics
from calibration.motion import CalibrationMoveResult, PlannedMover, PlannedMoverConfig
from calibration.output import (
    camera_scenario_fragment,
    extrinsics_report,
    hand_eye_report,
    pose_dict,
)
from calibration.poses import pose_error, rigid_from_rvec, rvec_from_rigid
from calibration.synthetic import SyntheticViewConfig, synthetic_board_view
from calibration.twin import HeldBoardMount, held_board_scenario
from calibration.views import ViewPlanConfig, plan_board_views
from calibration.workflow import (
    EyeToHandConfig,
    EyeToHandRun,
    configured_camera_pose,
    run_board_extrinsics,
    run_eye_to_hand,
)
from cell.board import DEFAULT_BOARD, CharucoBoardSpec, board_image, make_board
from cell.errors import BoardSpecError

__all__ = [
    "DEFAULT_BOARD",
    "BoardDetectionConfig",
    "BoardNotVisibleError",
    "BoardPoseResult",
    "BoardSpecError",
    "CalibrationError",
    "CameraIntrinsics",
    "CameraIntrinsicsError",
    "CharucoBoardSpec",
    "CollectionConfig",
    "EyeToHandConfig",
    "EyeToHandRun",
    "ExtrinsicsResult",
    "CalibrationMoveResult",
    "PlannedMover",
    "PlannedMoverConfig",
    "HandEyeConfig",
    "HandEyeError",
    "HandEyeResult",
    "HandEyeSample",
    "HeldBoardMount",
    "PoseResidual",
    "SyntheticViewConfig",
    "ViewPlanConfig",
    "board_image",
    "camera_pose_from_board",
    "camera_scenario_fragment",
    "collect_hand_eye_samples",
    "configured_camera_pose",
    "detect_board_pose",
    "extrinsics_report",
    "gripper_pose",
    "hand_eye_report",
    "held_board_scenario",
    "make_board",
    "plan_board_views",
    "run_board_extrinsics",
    "run_eye_to_hand",
    "rvec_from_rigid",
    "pose_dict",
    "pose_error",
    "rigid_from_rvec",
    "solve_eye_to_hand",
    "synthetic_board_view",
    "to_gray",
]
