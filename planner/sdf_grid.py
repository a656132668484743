"""Signed distance of an object, exact near the surface and on a grid for batched queries.

``ObjectSdf.from_mesh`` builds, once per object, a regular grid of signed distances
(negative inside) over the mesh's bounds plus a margin. Candidate nearest triangles come from a
KD-tree of surface samples laid on every triangle at a fixed spacing s (so each point of each
triangle has a sample of the same triangle within s); the distance to each candidate is exact
(:mod:`planner.triangles`). Near the surface (nearest sample closer than ``band``) enough
candidates are taken to cover the ball of radius r_nearest + s, which contains a sample of the
true nearest triangle, so the answer is exact there; farther away fewer candidates are used
(errors far below the distance itself). The sign comes from ray-based containment (trimesh with
embree), so the mesh must be watertight. ``distance`` and ``gradient``
interpolate the grid trilinearly (fast, vectorised, for close-hand sweeps and volumes);
``exact`` answers a query exactly (for reported contacts). Interpolation runs through torch's
``grid_sample`` (about ten times faster than numpy here) and accepts numpy or torch points.

The build's point-wise queries run in chunks (``SdfGridConfig.near_chunk``, ``inside_chunk``),
a ``should_stop`` callable read between them: the completed 20 cm cracker box's grid (3 s here)
read it at least every 0.25 s. The values do not depend on the chunks (tested bit for bit).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from planner.errors import PlannerError, check_stop
from planner.triangles import closest_points_on_triangles

_log = logging.getLogger(__name__)


MAX_SURFACE_SAMPLES = 5e6
"""Surface samples a grid may hold (~ 0.5 GB with its tree): a 1 m cube at the default 1.5 mm
spacing needs 2.7e6; far more means a mesh in other units, which would exhaust memory."""


class MeshError(PlannerError):
    """An object mesh cannot be used (not watertight, empty, degenerate)."""


@dataclass(frozen=True)
class SdfGridConfig:
    """cell: grid cell edge [m], grown if an axis would need more than max_cells_per_axis;
    padding: margin around the mesh bounds [m]; sample_spacing: surface sample spacing s on
    each triangle [m]; band: distance [m] within which queries are exact; near_candidates /
    far_candidates: nearest samples whose triangles are tested, inside / outside the band [-];
    near_chunk / inside_chunk: grid points per chunk of the build [-].
    """

    cell: float = 0.0025
    max_cells_per_axis: int = 160
    padding: float = 0.04
    sample_spacing: float = 0.0015
    band: float = 0.006
    near_candidates: int = 16
    far_candidates: int = 4
    near_chunk: int = 8192
    """Grid points per chunk of the build's exact queries (about 0.1-0.25 s each), between
    reads of ``from_mesh``'s ``should_stop``; the values do not depend on it."""
    inside_chunk: int = 131072
    """Grid points per chunk of the build's inside test (about 0.1-0.2 s each)."""


@dataclass(frozen=True)
class ExactQuery:
    """Signed distance [m] (negative inside), closest surface point [m], outward unit normal
    there, and the index of the closest triangle, per query point."""

    distance: np.ndarray
    closest: np.ndarray
    normal: np.ndarray
    face: np.ndarray


