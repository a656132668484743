"""The network's input crop: RGB-D, square, centred on the object's image mask."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.config import CropConfig
from perception.errors import SegmentationInputError

__all__ = ["CropBox", "ObjectCrop", "crop_object", "rgb_float"]


@dataclass(frozen=True)
class CropBox:
    """Window ``[u0, u1) x [v0, v1)`` [px] in the full image (may extend past its border,
    which is zero-filled); ``scale`` = output size / window side."""

    u0: int
    v0: int
    u1: int
    v1: int
    scale: float


@dataclass(frozen=True)
class ObjectCrop:
    """``rgbd`` (S x S x 4 float32: R, G, B in [0, 1] (0 without RGB), depth [m] with 0 where
    invalid), ``mask`` (S x S bool, the object), and the ``box`` it was cut from."""

    rgbd: np.ndarray
    mask: np.ndarray
    box: CropBox


def rgb_float(rgb, shape: tuple[int, int]) -> np.ndarray:
    """H x W x 3 float32 in [0, 1] from an RGB(A) uint8 image (or a Drake image); zeros if
    ``rgb`` is None."""
    if rgb is None:
        return np.zeros((*shape, 3), dtype=np.float32)
    array = np.asarray(getattr(rgb, "data", rgb))
    if array.ndim != 3 or array.shape[:2] != tuple(shape) or array.shape[2] not in (3, 4):
        raise SegmentationInputError(
            f"rgb must be H x W x 3 or x 4 with H x W = depth's {shape}, got {array.shape}")
    scale = 255.0 if array.dtype == np.uint8 else 1.0
    return (array[:, :, :3].astype(np.float32) / scale).astype(np.float32)


def _window(mask: np.ndarray, config: CropConfig) -> tuple[int, int, int]:
    """Top-left corner and side [px] of the square window around the mask."""
    v, u = np.nonzero(mask)
    extent = max(u.max() - u.min() + 1, v.max() - v.min() + 1)
    side = int(max(config.size, np.ceil(config.padding * extent)))
    cu, cv = (u.min() + u.max() + 1) / 2.0, (v.min() + v.max() + 1) / 2.0
    return int(round(cu - side / 2.0)), int(round(cv - side / 2.0)), side


def _cut(image: np.ndarray, u0: int, v0: int, side: int) -> np.ndarray:
    """``image[v0:v0+side, u0:u0+side]`` with zeros outside the image."""
    out = np.zeros((side, side) + image.shape[2:], dtype=image.dtype)
    h, w = image.shape[:2]
    su0, sv0 = max(u0, 0), max(v0, 0)
    su1, sv1 = min(u0 + side, w), min(v0 + side, h)
    if su1 > su0 and sv1 > sv0:
        out[sv0 - v0:sv1 - v0, su0 - u0:su1 - u0] = image[sv0:sv1, su0:su1]
    return out


def crop_object(rgb: np.ndarray, depth: np.ndarray, valid: np.ndarray, mask: np.ndarray,
                config: CropConfig) -> ObjectCrop:
    """Cut the square window centred on ``mask``'s bounding box; a window larger than
    ``config.size`` (big object) is resized: area averaging for RGB, nearest for depth/mask."""
    u0, v0, side = _window(mask, config)
    depth_clean = np.where(valid, depth, 0.0).astype(np.float32)
    stack = np.concatenate([rgb, depth_clean[:, :, None]], axis=2)
    rgbd = _cut(stack, u0, v0, side)
    crop_mask = _cut(mask, u0, v0, side)
    if side != config.size:
        size = (config.size, config.size)
        colour = cv2.resize(rgbd[:, :, :3], size, interpolation=cv2.INTER_AREA)
        depth_small = cv2.resize(rgbd[:, :, 3], size, interpolation=cv2.INTER_NEAREST)
        rgbd = np.concatenate([colour, depth_small[:, :, None]], axis=2)
        crop_mask = cv2.resize(crop_mask.astype(np.uint8), size,
                               interpolation=cv2.INTER_NEAREST).astype(bool)
    box = CropBox(u0, v0, u0 + side, v0 + side, config.size / side)
    return ObjectCrop(rgbd.astype(np.float32), crop_mask, box)
