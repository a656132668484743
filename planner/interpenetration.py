"""Interpenetration volume between posed hand primitives (boxes, cylinders) and an object.

Adaptive cell integration of inside(primitive) x inside(object): cells start at
``coarse_cell`` over each primitive's bounding box and are split in eight while either signed
distance (the primitive's, analytic; the object's, from :class:`planner.sdf_grid.ObjectSdf`) is
smaller than the cell's half-diagonal, down to ``fine_cell``; a decided cell adds its whole volume
or nothing, a finest cell adds its volume times the product of the two partial-volume fractions
clip(1/2 - d / fine_cell, 0, 1). A cell crossed by one surface only (wholly inside the other
body) is exact under that linear fraction for a plane through it, so such cells stop splitting
at ``single_surface_cell``; only cells that both surfaces may cross go down to ``fine_cell``.
The result converges as the cells shrink, unlike counting surface voxels. Volumes in m^3
(reports convert to cm^3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.sdf_grid import ObjectSdf


@dataclass(frozen=True)
class InterpenetrationConfig:
    """coarse_cell, fine_cell: first and last cell edge [m] of the adaptive integration;
    single_surface_cell [m]: last cell edge where only one of the two surfaces crosses."""

    coarse_cell: float = 0.008
    fine_cell: float = 0.001
    single_surface_cell: float = 0.002


@dataclass(frozen=True)
class Primitives:
    """N posed primitives in the object frame: ``kind`` 0 = box (``size`` = half extents),
    1 = cylinder along its local z (``size`` = radius, radius, half length); ``X`` N x 4 x 4
    poses of the primitive centres; ``owner`` N ids (e.g. grasp index) to sum volumes over."""

    kind: np.ndarray
    size: np.ndarray
    X: np.ndarray
    owner: np.ndarray


def primitive_signed_distance(kind: np.ndarray, size: np.ndarray, p_local: np.ndarray
                              ) -> np.ndarray:
    """Analytic signed distance [m] of local points (N x 3) to boxes / cylinders (N each)."""
    out = np.empty(len(p_local))
    box, cyl = kind == 0, kind != 0
    if np.any(box):
        q = np.abs(p_local[box]) - size[box]
        out[box] = (np.sqrt(np.einsum("ni,ni->n", *(2 * (np.maximum(q, 0.0),))))
                    + np.minimum(np.max(q, axis=1), 0.0))
    if np.any(cyl):
        p, sz = p_local[cyl], size[cyl]
        radial = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2) - sz[:, 0]
        axial = np.abs(p[:, 2]) - sz[:, 2]
        out[cyl] = (np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
                    + np.minimum(np.maximum(radial, axial), 0.0))
    return out


def interpenetration_volumes(sdf: ObjectSdf, prims: Primitives, n_owners: int,
                             config: InterpenetrationConfig = InterpenetrationConfig(),
                             surface_clear: np.ndarray | None = None) -> np.ndarray:
    """Intersection volume [m^3] per owner (length ``n_owners``).

    surface_clear: optional N flags for primitives none of whose surface samples is inside the
    object; with their centre outside too, they are skipped as non-intersecting (this misses
    only object features thinner than the sample spacing that poke between samples).
    """
    volumes = np.zeros(n_owners)
    candidates = _possibly_touching(sdf, prims)
    if surface_clear is not None:
        centre_out = sdf.distance(prims.X[:, :3, 3]) > 0
        candidates &= ~(np.asarray(surface_clear, dtype=bool) & centre_out)
    if not np.any(candidates):
        return volumes
    prim_idx, centres, edge = _initial_cells(prims, candidates, config.coarse_cell)
    while len(prim_idx):
        R, t = prims.X[prim_idx, :3, :3], prims.X[prim_idx, :3, 3]
        d_prim = primitive_signed_distance(prims.kind[prim_idx], prims.size[prim_idx], centres)
        world = np.einsum("nij,nj->ni", R, centres) + t
        d_obj = sdf.distance(world)
        half_diag = 0.5 * np.sqrt(3.0) * edge
        if edge <= config.fine_cell * (1 + 1e-9):
            frac = (np.clip(0.5 - d_prim / edge, 0, 1) * np.clip(0.5 - d_obj / edge, 0, 1))
            np.add.at(volumes, prims.owner[prim_idx], frac * edge**3)
            break
        in_prim, in_obj = d_prim < -half_diag, d_obj < -half_diag
        full = in_prim & in_obj
        empty = (d_prim > half_diag) | (d_obj > half_diag)
        np.add.at(volumes, prims.owner[prim_idx[full]], edge**3)
        split = ~(full | empty)
        if edge <= config.single_surface_cell * (1 + 1e-9):
            one = split & (in_prim | in_obj)  # one surface crosses, the other body is all round
            frac = np.where(in_prim[one], np.clip(0.5 - d_obj[one] / edge, 0, 1),
                            np.clip(0.5 - d_prim[one] / edge, 0, 1))
            np.add.at(volumes, prims.owner[prim_idx[one]], frac * edge**3)
            split &= ~one
        prim_idx, centres = _subdivide(prim_idx[split], centres[split], edge)
        edge /= 2
    return volumes


def _possibly_touching(sdf: ObjectSdf, prims: Primitives) -> np.ndarray:
    """Primitives whose bounding sphere reaches into the object."""
    radius = np.linalg.norm(prims.size, axis=1)
    radius = np.where(prims.kind == 0, radius, np.hypot(prims.size[:, 0], prims.size[:, 2]))
    return sdf.distance(prims.X[:, :3, 3]) < radius


def _initial_cells(prims: Primitives, candidates: np.ndarray, edge: float):
    idx_list, centre_list = [], []
    for i in np.flatnonzero(candidates):
        half = prims.size[i]
        counts = np.maximum(1, np.ceil(2 * half / edge).astype(int))
        axes = [(np.arange(n) + 0.5) * edge - n * edge / 2 for n in counts]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        idx_list.append(np.full(len(grid), i))
        centre_list.append(grid)
    return np.concatenate(idx_list), np.vstack(centre_list), edge


_OFFSETS = np.array(list(np.ndindex(2, 2, 2)), dtype=float) - 0.5


def _subdivide(prim_idx: np.ndarray, centres: np.ndarray, edge: float):
    child = (centres[:, None, :] + _OFFSETS[None] * (edge / 2)).reshape(-1, 3)
    return np.repeat(prim_idx, 8), child
