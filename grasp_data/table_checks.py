"""The table under an object in its upright resting pose, and the checks that keep the data's
hands above it with the postures they really have: where a candidate starts (pre-flexed as far
as its open fingers would reach into the table) and where the robot arrives (the closed posture
opened by the pre-grasp gap), at the grasp pose and where the approach starts."""

from __future__ import annotations

import numpy as np

from cell.barrett import DISTAL_COUPLING, opened_posture
from grasp_data.config import GraspSearchConfig
from planner.hand import PlannerHand

__all__ = ["arrival_clear", "lowest_height", "preflex_to_clear", "table_gap",
           "upright_table_plane"]


def upright_table_plane(mesh_vertices_O: np.ndarray) -> np.ndarray:
    """(nx, ny, nz, offset) of the table under the object's upright resting pose, in O: the
    plane z = lowest vertex (n . p + offset >= 0 above it)."""
    return np.array([0.0, 0.0, 1.0, -float(np.min(np.asarray(mesh_vertices_O)[:, 2]))])


def table_gap(hand: PlannerHand, link_poses: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """B lower bounds [m] of the posed hands' height above ``plane`` (each link's cluster
    centres less their radii: no surface sample is lower)."""
    gap = np.full(link_poses.shape[0], np.inf)
    for clusters, centres in zip(hand.clusters, hand.cluster_centres(link_poses), strict=True):
        gap = np.minimum(gap, (centres @ plane[:3] + plane[3] - clusters.radius).min(axis=1))
    return gap


def lowest_height(hand: PlannerHand, X_OH: np.ndarray, q: np.ndarray,
                  plane: np.ndarray) -> np.ndarray:
    """B [m]: the lowest of the posed hands' surface samples above ``plane``."""
    points = hand.surface_points(hand.link_poses(X_OH, q))
    return (points @ plane[:3] + plane[3]).min(axis=1)


def _clear_at(hand: PlannerHand, plane: np.ndarray, X_OH: np.ndarray, q: np.ndarray,
              backoff: float, clearance: float) -> np.ndarray:
    """B: whether the hands at q stay ``clearance`` above ``plane`` at X_OH and backed off by
    ``backoff`` along -z_H."""
    ok = _clear(hand, plane, X_OH, q, clearance)
    if backoff > 0.0:
        X = X_OH[ok].copy()
        X[:, :3, 3] -= backoff * X[:, :3, 2]
        ok[ok] = _clear(hand, plane, X, q[ok], clearance)
    return ok


def _clear(hand: PlannerHand, plane: np.ndarray, X_OH: np.ndarray, q: np.ndarray,
           clearance: float) -> np.ndarray:
    """B: the lowest surface sample at least ``clearance`` above ``plane``; the clusters'
    lower bound (``table_gap``) settles most hands, the samples only the rest."""
    ok = table_gap(hand, hand.link_poses(X_OH, q), plane) >= clearance
    unsure = np.flatnonzero(~ok)
    if len(unsure):
        ok[unsure] = lowest_height(hand, X_OH[unsure], q[unsure], plane) >= clearance
    return ok


def arrival_clear(hand: PlannerHand, plane: np.ndarray, X_OH: np.ndarray, q_closed: np.ndarray,
                  config: GraspSearchConfig) -> np.ndarray:
    """B: whether the posture the robot arrives in (the closed one opened by
    ``config.pregrasp_gap``) clears the table at the grasp pose and at the approach's start."""
    if len(X_OH) == 0:
        return np.zeros(0, dtype=bool)
    q = np.array([opened_posture(row, config.pregrasp_gap) for row in q_closed])
    return _clear_at(hand, plane, X_OH, q, config.approach_backoff, 0.5 * config.table_clearance)


def _preflexed(q: np.ndarray, level: float) -> np.ndarray:
    """Postures q (B x 7, grasp order) with every proximal joint flexed to at least ``level``
    [rad], the distal joints of the flexed ones following through the coupling."""
    out = np.asarray(q, dtype=float).copy()
    flexed = np.maximum(out[:, 1:4], level)
    out[:, 4:] = np.where(flexed > out[:, 1:4], DISTAL_COUPLING * flexed, out[:, 4:])
    out[:, 1:4] = flexed
    return out


def preflex_to_clear(hand: PlannerHand, plane: np.ndarray, X_OH: np.ndarray, q: np.ndarray,
                     config: GraspSearchConfig) -> tuple[np.ndarray, np.ndarray]:
    """The candidates whose hand clears the table (``GraspSearchConfig``): each with its
    fingers pre-flexed by the least multiple of ``table_preflex_step`` that does (distal joints
    coupled), those that none clears dropped. Returns their poses and postures."""
    levels = np.arange(0.0, config.table_preflex_max + 1e-9, config.table_preflex_step)
    chosen = np.full(len(X_OH), -1)
    out = np.asarray(q, dtype=float).copy()
    todo = np.arange(len(X_OH))
    for k, level in enumerate(levels):
        if len(todo) == 0:
            break
        qq = _preflexed(out[todo], level)
        clear = _clear_at(hand, plane, X_OH[todo], qq, config.approach_backoff,
                          config.table_clearance)
        out[todo[clear]] = qq[clear]
        chosen[todo[clear]] = k
        todo = todo[~clear]
    keep = chosen >= 0
    return X_OH[keep], out[keep]
