"""Compiled (numba) trilinear sampling of an object's SDF grid, for the compiled loops of
annealing and close-hand: the same interpolation as ``ObjectSdf.distance`` / ``gradient``
(border clamping; outside the grid the distance to the grid box is added to the distance), in
float64 where ``ObjectSdf`` interpolates in float32, so the two agree to about 1e-7 m.

``grid`` arrays are C x nx x ny x nz: channel 0 the signed distance, 1-3 its gradient
(``sdf_channels``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def sdf_channels(sdf) -> np.ndarray:
    """4 x nx x ny x nz float64: an ``ObjectSdf``'s distances and their central-difference
    gradient (as ``ObjectSdf.gradient`` computes it)."""
    values = np.asarray(sdf.values, dtype=float)
    return np.ascontiguousarray(np.concatenate([values[None],
                                                np.stack(np.gradient(values, sdf.spacing))]))


@njit(cache=True, inline="always")
def _cell(x, n, spacing):
    """Clamped cell index, fraction in it and squared distance beyond the grid on one axis (x in
    cells)."""
    top = n - 1
    beyond = 0.0
    if x < 0.0:
        beyond = (x * spacing) ** 2
        x = 0.0
    elif x > top:
        beyond = ((x - top) * spacing) ** 2
        x = float(top)
    i = min(int(x), top - 1)
    return i, x - i, beyond


@njit(cache=True)
def sample_into(grid, origin, spacing, p, out):
    """Trilinear samples of the channels of ``grid`` (C x nx x ny x nz) at point p into out (C);
    border-clamped, and channel 0 (the distance) plus the distance to the grid box outside it."""
    i, fx, bx = _cell((p[0] - origin[0]) / spacing, grid.shape[1], spacing)
    j, fy, by = _cell((p[1] - origin[1]) / spacing, grid.shape[2], spacing)
    k, fz, bz = _cell((p[2] - origin[2]) / spacing, grid.shape[3], spacing)
    for ch in range(grid.shape[0]):
        out[ch] = _trilinear(grid[ch], i, j, k, fx, fy, fz)
    if bx + by + bz > 0.0:
        out[0] += math.sqrt(bx + by + bz)


@njit(cache=True, inline="always")
def _trilinear(g, i, j, k, fx, fy, fz):
    c00 = g[i, j, k] * (1 - fx) + g[i + 1, j, k] * fx
    c01 = g[i, j, k + 1] * (1 - fx) + g[i + 1, j, k + 1] * fx
    c10 = g[i, j + 1, k] * (1 - fx) + g[i + 1, j + 1, k] * fx
    c11 = g[i, j + 1, k + 1] * (1 - fx) + g[i + 1, j + 1, k + 1] * fx
    return (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz


@njit(cache=True)
def distance_at(dist, origin, spacing, x, y, z):
    """Channel 0 of ``sample_into`` alone (dist: nx x ny x nz), for the legality test."""
    i, fx, bx = _cell((x - origin[0]) / spacing, dist.shape[0], spacing)
    j, fy, by = _cell((y - origin[1]) / spacing, dist.shape[1], spacing)
    k, fz, bz = _cell((z - origin[2]) / spacing, dist.shape[2], spacing)
    d = _trilinear(dist, i, j, k, fx, fy, fz)
    if bx + by + bz > 0.0:
        d += math.sqrt(bx + by + bz)
    return d


@njit(cache=True)
def sample_points(grid, origin, spacing, points):
    """``sample_into`` for N x 3 points: N x C."""
    out = np.empty((len(points), grid.shape[0]))
    for n in range(len(points)):
        sample_into(grid, origin, spacing, points[n], out[n])
    return out
