"""Signed-distance volumes of several objects for batched, differentiable queries in torch.

Each object's SDF (``planner.sdf_grid.ObjectSdf``, negative inside) is resampled on a cube of
``resolution``^3 points centred on the object's bounding box, its side the box's longest side
plus ``2 * padding``. :meth:`SdfVolumes.distance` samples them trilinearly (``grid_sample``;
gradients flow to the query points); outside a cube the border value plus the distance to the
cube is returned, as ``ObjectSdf.distance`` does."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

__all__ = ["SdfVolumes"]


class SdfVolumes:
    """values: N x 1 x R x R x R (z, y, x order, as ``grid_sample`` reads), lower corner ``lo``
    N x 3 [m] and cube side ``side`` N [m], in each object's own frame."""

    def __init__(self, values: torch.Tensor, lo: torch.Tensor, side: torch.Tensor) -> None:
        self.values, self.lo, self.side = values.float(), lo.float(), side.float()

    def __len__(self) -> int:
        return int(self.values.shape[0])

    @classmethod
    def from_sdfs(cls, sdfs, resolution: int = 48, padding: float = 0.08) -> SdfVolumes:
        """Resample ObjectSdf grids (each in its object's frame)."""
        values, los, sides = [], [], []
        for sdf in sdfs:
            bounds = np.asarray(sdf.mesh.bounds, dtype=float)
            centre = bounds.mean(axis=0)
            side = float(np.max(bounds[1] - bounds[0])) + 2.0 * padding
            lo = centre - side / 2.0
            axis = np.linspace(0.0, side, resolution)
            z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")
            points = np.stack([x, y, z], axis=-1).reshape(-1, 3) + lo
            values.append(np.asarray(sdf.distance(points), dtype=np.float32)
                          .reshape(resolution, resolution, resolution))
            los.append(lo)
            sides.append(side)
        return cls(torch.from_numpy(np.stack(values))[:, None], torch.tensor(np.array(los)),
                   torch.tensor(sides))

    def subset(self, index) -> SdfVolumes:
        index = torch.as_tensor(index, dtype=torch.long)
        return SdfVolumes(self.values[index], self.lo[index], self.side[index])

    def distance(self, points: torch.Tensor, index: torch.Tensor | None = None) -> torch.Tensor:
        """Signed distance [m] of points B x P x 3 (in the objects' frames); row b queries
        object ``index[b]`` (default: object b, or object 0 when there is one)."""
        B, P = points.shape[:2]
        if index is None:
            index = torch.zeros(B, dtype=torch.long) if len(self) == 1 else torch.arange(B)
        lo = self.lo[index].to(points.dtype)[:, None]
        side = self.side[index].to(points.dtype)[:, None, None]
        u = (points - lo) / side * 2.0 - 1.0
        inside = u.clamp(-1.0, 1.0)
        volume = self.values[index] if len(self) > 1 or B == 1 else \
            self.values.expand(B, -1, -1, -1, -1)
        sampled = F.grid_sample(volume.to(points.dtype), inside.view(B, P, 1, 1, 3),
                                mode="bilinear", padding_mode="border", align_corners=True)
        far = torch.linalg.norm((u - inside) * side / 2.0, dim=-1)
        return sampled.view(B, P) + far
