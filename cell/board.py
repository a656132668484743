"""The ChArUco calibration board: its specification, kept in this one place.

The board model in ``sdf/charuco_board/`` (texture and size) is generated from
:data:`DEFAULT_BOARD`, and calibration detects the same board, so the two cannot disagree.

Board frame B (OpenCV's convention for ``cv2.aruco.CharucoBoard``): origin at the top-left
corner of the chessboard pattern, +x along the columns (to the right in the texture), +y along
the rows (down in the texture), +z into the board; the printed face is seen from -z.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cell.errors import BoardSpecError


@dataclass(frozen=True)
class CharucoBoardSpec:
    """A ChArUco board. Lengths in metres.

    squares_x, squares_y: chessboard squares along x (columns) and y (rows).
    square_length: side of one chessboard square [m].
    marker_length: side of the Aruco marker inside a white square [m].
    dictionary: name of an OpenCV predefined Aruco dictionary (``cv2.aruco.DICT_*``).
    """

    squares_x: int = 7
    squares_y: int = 5
    square_length: float = 0.04
    marker_length: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise BoardSpecError(
                "A ChArUco board needs at least 2x2 squares, got "
                f"{self.squares_x}x{self.squares_y}.")
        if not 0 < self.marker_length < self.square_length:
            raise BoardSpecError(
                f"marker_length ({self.marker_length} m) must be positive and smaller than "
                f"square_length ({self.square_length} m).")
        if not hasattr(cv2.aruco, self.dictionary):
            valid = [n for n in dir(cv2.aruco) if n.startswith("DICT_")][:8]
            raise BoardSpecError(
                f"Unknown Aruco dictionary {self.dictionary!r}; valid names include {valid}.")

    @property
    def size(self) -> tuple[float, float]:
        """(width along x, height along y) of the chessboard pattern [m]."""
        return self.squares_x * self.square_length, self.squares_y * self.square_length


DEFAULT_BOARD = CharucoBoardSpec()


def make_board(spec: CharucoBoardSpec = DEFAULT_BOARD) -> cv2.aruco.CharucoBoard:
    """The OpenCV board object for ``spec``."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_length,
                                  spec.marker_length, dictionary)


def board_image(spec: CharucoBoardSpec = DEFAULT_BOARD, pixels_per_metre: float = 5000.0
                ) -> np.ndarray:
    """Grey-scale image (uint8) of the pattern, no margin: pixel (0, 0) is the board origin."""
    width, height = spec.size
    size = (round(width * pixels_per_metre), round(height * pixels_per_metre))
    return make_board(spec).generateImage(size, marginSize=0, borderBits=1)