class ObjectSdf:
    """Signed distance field of one watertight object mesh (object frame, metres)."""

    def __init__(self, mesh: trimesh.Trimesh, values: np.ndarray, origin: np.ndarray,
                 spacing: float, samples: np.ndarray, sample_faces: np.ndarray,
                 config: SdfGridConfig) -> None:
        self.mesh = mesh
        self._set_values(values)
        self.origin = origin
        self.spacing = spacing
        self.shape = np.array(values.shape)
        self.config = config
        self._tree = cKDTree(samples)
        self._sample_faces = sample_faces
        self._triangles = np.asarray(mesh.triangles)

    @classmethod
    def from_mesh(cls, mesh: trimesh.Trimesh, config: SdfGridConfig = SdfGridConfig(),
                  should_stop: Callable[[], bool] | None = None) -> ObjectSdf:
        """The grid of ``mesh`` (watertight, metres). ``should_stop`` (None: never) is read
        between the build's steps and chunks (``config.near_chunk``, ``inside_chunk``): when
        it returns True the build ends with :class:`planner.errors.PlannerStopped`."""
        if len(mesh.faces) == 0:
            raise MeshError("The object mesh has no faces.")
        if not mesh.is_watertight:
            raise MeshError("The object mesh is not watertight, so inside/outside is undefined; "
                            "repair it first (e.g. trimesh.repair.fill_holes, or a voxel "
                            "remesh) or use the object set's repaired mesh.")
        samples_needed = float(mesh.area) / config.sample_spacing ** 2
        if samples_needed > MAX_SURFACE_SAMPLES:
            raise MeshError(
                f"The object mesh is {float(max(mesh.extents)):.4g} m across with "
                f"{float(mesh.area):.4g} m^2 of surface: ~{samples_needed:.2g} surface samples, "
                f"over the {MAX_SURFACE_SAMPLES:.0e} this grid allows. Are its coordinates in "
                "metres? (A file in millimetres needs --scale 0.001.)")
        lo, hi = mesh.bounds[0] - config.padding, mesh.bounds[1] + config.padding
        spacing = max(config.cell, float(np.max(hi - lo)) / config.max_cells_per_axis)
        shape = np.ceil((hi - lo) / spacing).astype(int) + 1
        samples, faces = _surface_samples(mesh, config.sample_spacing)
        check_stop(should_stop, "SDF grid")
        sdf = cls(mesh, np.zeros(shape), lo, spacing, samples, faces, config)
        axes = [lo[i] + spacing * np.arange(shape[i]) for i in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        sdf._set_values(sdf._grid_values(grid, samples, should_stop).reshape(shape))
        _log.info("SDF grid %s, cell %.2f mm, %d surface samples",
                  "x".join(str(int(n)) for n in shape), spacing * 1e3, len(samples))
        return sdf

    def exact(self, points: np.ndarray) -> ExactQuery:
        """Exact signed distance, closest point and normal (see the module docstring)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        cfg = self.config
        r_nearest, _ = self._tree.query(points, k=1, workers=_workers(len(points)))
        near = r_nearest < cfg.band
        closest = np.empty_like(points)
        dist = np.empty(len(points))
        face = np.empty(len(points), dtype=np.int64)
        for mask, k in ((near, cfg.near_candidates), (~near, cfg.far_candidates)):
            if np.any(mask):
                closest[mask], dist[mask], face[mask] = self._nearest_on(points[mask], k)
        inside = self.mesh.contains(points) if len(points) else np.zeros(0, bool)
        sign = np.where(inside, -1.0, 1.0)
        direction = (points - closest) * sign[:, None]
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        face_normal = self.mesh.face_normals[face]
        normal = np.where(length > 1e-9, direction / np.maximum(length, 1e-300), face_normal)
        return ExactQuery(sign * dist, closest, normal, face)

    def _grid_values(self, grid: np.ndarray, samples: np.ndarray,
                     should_stop: Callable[[], bool] | None = None) -> np.ndarray:
        """Exact at grid points within ``band`` of a surface sample. Farther away, |value| of the
        nearest exact grid point plus the distance to it (Euclidean distance transform): an
        upper bound within about one band width of the truth, which is all interpolation far
        from the surface needs (and far cheaper than nearest-triangle queries there). Both
        point-wise queries run in chunks, ``should_stop`` read before each."""
        shape, cfg = tuple(self.shape), self.config
        cells = np.floor((samples - self.origin) / self.spacing).astype(int)
        occupied = np.zeros(shape, dtype=bool)
        for corner in np.ndindex(2, 2, 2):  # the 8 grid points around each sample's cell
            idx = np.clip(cells + np.array(corner), 0, np.array(shape) - 1)
            occupied[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        reach = int(np.ceil(cfg.band / self.spacing))
        near = ndimage.binary_dilation(occupied, iterations=max(reach - 1, 0)) if reach > 1 \
            else occupied
        values = np.zeros(shape)
        values[near] = _chunked(lambda p: self._nearest_on(p, cfg.near_candidates, -1)[1],
                                grid.reshape(*shape, 3)[near], cfg.near_chunk, should_stop)
        check_stop(should_stop, "SDF grid")
        gap, nearest = ndimage.distance_transform_edt(~near, sampling=self.spacing,
                                                      return_indices=True)
        far = ~near
        values[far] = gap[far] + values[tuple(n[far] for n in nearest)]
        inside = _chunked(self.mesh.contains, grid, cfg.inside_chunk, should_stop).reshape(shape)
        return np.where(inside, -values, values)

    def _nearest_on(self, points: np.ndarray, k: int, workers: int | None = None):
        """Closest points, distances and faces among the triangles of the ``k`` nearest
        samples; ``workers``: the KD-tree's threads (default by the batch's size)."""
        k = min(k, self._tree.n)
        _, idx = self._tree.query(points, k=k,
                                  workers=_workers(len(points)) if workers is None else workers)
        cand = self._sample_faces[np.asarray(idx).reshape(len(points), k)]
        tri = self._triangles[cand.ravel()]
        rep = np.repeat(points, k, axis=0)
        q = closest_points_on_triangles(rep, tri[:, 0], tri[:, 1], tri[:, 2]).reshape(-1, k, 3)
        d = np.linalg.norm(q - points[:, None, :], axis=2)
        best = np.argmin(d, axis=1)
        rows = np.arange(len(points))
        return q[rows, best], d[rows, best], cand[rows, best]

    def distance(self, points):
        """Trilinear signed distance [m] of N x 3 points (numpy or torch; same type out).

        Outside the grid: the value at the nearest grid point plus the distance to the grid box
        (far means far)."""
        return self._sample(points, self._torch_volume(), 1, far_channel=0)[..., 0]

    def gradient(self, points):
        """Trilinear interpolation of the grid's central-difference gradient (about the outward
        normal near the surface); N x 3, numpy or torch like the input."""
        return self._sample(points, self._torch_gradient(), 3)

    def distance_gradient(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``distance`` and ``gradient`` of N x 3 numpy points in one grid query."""
        if self._both is None:
            self._both = torch.cat([self._torch_volume()[0], self._torch_gradient()[0]])[None]
        out = self._sample(points, self._both, 4, far_channel=0)
        return out[:, 0].copy(), out[:, 1:]

    def _set_values(self, values: np.ndarray) -> None:
        self.values = values
        self._volume: torch.Tensor | None = None
        self._gradient: torch.Tensor | None = None
        self._both: torch.Tensor | None = None

    def _torch_volume(self) -> torch.Tensor:
        if self._volume is None:  # grid_sample wants (1, C, z, y, x)
            self._volume = torch.from_numpy(np.ascontiguousarray(
                self.values.transpose(2, 1, 0), dtype=np.float32))[None, None]
        return self._volume

    def _torch_gradient(self) -> torch.Tensor:
        if self._gradient is None:
            grads = np.gradient(self.values, self.spacing)
            self._gradient = torch.from_numpy(np.ascontiguousarray(
                np.stack([g.transpose(2, 1, 0) for g in grads]), dtype=np.float32))[None]
        return self._gradient

    def _sample(self, points, volume: torch.Tensor, channels: int,
                far_channel: int | None = None):
        """Trilinear samples (N x channels); ``far_channel``: the channel holding the distance,
        to which the distance to the grid box is added outside it."""
        as_torch = isinstance(points, torch.Tensor)
        p = points.detach().cpu().numpy() if as_torch else points
        p = np.asarray(p, dtype=np.float32).reshape(-1, 3)
        extent = (self.shape - 1) * self.spacing
        lo = self.origin.astype(np.float32)
        u = (p - lo) * (2.0 / extent).astype(np.float32) - 1.0  # grid_sample coordinates
        grid = torch.from_numpy(u).view(1, -1, 1, 1, 3)
        out = torch.nn.functional.grid_sample(volume, grid, mode="bilinear",
                                              padding_mode="border", align_corners=True)
        out = out.view(channels, -1).T.numpy().astype(np.float64)
        if far_channel is not None and len(p) and (u.min() < -1.0 or u.max() > 1.0):
            # Border-clamped there: add the distance to the grid box (far means far).
            outside = np.flatnonzero(np.any(np.abs(u) > 1.0, axis=1))
            q = p[outside].astype(np.float64)
            box = np.clip(q, self.origin, self.origin + extent)
            out[outside, far_channel] += np.linalg.norm(q - box, axis=1)
        if as_torch:
            return torch.from_numpy(out).to(dtype=points.dtype, device=points.device)
        return out


