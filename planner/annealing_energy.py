"""GraspIt!'s "guided potential quality" energy on virtual contacts, for many states at once.

Per virtual contact (GuidedPotentialQualityEnergy.cpp): d [mm] its distance to the object, n_c
its outward normal, n^ the unit direction from the contact to the object's closest point (here
-sgn(d) grad SDF / |grad SDF| from the SDF grid). The contact energy is
mean_V(|d| + 50 (1 - n_c . n^)). The scaling factor is sf = cos(pi d / 50 mm) + 1 when
n_c . n^ >= 0.7 and d <= 50 mm, else 0 (d < 0, penetration, counts as 0 mm); a contact "counts"
when sf > 0.25 (d < ~38.5 mm). With >= 3 counting contacts the wrenches of every contact, each
computed at the object's closest point (the contact moved by -d along the gradient) with the
object's inward normal there and scaled by its sf, form the grasp wrench space, and GraspIt!
evaluates epsilon in its 3-D *force* subspace only ("to make computations more efficient, we
only use a 3D approximation of the 6D wrench space"): the convex hull of the friction-pyramid
edge forces sf (n + mu (cos a t1 + sin a t2)), epsilon the distance from the origin to its
nearest facet. Scaling the wrench points by sf is exactly GraspIt!'s ``scaleWrenches(factor)``.
Energy: -epsilon if that hull strictly contains the origin (force closure in force space), else
the contact energy (>= 0), so any force-closure state beats any other.

Only states with >= 3 counting contacts reach qhull (3-D, ~0.1 ms); before it a vectorised test
against fixed unit directions u rejects states for which max_i u . f_i <= 0 (the origin is then
provably outside the hull), so most non-force-closure states never reach qhull.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from planner.quality import QualityConfig, tangent_basis
from planner.sdf_grid import ObjectSdf

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EnergyConfig:
    """max_distance [mm] and min_alignment [-] (cosine) gate the scaling factor; count_factor [-]:
    a contact counts when its sf exceeds this; min_count: counting contacts needed for the
    quality energy; normal_weight [mm]: weight of (1 - n_c . n^) in the contact energy;
    quality: friction mu [-] and pyramid edges of the virtual contacts; test_directions: unit
    directions of the vectorised pre-test; interior_tol [-]: the origin must be this far inside."""

    max_distance: float = 50.0
    min_alignment: float = 0.7
    count_factor: float = 0.25
    min_count: int = 3
    normal_weight: float = 50.0
    quality: QualityConfig = QualityConfig()
    test_directions: int = 64
    interior_tol: float = 1e-12


@dataclass(frozen=True)
class EnergyBatch:
    """Per state (N): energy, contact energy [mm], force-space epsilon (0 unless force closure),
    counting contacts, force-closure flag; per state and contact (N x V): distance [mm],
    alignment, scaling factor; qhull_calls: hulls computed."""

    energy: np.ndarray
    contact_energy: np.ndarray
    epsilon: np.ndarray
    count: np.ndarray
    force_closure: np.ndarray
    distance_mm: np.ndarray
    alignment: np.ndarray
    scale: np.ndarray
    qhull_calls: int = 0


def fibonacci_directions(n: int) -> np.ndarray:
    """n roughly evenly spread unit vectors on the sphere (deterministic)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a = np.pi * (1.0 + 5 ** 0.5) * i
    return np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)


def scaling_factor(d_mm: np.ndarray, alignment: np.ndarray, config: EnergyConfig) -> np.ndarray:
    """GraspIt!'s potentialQualityScalingFunction (pi for its literal 3.14)."""
    d = np.maximum(d_mm, 0.0)
    sf = np.cos(np.pi * d / config.max_distance) + 1.0
    return np.where((alignment >= config.min_alignment) & (d <= config.max_distance), sf, 0.0)


