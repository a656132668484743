"""The paper's augmentation about symmetry axes: grasps of an object symmetric under turns about
the vertical axis through its centroid (the only axis that keeps it on the table) are copied at
those turns."""

from __future__ import annotations

import numpy as np

from grasp_data.config import GraspSearchConfig

__all__ = ["rotated_about_vertical", "vertical_symmetry"]


def vertical_symmetry(sdf, mesh, config: GraspSearchConfig, rng: np.random.Generator,
                      samples: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """(axis point (3,), the rotation angles [rad] to copy grasps by) of the object's
    symmetry about the vertical axis through its centroid: a body of revolution gives
    ``symmetry_copies`` evenly spread angles, a k-fold symmetry its 1/k turns (at most
    ``symmetry_copies``), none an empty array. Symmetric: the mean |SDF| of surface samples
    rotated by the angle is at most ``symmetry_tolerance``."""
    import trimesh

    points, _ = trimesh.sample.sample_surface(mesh, samples, seed=int(rng.integers(2**31)))
    centre = np.asarray(mesh.center_mass if mesh.is_watertight else mesh.centroid, dtype=float)

    def fits(angle: float) -> bool:
        c, s = np.cos(angle), np.sin(angle)
        p = points - centre
        rotated = np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1], p[:, 2]],
                           axis=1) + centre
        return float(np.mean(np.abs(sdf.distance(rotated)))) <= config.symmetry_tolerance

    n = config.symmetry_copies
    if n == 0:
        return centre, np.zeros(0)
    if all(fits(a) for a in (0.7, 1.9, 2.6, 4.1)):  # irrational turns: a body of revolution
        return centre, 2.0 * np.pi * (np.arange(n) + 1) / (n + 1)
    for k in (8, 6, 4, 3, 2):
        if fits(2.0 * np.pi / k):
            return centre, (2.0 * np.pi * np.arange(1, k) / k)[:n]
    return centre, np.zeros(0)


def rotated_about_vertical(X_OH: np.ndarray, centre: np.ndarray, angle: float) -> np.ndarray:
    """The poses turned by ``angle`` [rad] about the vertical axis through ``centre``."""
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = centre - T[:3, :3] @ centre
    return T @ X_OH
