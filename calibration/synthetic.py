"""Synthetic camera views of the board: the board texture warped by the exact homography of a
known pose ``X_CB`` (supersampled, then area-averaged), for tests with known ground truth."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from pydrake.math import RigidTransform

from calibration.intrinsics import CameraIntrinsics
from cell.board import DEFAULT_BOARD, CharucoBoardSpec, board_image

__all__ = ["SyntheticViewConfig", "synthetic_board_view"]


@dataclass(frozen=True)
class SyntheticViewConfig:
    pixels_per_metre: float = 4000.0
    """Resolution of the board texture [px/m]."""
    margin: float = 0.01
    """White plate margin around the pattern [m]."""
    supersample: int = 4
    """Render at this factor, then area-average down [-]."""
    background: int = 110
    """Grey level outside the plate [0-255]."""
    noise_sigma: float = 2.0
    """Std of additive Gaussian pixel noise [grey levels] (0: none)."""


def _homography(intrinsics: CameraIntrinsics, X_CB: RigidTransform, s: int,
                config: SyntheticViewConfig) -> np.ndarray:
    """Texture pixel -> supersampled image pixel, for points on the board plane z_B = 0."""
    ppm = config.pixels_per_metre
    margin_px = round(config.margin * ppm)
    texture_to_metres = np.array([[1 / ppm, 0, (0.5 - margin_px) / ppm],
                                  [0, 1 / ppm, (0.5 - margin_px) / ppm], [0, 0, 1]])
    R, t = X_CB.rotation().matrix(), X_CB.translation()
    plane_to_image = intrinsics.K @ np.column_stack([R[:, 0], R[:, 1], t])
    # Supersampled pixel u_s = s u + (s - 1) / 2 keeps pixel centres aligned after INTER_AREA.
    upscale = np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1]])
    return upscale @ plane_to_image @ texture_to_metres


def synthetic_board_view(X_CB: RigidTransform, intrinsics: CameraIntrinsics,
                         spec: CharucoBoardSpec = DEFAULT_BOARD,
                         config: SyntheticViewConfig = SyntheticViewConfig(),
                         rng: np.random.Generator | None = None) -> np.ndarray:
    """Grey uint8 image (intrinsics' size) of the board at ``X_CB`` (printed face towards the
    camera needs the board's +z pointing away from it). ``rng`` draws the pixel noise."""
    texture = board_image(spec, config.pixels_per_metre)
    margin_px = round(config.margin * config.pixels_per_metre)
    plate = cv2.copyMakeBorder(texture, margin_px, margin_px, margin_px, margin_px,
                               cv2.BORDER_CONSTANT, value=255)
    s = config.supersample
    H = _homography(intrinsics, X_CB, s, config)
    big = cv2.warpPerspective(plate, H, (intrinsics.width * s, intrinsics.height * s),
                              flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                              borderValue=config.background)
    image = cv2.resize(big, (intrinsics.width, intrinsics.height), interpolation=cv2.INTER_AREA)
    if config.noise_sigma > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        noisy = image.astype(float) + rng.normal(0.0, config.noise_sigma, image.shape)
        image = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    return image
