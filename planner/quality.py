"""Ferrari-Canny epsilon quality in the L1 grasp wrench space.

Point contacts with Coulomb friction, each friction cone linearised by ``n_edges`` edges
``f = n + mu * (cos(a) t1 + sin(a) t2)`` (unit normal force, as GraspIt! does). The wrench of an
edge is ``(f, (r x f) / max_radius)`` with ``r`` from the object's centre of mass to the contact
and ``max_radius`` the object's largest centre-to-vertex distance, so torques are comparable
with forces and the metric is scale-free. The grasp wrench space is the convex hull of all edge
wrenches (exact, 6-D, scipy/qhull); epsilon is the distance from the origin to the nearest hull
facet when the origin lies strictly inside (force closure), else 0.

Two ways to the same number (``QualityConfig.method``):

- ``"hull"``, the reference: qhull over all edge wrenches, epsilon the smallest facet offset.
  Its cost grows with the facet count (about 2 µs per facet; 10 contacts of 8 edges give
  ~10 000 facets).
- ``"inner"`` (default): epsilon is the minimum of the support function h(u) = max_i u . w_i
  over unit directions u. Start from the wrenches extreme along the 12 axis directions, take
  the hull of that subset S and its nearest facet (normal u*, offset d*), and ask every wrench
  whether it lies beyond that facet; add the violators (from the ``batch`` nearest facets) to S
  and repeat. Because conv(S) lies inside the full hull, d* <= epsilon <= h(u*); the loop stops
  when h(u*) <= d* + ``tolerance``, so the result equals the reference to ``tolerance``
  (absolute). A stop with d* <= 0 is a hyperplane through or beyond the origin that supports all
  wrenches: no force closure, exactly. S stays small (median ~20 of ~80 wrenches on real
  grasps), so this is several times faster. Degenerate subsets fall back to the reference.
  The hull volume is not computed on this path (NaN) unless ``volume`` is set.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from cell.barrett import PAD_FRICTION
from planner.errors import GraspInputError

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class QualityConfig:
    """mu: Coulomb friction coefficient [-] (default the cell's ``PAD_FRICTION``; a trial uses
    its scenario's ``contact.mu_grasp``).
    n_edges: edges of each linearised friction cone. rank_tol: singular-value threshold [-]
    (relative to the largest) below which the wrench set does not span 6-D.
    interior_tol: the origin must be this far [-] inside every facet to count as force closure.
    qhull_options: "QJ" joggles the input by ~1e-11 so qhull returns simplicial facets without
    merging, about twice as fast as the default with epsilon unchanged to ~1e-10.
    method: "inner" (default) or "hull" (the reference), see the module docstring; tolerance
    [-]: the inner method's stopping tolerance (absolute, on epsilon); batch: nearest facets
    whose violators are added per round; volume: also compute the hull volume (runs the
    reference hull; otherwise the inner method reports NaN).
    """

    mu: float = PAD_FRICTION
    n_edges: int = 8
    rank_tol: float = 1e-9
    interior_tol: float = 1e-12
    qhull_options: str = "QJ"
    method: str = "inner"
    tolerance: float = 1e-9
    batch: int = 4
    volume: bool = False

    def __post_init__(self) -> None:
        if self.method not in ("inner", "hull"):
            raise GraspInputError(f"method must be 'inner' or 'hull', got {self.method!r}.")
        if not np.isfinite(self.mu) or self.mu < 0:
            raise GraspInputError(f"mu must be a finite value >= 0, got {self.mu}.")
        if self.n_edges < 3:
            raise GraspInputError(f"n_edges must be >= 3 for a friction pyramid, got "
                                  f"{self.n_edges}.")


@dataclass(frozen=True)
class QualityResult:
    """epsilon [-], hull volume [-] of the L1 grasp wrench space, force-closure flag, status:
    ``ok`` (force closure), ``not_force_closure``, ``too_few_contacts`` or ``rank_deficient``
    (the wrenches do not span 6-D, e.g. coplanar frictionless contacts)."""

    epsilon: float
    volume: float
    force_closure: bool
    status: str
    n_contacts: int


def tangent_basis(normals: np.ndarray, reference: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (N x 3 each) orthogonal to each unit normal and to each other.

    The first tangent is ``reference`` (N x 3) projected onto the tangent plane; pass directions
    fixed to the hand (e.g. each contact link's x axis) so the friction pyramids turn with the
    grasp and epsilon is invariant under a rigid motion of object and grasp together. Without a
    reference (or where it is parallel to the normal) the world axis least aligned with the
    normal is used, which is deterministic but tied to the frame of expression.
    """
    fallback = np.zeros_like(normals)
    fallback[np.arange(len(normals)), np.argmin(np.abs(normals), axis=1)] = 1.0
    ref = fallback if reference is None else np.asarray(reference, dtype=float).reshape(-1, 3)
    t1 = ref - np.sum(ref * normals, axis=1, keepdims=True) * normals
    length = np.linalg.norm(t1, axis=1, keepdims=True)
    weak = length[:, 0] < 1e-6
    if np.any(weak):
        t1[weak] = np.cross(normals[weak], fallback[weak])
        length[weak] = np.linalg.norm(t1[weak], axis=1, keepdims=True)
    t1 = t1 / length
    return t1, np.cross(normals, t1)


def contact_wrenches(points: np.ndarray, normals: np.ndarray, center: np.ndarray,
                     max_radius: float, config: QualityConfig = QualityConfig(),
                     tangents: np.ndarray | None = None) -> np.ndarray:
    """Edge wrenches (N * n_edges x 6) of point contacts.

    points: N x 3 contact points [m]; normals: N x 3 unit normals pointing INTO the object (the
    direction the hand pushes); center: the object's centre of mass [m]; max_radius [m];
    tangents: optional N x 3 reference directions orienting the pyramids (see tangent_basis).
    """
    points, normals = _check_contacts(points, normals)
    if not np.isfinite(max_radius) or max_radius <= 0:
        raise GraspInputError(f"max_radius must be a positive length, got {max_radius}.")
    t1, t2 = tangent_basis(normals, tangents)
    angles = 2 * np.pi * np.arange(config.n_edges) / config.n_edges
    forces = (normals[:, None, :] + config.mu * (np.cos(angles)[None, :, None] * t1[:, None, :]
                                                 + np.sin(angles)[None, :, None] * t2[:, None, :]))
    r = (points - np.asarray(center, dtype=float))[:, None, :]
    torques = np.cross(np.broadcast_to(r, forces.shape), forces) / max_radius
    return np.concatenate([forces, torques], axis=2).reshape(-1, 6)


def epsilon_quality(points: np.ndarray, normals: np.ndarray, center: np.ndarray,
                    max_radius: float, config: QualityConfig = QualityConfig(),
                    tangents: np.ndarray | None = None) -> QualityResult:
    """Ferrari-Canny epsilon and hull volume of a contact set; never raises on degenerate sets."""
    points, normals = _check_contacts(points, normals)
    n = len(points)
    if n < 2:
        return QualityResult(0.0, 0.0, False, "too_few_contacts", n)
    wrenches = contact_wrenches(points, normals, center, max_radius, config, tangents)
    return wrench_epsilon(wrenches, n, config)


def rank_deficient(wrenches: np.ndarray, config: QualityConfig = QualityConfig()) -> bool:
    """Whether edge wrenches (M x 6) fail to span 6-D (relative singular-value test)."""
    singular = np.linalg.svd(wrenches, compute_uv=False)
    return bool(len(singular) < 6 or singular[-1] <= config.rank_tol * singular[0])


def wrench_epsilon(wrenches: np.ndarray, n_contacts: int,
                   config: QualityConfig = QualityConfig()) -> QualityResult:
    """``epsilon_quality`` of the edge wrenches (``contact_wrenches``) of ``n_contacts`` >= 2
    contacts, for callers that built them already."""
    if rank_deficient(wrenches, config):
        return QualityResult(0.0, 0.0, False, "rank_deficient", n_contacts)
    if config.method == "hull" or config.volume:
        return _reference(wrenches, n_contacts, config)
    return _inner(wrenches, n_contacts, config)


def _reference(wrenches: np.ndarray, n: int, config: QualityConfig) -> QualityResult:
    try:
        hull = ConvexHull(wrenches, qhull_options=config.qhull_options)
    except QhullError as err:  # numerically flat sets that passed the rank test
        _log.debug("qhull failed on %d contacts: %s", n, err)
        return QualityResult(0.0, 0.0, False, "rank_deficient", n)
    offsets = hull.equations[:, -1]  # facet: normal . x + offset <= 0 inside, |normal| = 1
    distance = float(np.min(-offsets))
    if distance <= config.interior_tol:
        return QualityResult(0.0, float(hull.volume), False, "not_force_closure", n)
    return QualityResult(distance, float(hull.volume), True, "ok", n)


_AXES = np.vstack([np.eye(6), -np.eye(6)])


def _inner(wrenches: np.ndarray, n: int, config: QualityConfig) -> QualityResult:
    subset = list(dict.fromkeys(np.argmax(wrenches @ _AXES.T, axis=0).tolist()))
    while True:
        try:
            hull = ConvexHull(wrenches[subset], qhull_options=config.qhull_options)
        except QhullError:  # the subset is flat though the whole set is not
            return _reference(wrenches, n, config)
        offsets = -hull.equations[:, -1]
        order = np.argsort(offsets)[:config.batch]
        support = wrenches @ hull.equations[order, :6].T
        best = np.argmax(support, axis=0)
        excess = support[best, np.arange(len(order))] - offsets[order]
        if excess[0] <= config.tolerance:
            distance = float(offsets[order[0]])
            break
        new = [int(b) for b, x in zip(best, excess, strict=True)
               if x > config.tolerance and b not in subset]
        if not new:  # only numerical noise can make a member lie beyond its own hull
            return _reference(wrenches, n, config)
        subset += list(dict.fromkeys(new))
    if distance <= config.interior_tol:
        return QualityResult(0.0, float("nan"), False, "not_force_closure", n)
    return QualityResult(distance, float("nan"), True, "ok", n)


def separated_from_origin(wrench_sets: list[np.ndarray], iterations: int = 16,
                          tol: float = 1e-12) -> np.ndarray:
    """Per set of wrenches (each m_i x 6): True where a hyperplane through the origin with every
    wrench on one side was found, i.e. where the origin provably does not lie inside the hull
    (so epsilon is 0: no force closure). An exact screen: a True is certified by checking that
    every wrench w has w . u >= -tol for the unit normal u found; a False decides nothing.

    Batched Gilbert iterations towards the hull's point nearest the origin: x moves to the
    point nearest the origin on the segment from x to the wrench minimising w . x; the set is
    certified as soon as min_w w . x / |x| >= -tol."""
    S = len(wrench_sets)
    out = np.zeros(S, dtype=bool)
    if S == 0:
        return out
    m = max(len(w) for w in wrench_sets)
    W = np.stack([np.concatenate([w, np.repeat(w[:1], m - len(w), axis=0)])
                  for w in wrench_sets])  # S x m x 6, padded with a repeated wrench
    x = W.mean(axis=1)
    live = np.arange(S)
    for _ in range(iterations):
        Wl, xl = W[live], x[live]
        dots = np.einsum("smk,sk->sm", Wl, xl)
        norm = np.linalg.norm(xl, axis=1)
        certified = dots.min(axis=1) >= -tol * np.maximum(norm, 1e-300)
        certified &= norm > 1e-12
        out[live[certified]] = True
        keep = ~certified
        live, Wl, xl, dots = live[keep], Wl[keep], xl[keep], dots[keep]
        if not len(live):
            break
        s = Wl[np.arange(len(live)), np.argmin(dots, axis=1)]
        d = s - xl
        t = np.clip(-np.einsum("sk,sk->s", xl, d) / np.maximum(np.einsum("sk,sk->s", d, d),
                                                              1e-300), 0.0, 1.0)
        x[live] = xl + t[:, None] * d
    return out


def _check_contacts(points: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    points = np.asarray(points, dtype=float).reshape(-1, 3) if np.size(points) else np.zeros(
        (0, 3))
    normals = np.asarray(normals, dtype=float).reshape(-1, 3) if np.size(normals) else np.zeros(
        (0, 3))
    if points.shape != normals.shape:
        raise GraspInputError(f"points {points.shape} and normals {normals.shape} must both be "
                              "N x 3.")
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
        raise GraspInputError("contact points or normals contain NaN or infinity.")
    lengths = np.linalg.norm(normals, axis=1)
    if np.any(np.abs(lengths - 1.0) > 1e-6):
        raise GraspInputError("contact normals must be unit vectors; normalise them first.")
    return points, normals
