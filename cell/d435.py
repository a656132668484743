"""Intel RealSense D435 depth figures (Intel's published datasheet and depth-tuning figures),
kept in this one place: the twin's depth noise (``station.twin.depth_noise``) is built from them.

A stereo camera's depth error grows with the square of the distance: a disparity error of
``subpixel`` pixels at focal length ``f`` [px] and baseline ``b`` [m] gives an RMS depth error
``z**2 * subpixel / (f * b)`` at depth ``z``."""

from __future__ import annotations

import math

__all__ = ["D435_BASELINE_M", "D435_DEPTH_HFOV_DEG", "D435_DEPTH_UNIT_M",
           "D435_DEPTH_WIDTH_PX", "D435_SUBPIXEL_RMS_PX", "d435_depth_focal_px"]

D435_BASELINE_M = 0.050
"""Distance between the two infrared imagers [m]."""
D435_DEPTH_HFOV_DEG = 87.0
"""Horizontal field of view of the depth imagers [deg] (datasheet: 87 +/- 3)."""
D435_DEPTH_WIDTH_PX = 848
"""Width of the depth stream at its recommended resolution (848 x 480) [px]."""
D435_SUBPIXEL_RMS_PX = 0.08
"""Typical RMS disparity error of a well-textured scene [px] (Intel's tuning figure; 0.05-0.1)."""
D435_DEPTH_UNIT_M = 0.001
"""Depth step of the Z16 stream at the default depth scale [m]."""


def d435_depth_focal_px(width_px: int = D435_DEPTH_WIDTH_PX,
                        hfov_deg: float = D435_DEPTH_HFOV_DEG) -> float:
    """Focal length [px] of the depth imager at a stream width (447 px at 848 px)."""
    return 0.5 * width_px / math.tan(math.radians(0.5 * hfov_deg))
