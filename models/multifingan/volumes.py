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

    def _index(self, B: int, index: torch.Tensor | None) -> torch.Tensor:
        if index is None:
            return torch.zeros(B, dtype=torch.long) if len(self) == 1 else torch.arange(B)
        return index

    def normalizer(self, B: int, index: torch.Tensor | None = None,
                   X_OF: torch.Tensor | None = None, dtype=torch.float32
                   ) -> tuple[torch.Tensor, torch.Tensor]:
        """(M B x 3 x 3, m B x 3) with ``u = M p + m`` the grid coordinates in [-1, 1] of a
        point p given in frame F (X_OF: B x 4 x 4 to the objects' frames; None: F is O)."""
        index = self._index(B, index)
        scale = (2.0 / self.side[index]).to(dtype)[:, None]
        lo = self.lo[index].to(dtype)
        if X_OF is None:
            M = torch.eye(3, dtype=dtype).expand(B, 3, 3) * scale[:, :, None]
            return M, -lo * scale - 1.0
        X = X_OF.to(dtype)
        return X[:, :3, :3] * scale[:, :, None], (X[:, :3, 3] - lo) * scale - 1.0

    def sample_normalized(self, u: torch.Tensor, index: torch.Tensor | None = None
                          ) -> torch.Tensor:
        """Signed distance [m] at grid coordinates u (B x P x 3, from :meth:`normalizer`)."""
        B, P = u.shape[:2]
        index = self._index(B, index)
        volume = self.values[index] if len(self) > 1 or B == 1 else \
            self.values.expand(B, -1, -1, -1, -1)
        sampled = F.grid_sample(volume.to(u.dtype), u.view(B, P, 1, 1, 3), mode="bilinear",
                                padding_mode="border", align_corners=True).view(B, P)
        excess = (u.abs() - 1.0).clamp(min=0.0)
        if bool((excess > 0).any()):  # outside a cube: add the distance to it
            half = (self.side[index].to(u.dtype) / 2.0)[:, None]
            sampled = sampled + torch.linalg.norm(excess, dim=-1) * half
        return sampled

    def distance(self, points: torch.Tensor, index: torch.Tensor | None = None) -> torch.Tensor:
        """Signed distance [m] of points B x P x 3 (in the objects' frames); row b queries
        object ``index[b]`` (default: object b, or object 0 when there is one)."""
        B = points.shape[0]
        M, m = self.normalizer(B, index, dtype=points.dtype)
        u = points @ M.transpose(1, 2) + m[:, None]
        return self.sample_normalized(u, index)
