"""What Multi-FinGAN trains on, as tensors (``TrainingSet``), and the image preprocessing that
training and inference share (``prepare_image``).

A view v has its frame V (``models.multifingan.network``): ``X_OV[v]`` maps points in V to the
object's true frame O (where its grasps and its SDF volume are). A training sample pairs a view
with one grasp of its object, expressed in V: ``X_VH = inv(X_OV[v]) @ X_OH[g]``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from models.multifingan.volumes import SdfVolumes

__all__ = ["IMAGE_MEAN", "IMAGE_STD", "TrainingSet", "prepare_image", "resting_table_plane",
           "view_context"]

IMAGE_MEAN = (0.485, 0.456, 0.406)
IMAGE_STD = (0.229, 0.224, 0.225)
"""Normalisation of the RGB channels (the usual ImageNet statistics)."""


def prepare_image(crop_rgbd: np.ndarray, crop_mask: np.ndarray, depth_scale: float
                  ) -> np.ndarray:
    """S x S x 4 crop (RGB in [0, 1], depth [m], 0 / NaN / inf: none) and S x S mask -> 5 x S x
    S float32: normalised RGB, depth relative to the object's median depth / ``depth_scale``
    (0 where there is none), mask."""
    crop = np.asarray(crop_rgbd, dtype=np.float32)
    rgb = (crop[..., :3] - np.array(IMAGE_MEAN, np.float32)) / np.array(IMAGE_STD, np.float32)
    depth = crop[..., 3]
    valid = np.isfinite(depth) & (depth > 0.0)
    mask = np.asarray(crop_mask, dtype=bool)
    on_object = valid & mask
    reference = float(np.median(depth[on_object])) if on_object.any() else \
        (float(np.median(depth[valid])) if valid.any() else 0.0)
    rel = np.where(valid, (depth - reference) / depth_scale, 0.0).clip(-5.0, 5.0)
    return np.concatenate([rgb.transpose(2, 0, 1), rel[None], mask[None].astype(np.float32)]
                          ).astype(np.float32)


def view_context(X_WC: np.ndarray, X_WOhat: np.ndarray, extent: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X_WV 4 x 4, object centre in C (3), extent (3)) of one view: V has C's axes at the
    estimated object centre."""
    X_WV = np.eye(4)
    X_WV[:3, :3] = X_WC[:3, :3]
    X_WV[:3, 3] = X_WOhat[:3, 3]
    centre_C = X_WC[:3, :3].T @ (X_WOhat[:3, 3] - X_WC[:3, 3])
    return X_WV, centre_C, np.asarray(extent, dtype=float)


def resting_table_plane(X_WO: np.ndarray, vertices_O: np.ndarray) -> np.ndarray:
    """(nx, ny, nz, offset) in O of the table an object rests on at pose X_WO: normal the
    world's up seen in O, through the object's lowest vertex (n . p + offset >= 0 above it)."""
    normal = np.asarray(X_WO, float)[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    return np.array([*normal, -float(np.min(np.asarray(vertices_O, float) @ normal))])


@dataclass
class TrainingSet:
    """Views (images 5 x S x S, their object, X_OV, centre in C, extent of the completed mesh,
    and the table the object stands on in the view, in O), the objects' grasps (X_OH in O,
    closed q, class, object) with per-object ranges, each object's multi-label class vector and
    SDF volume (true mesh, in O)."""

    names: list[str]
    images: torch.Tensor          # V x 5 x S x S (float16)
    view_object: torch.Tensor     # V
    X_OV: torch.Tensor            # V x 4 x 4
    centre_C: torch.Tensor        # V x 3
    extent: torch.Tensor          # V x 3
    grasp_X_OH: torch.Tensor      # G x 4 x 4
    grasp_q: torch.Tensor         # G x 7
    grasp_class: torch.Tensor     # G
    grasp_start: torch.Tensor     # N + 1: object k's grasps are rows grasp_start[k]:[k+1]
    class_vector: torch.Tensor    # N x 7
    volumes: SdfVolumes
    meshes: list = field(default_factory=list)  # true meshes in O (trimesh), for validation
    families: list[str] = field(default_factory=list)
    table_O: torch.Tensor | None = None  # V x 4: the view's table plane in O (n . p + off >= 0)

    def __post_init__(self) -> None:
        counts = self.grasp_start[1:] - self.grasp_start[:-1]
        if len(self.images) == 0 or len(counts) == 0 or int(counts.min()) < 1:
            raise ValueError("a training set needs views and >= 1 grasp for every object")
        if self.table_O is not None and tuple(self.table_O.shape) != (self.num_views, 4):
            raise ValueError(f"table_O must be one plane (4) per view ({self.num_views}), got "
                             f"{tuple(self.table_O.shape)}")

    @property
    def num_views(self) -> int:
        return int(self.images.shape[0])

    def sample_grasps(self, views: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """One grasp row per view, of the view's object: a class drawn uniformly among the
        classes the object's grasps have, then one of its grasps of that class. The classes
        are far from balanced (pinch grasps outnumber wraps 20 to 1 in the data), so drawing
        grasps uniformly would teach the generator little but pinches."""
        if not hasattr(self, "_by_class"):
            self._by_class = []
            for k in range(len(self.grasp_start) - 1):
                lo, hi = int(self.grasp_start[k]), int(self.grasp_start[k + 1])
                classes = self.grasp_class[lo:hi]
                self._by_class.append([lo + torch.nonzero(classes == c).view(-1)
                                       for c in torch.unique(classes)])
        u = torch.rand(len(views), 2, generator=generator)
        rows = []
        for i, o in enumerate(self.view_object[views].tolist()):
            groups = self._by_class[o]
            group = groups[min(int(u[i, 0] * len(groups)), len(groups) - 1)]
            rows.append(group[min(int(u[i, 1] * len(group)), len(group) - 1)])
        return torch.stack(rows)
