"""Camera calibration: the ChArUco board specification (detection and hand-eye come later)."""

from calibration.board import DEFAULT_BOARD, CharucoBoardSpec, board_image, make_board
from calibration.errors import BoardSpecError, CalibrationError

__all__ = [
    "DEFAULT_BOARD",
    "BoardSpecError",
    "CalibrationError",
    "CharucoBoardSpec",
    "board_image",
    "make_board",
]
