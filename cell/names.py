"""Model instance names of the cell's other models (directives and generated SDF); the arm's
and the hand's are in ``cell.panda`` and ``cell.barrett``."""

from __future__ import annotations

__all__ = ["ADAPTER_MODEL", "BOARD_MODEL", "BOARD_SDF", "TABLE_MODEL"]

TABLE_MODEL = "table"
ADAPTER_MODEL = "adapter"
BOARD_MODEL = "charuco_board"
"""The ChArUco board's model and body name."""
BOARD_SDF = "charuco_board/charuco_board.sdf"
"""The board's model file, relative to ``sdf/`` (``cell.paths.package_uri``)."""