def _chunked(function, points: np.ndarray, size: int,
             should_stop: Callable[[], bool] | None) -> np.ndarray:
    """``function`` (point-wise) of ``points`` in chunks of ``size``, ``should_stop`` read
    before each (``PlannerStopped``); the chunks' results concatenated."""
    parts, size = [], max(1, int(size))
    for start in range(0, len(points), size):
        check_stop(should_stop, "SDF grid")
        parts.append(np.asarray(function(points[start:start + size])))
    return np.concatenate(parts) if parts else np.asarray(function(points))


def _workers(n: int) -> int:
    """KD-tree query threads: all cores for big batches; one for small ones, where starting
    threads costs more than the query."""
    return -1 if n > 20_000 else 1


def _surface_samples(mesh: trimesh.Trimesh, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples on a barycentric lattice of every triangle, no two neighbours farther apart than
    ``spacing`` [m], with their face ids."""
    tri = np.asarray(mesh.triangles)
    edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    divisions = np.maximum(1, np.ceil(edges / spacing).astype(int))
    points, faces = [], []
    for n in np.unique(divisions):
        ids = np.flatnonzero(divisions == n)
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u, v = i[keep] / n, j[keep] / n
        t = tri[ids]
        lattice = (t[:, None, 0] + (t[:, None, 1] - t[:, None, 0]) * u[None, :, None]
                   + (t[:, None, 2] - t[:, None, 0]) * v[None, :, None])
        points.append(lattice.reshape(-1, 3))
        faces.append(np.repeat(ids, len(u)))
    return np.vstack(points), np.concatenate(faces).astype(np.int64)