def force_epsilon(forces: np.ndarray, interior_tol: float = 1e-12) -> float:
    """Distance from the origin to the nearest facet of the 3-D hull of ``forces`` (M x 3) when
    the origin is strictly inside, else 0."""
    if len(forces) < 4 or np.linalg.matrix_rank(forces, tol=1e-9) < 3:
        return 0.0
    try:
        hull = ConvexHull(forces)
    except QhullError as err:
        _log.debug("qhull failed on %d forces: %s", len(forces), err)
        return 0.0
    distance = float(np.min(-hull.equations[:, -1]))
    return distance if distance > interior_tol else 0.0


class GuidedPotentialEnergy:
    """The energy of the module docstring for one object (SDF grid in O, metres)."""

    def __init__(self, sdf: ObjectSdf, config: EnergyConfig = EnergyConfig()) -> None:
        self.sdf, self.config = sdf, config
        q = config.quality
        angles = 2 * np.pi * np.arange(q.n_edges) / q.n_edges
        self._cos, self._sin = q.mu * np.cos(angles), q.mu * np.sin(angles)
        self._directions = fibonacci_directions(config.test_directions)

    def __call__(self, points: np.ndarray, normals: np.ndarray,
                 link_x: np.ndarray) -> EnergyBatch:
        """Energies of N states from their virtual contacts (points, outward normals and link x
        axes, N x V x 3 each, in O [m])."""
        cfg = self.config
        N, V = points.shape[:2]
        flat = points.reshape(-1, 3)
        d, grad = self.sdf.distance_gradient(flat)
        d, grad = d.reshape(N, V), _unit(grad).reshape(N, V, 3)
        towards = -np.sign(d)[..., None] * grad
        towards[d == 0] = -grad[d == 0]
        alignment = np.sum(normals * towards, axis=2)
        d_mm = d * 1e3
        contact = np.mean(np.abs(d_mm) + cfg.normal_weight * (1.0 - alignment), axis=1)
        sf = scaling_factor(d_mm, alignment, cfg)
        count = np.sum(sf > cfg.count_factor, axis=1)
        eps = np.zeros(N)
        candidates = np.flatnonzero(count >= cfg.min_count)
        calls = 0
        if len(candidates):
            forces = self._forces(points[candidates], d[candidates], grad[candidates],
                                  link_x[candidates], sf[candidates])
            keep = sf[candidates] > 0  # zero-scaled contacts add only the origin
            h = np.einsum("nmk,dk->nmd", forces, self._directions)
            h = np.where(np.repeat(keep, len(self._cos), axis=1)[..., None], h, -np.inf)
            possible = np.all(h.max(axis=1) > cfg.interior_tol, axis=1)
            for j in np.flatnonzero(possible):
                m = np.repeat(keep[j], len(self._cos))
                eps[candidates[j]] = force_epsilon(forces[j][m], cfg.interior_tol)
                calls += 1
        fc = eps > 0
        energy = np.where(fc, -eps, contact)
        return EnergyBatch(energy, contact, eps, count, fc, d_mm, alignment, sf, calls)

    def _forces(self, points: np.ndarray, d: np.ndarray, grad: np.ndarray, link_x: np.ndarray,
                sf: np.ndarray) -> np.ndarray:
        """n x (V * edges) x 3 friction-pyramid edge forces at the projected contacts, scaled."""
        n, V = d.shape
        projected = points - d[..., None] * grad
        inward = -_unit(self.sdf.gradient(projected.reshape(-1, 3)))
        t1, t2 = tangent_basis(inward, link_x.reshape(-1, 3))
        f = (inward[:, None, :] + self._cos[None, :, None] * t1[:, None, :]
             + self._sin[None, :, None] * t2[:, None, :])
        f = f.reshape(n, V, len(self._cos), 3) * sf[..., None, None]
        return f.reshape(n, V * len(self._cos), 3)


def _unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    fallback = np.zeros_like(v)
    fallback[..., 2] = 1.0
    return np.where(length > 1e-12, v / np.maximum(length, 1e-300), fallback)
