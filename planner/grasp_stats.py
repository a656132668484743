"""What a set of grasps looks like, in numbers a person can compare between the training data and
a sampler's output: where the hand comes from (above, the side, below the object), how far the
palm stays from the surface, how often the palm touches, and the share of each taxonomy class.

Approach: the hand's approach axis z_H against the table's up direction u (both in O): from
above when z_H is within ``ABOVE_DEG`` of straight down (z_H . u <= -cos), from below when it is
within that angle of straight up, from the side otherwise. The palm gap is the smallest signed
distance [m] of the palm's surface samples (``cell.barrett.HAND_BASE_LINK``) to the object.
"""

from __future__ import annotations

import math

import numpy as np

from cell.barrett import HAND_BASE_LINK
from cell.taxonomy import GRASP_CLASSES
from planner.errors import GraspInputError

__all__ = ["ABOVE_DEG", "APPROACH_KINDS", "GAP_QUANTILES", "approach_kind", "grasp_shape_stats",
           "palm_gap"]

ABOVE_DEG = 45.0
"""[deg] cone about straight down (up) within which an approach is from above (below)."""
GAP_QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)
APPROACH_KINDS = ("above", "side", "below")


def approach_kind(X_OH: np.ndarray, up_O) -> np.ndarray:
    """Per grasp (N): 0 from above, 1 from the side, 2 from below (``APPROACH_KINDS``)."""
    X = np.asarray(X_OH, dtype=float).reshape(-1, 4, 4)
    u = np.asarray(up_O, dtype=float).reshape(3)
    norm = np.linalg.norm(u)
    if not np.isfinite(norm) or norm < 1e-9:
        raise GraspInputError(f"up direction must be a finite non-zero 3-vector, got {up_O}")
    c = X[:, :3, 2] @ (u / norm)
    limit = math.cos(math.radians(ABOVE_DEG))
    return np.where(c <= -limit, 0, np.where(c >= limit, 2, 1))


def palm_gap(hand, sdf, X_OH: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Per grasp (N) [m]: the smallest signed distance of the palm's surface samples to the
    object (``sdf.distance``), the hand posed at ``q``."""
    X = np.asarray(X_OH, dtype=float).reshape(-1, 4, 4)
    if len(X) == 0:
        return np.zeros(0)
    points = hand.surface_points(hand.link_poses(X, np.asarray(q, dtype=float).reshape(-1, 7)))
    palm = hand.link_columns(hand.link_names.index(HAND_BASE_LINK))
    d = np.asarray(sdf.distance(points[:, palm].reshape(-1, 3))).reshape(len(X), -1)
    return d.min(axis=1)


def grasp_shape_stats(X_OH: np.ndarray, up_O, gap: np.ndarray | None = None,
                      palm_contact: np.ndarray | None = None,
                      grasp_class: np.ndarray | None = None) -> dict:
    """Shares [0, 1] approaching from above / the side / below, the palm gap's quantiles [m]
    (``GAP_QUANTILES``), the palm-contact share and the share of each class (names of
    ``cell.taxonomy.GRASP_CLASSES``); entries whose input is None are None. ``n``: grasps."""
    X = np.asarray(X_OH, dtype=float).reshape(-1, 4, 4)
    n = len(X)
    out: dict = {"n": n}
    kinds = approach_kind(X, up_O) if n else np.zeros(0, dtype=int)
    for k, name in enumerate(APPROACH_KINDS):
        out[f"from_{name}"] = float(np.mean(kinds == k)) if n else None
    if gap is not None and n:
        g = np.asarray(gap, dtype=float).reshape(-1)
        out["palm_gap_m"] = {f"q{int(p * 100)}": float(np.quantile(g, p)) for p in GAP_QUANTILES}
    else:
        out["palm_gap_m"] = None
    out["palm_contact"] = (float(np.mean(np.asarray(palm_contact, dtype=bool)))
                           if palm_contact is not None and n else None)
    if grasp_class is not None and n:
        c = np.asarray(grasp_class, dtype=int).reshape(-1)
        out["classes"] = {name: float(np.mean(c == i)) for i, name in enumerate(GRASP_CLASSES)}
    else:
        out["classes"] = None
    return out
