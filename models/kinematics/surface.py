"""Deterministic surface samples of collision shapes with per-point area weights.

Every face is cut into cells no larger than ``spacing`` along each side; one point sits at each
cell's centre and carries the cell's area [m^2], so the weights of a shape sum exactly to its
surface area. Boxes: a grid on each of the 6 faces. Cylinders: a (angle × height) grid on the side
and concentric rings on both caps. Spheres: a Fibonacci lattice of equal-area points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.kinematics.sdf_model import CollisionSpec


@dataclass(frozen=True)
class SurfaceSamples:
    """Points and outward unit normals (N×3, in the link frame) and areas (N,) [m^2]."""

    points: np.ndarray
    normals: np.ndarray
    area: np.ndarray


def _cells(length: float, spacing: float) -> np.ndarray:
    """Cell centres of [-length/2, length/2] cut into ceil(length/spacing) equal cells."""
    n = max(1, math.ceil(length / spacing - 1e-9))
    return ((np.arange(n) + 0.5) / n - 0.5) * length


def _box(size: tuple[float, ...], spacing: float) -> SurfaceSamples:
    pts, nrm, area = [], [], []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        cu, cv = _cells(size[u], spacing), _cells(size[v], spacing)
        gu, gv = (g.ravel() for g in np.meshgrid(cu, cv, indexing="ij"))
        cell_area = size[u] * size[v] / gu.size
        for sign in (1.0, -1.0):
            p = np.zeros((gu.size, 3))
            p[:, u], p[:, v], p[:, axis] = gu, gv, sign * size[axis] / 2
            n = np.zeros_like(p)
            n[:, axis] = sign
            pts.append(p)
            nrm.append(n)
            area.append(np.full(gu.size, cell_area))
    return SurfaceSamples(np.concatenate(pts), np.concatenate(nrm), np.concatenate(area))


def _cap_rings(radius: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) points and areas covering a disc with rings of width <= spacing."""
    n_rings = max(1, math.ceil(radius / spacing - 1e-9))
    xy, area = [], []
    for j in range(n_rings):
        r0, r1 = radius * j / n_rings, radius * (j + 1) / n_rings
        r_mid = 0.5 * (r0 + r1)
        count = max(3, math.ceil(2 * math.pi * r_mid / spacing - 1e-9))
        ang = 2 * math.pi * (np.arange(count) + 0.5) / count
        xy.append(np.stack((r_mid * np.cos(ang), r_mid * np.sin(ang)), -1))
        area.append(np.full(count, math.pi * (r1 * r1 - r0 * r0) / count))
    return np.concatenate(xy), np.concatenate(area)


def _cylinder(radius: float, length: float, spacing: float) -> SurfaceSamples:
    n_ang = max(3, math.ceil(2 * math.pi * radius / spacing - 1e-9))
    ang = 2 * math.pi * (np.arange(n_ang) + 0.5) / n_ang
    ga, gz = (g.ravel() for g in np.meshgrid(ang, _cells(length, spacing), indexing="ij"))
    side_n = np.stack((np.cos(ga), np.sin(ga), np.zeros_like(ga)), -1)
    side_p = side_n * radius + np.stack((0 * ga, 0 * ga, gz), -1)
    pts, nrm = [side_p], [side_n]
    area = [np.full(ga.size, 2 * math.pi * radius * length / ga.size)]
    xy, cap_area = _cap_rings(radius, spacing)
    for sign in (1.0, -1.0):
        z = np.full((xy.shape[0], 1), sign * length / 2)
        pts.append(np.concatenate((xy, z), -1))
        nrm.append(np.tile([0.0, 0.0, sign], (xy.shape[0], 1)))
        area.append(cap_area)
    return SurfaceSamples(np.concatenate(pts), np.concatenate(nrm), np.concatenate(area))


def _sphere(radius: float, spacing: float) -> SurfaceSamples:
    total = 4 * math.pi * radius * radius
    n = max(4, math.ceil(total / (spacing * spacing)))
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    rho = np.sqrt(1.0 - z * z)
    normals = np.stack((rho * np.cos(phi), rho * np.sin(phi), z), -1)
    return SurfaceSamples(normals * radius, normals, np.full(n, total / n))


def sample_collision(spec: CollisionSpec, spacing: float) -> SurfaceSamples:
    """Samples of one collision shape, expressed in its link's frame (via ``spec.X_LG``)."""
    if spec.shape == "box":
        local = _box(spec.params, spacing)
    elif spec.shape == "cylinder":
        local = _cylinder(spec.params[0], spec.params[1], spacing)
    else:
        local = _sphere(spec.params[0], spacing)
    R, t = spec.X_LG[:3, :3], spec.X_LG[:3, 3]
    return SurfaceSamples(local.points @ R.T + t, local.normals @ R.T, local.area)


def analytic_area(spec: CollisionSpec) -> float:
    """Exact surface area [m^2] of a collision shape."""
    if spec.shape == "box":
        x, y, z = spec.params
        return 2.0 * (x * y + y * z + z * x)
    if spec.shape == "cylinder":
        r, length = spec.params
        return 2.0 * math.pi * r * (r + length)
    return 4.0 * math.pi * spec.params[0] ** 2
