"""Writes (and checks) the generated model files under ``sdf/``.

``apps/make_models.py`` calls :func:`write_models`; a test calls :func:`stale_models` so that the
committed files can never drift from their generators.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from cell.authoring.barrett import bh282_sdf
from cell.authoring.panda import panda_sdf
from cell.authoring.scene import (
    adapter_sdf,
    board_obj,
    board_sdf,
    board_texture,
    d435_sdf,
    table_sdf,
)

_log = logging.getLogger(__name__)


def _text_files() -> dict[str, Callable[[], str]]:
    return {
        "panda/panda_arm.sdf": panda_sdf,
        "barrett/bh282.sdf": bh282_sdf,
        "barrett/bh282_torqueswitch.sdf": lambda: bh282_sdf(distal_coupled=False),
        "adapter/panda_bh_adapter.sdf": adapter_sdf,
        "table/table.sdf": table_sdf,
        "d435/d435.sdf": d435_sdf,
        "charuco_board/charuco_board.sdf": board_sdf,
        "charuco_board/charuco_board.obj": lambda: board_obj()[0],
        "charuco_board/charuco_board.mtl": lambda: board_obj()[1],
    }


TEXTURE_PATH = "charuco_board/charuco_board_texture.png"


def write_models(sdf_dir: Path) -> list[Path]:
    """Generate every model file into ``sdf_dir``; returns the paths written."""
    written = []
    for rel, make in _text_files().items():
        path = sdf_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(make())
        written.append(path)
    texture = sdf_dir / TEXTURE_PATH
    if not cv2.imwrite(str(texture), board_texture()):
        raise OSError(f"Could not write the board texture to {texture}.")
    written.append(texture)
    _log.info("wrote %d model files under %s", len(written), sdf_dir)
    return written


def stale_models(sdf_dir: Path) -> list[str]:
    """Relative paths whose content differs from what the generators produce now."""
    stale = [rel for rel, make in _text_files().items()
             if not (sdf_dir / rel).is_file() or (sdf_dir / rel).read_text() != make()]
    image = cv2.imread(str(sdf_dir / TEXTURE_PATH), cv2.IMREAD_GRAYSCALE)
    if image is None or not np.array_equal(image, board_texture()):
        stale.append(TEXTURE_PATH)
    return stale
