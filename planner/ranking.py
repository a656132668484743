"""Order in which grasp candidates are tried, as in the paper's real-robot protocol: the first
physically reachable grasp with the lowest interpenetration and the highest epsilon.

Exact rule: force-closure candidates (epsilon > 0 after close-hand) come first whenever any
exist (``RankingConfig.force_closure_first``; off: the paper's rule alone); within each group
candidates are sorted by interpenetration volume rounded *down* to whole multiples of
``RankingConfig.interpenetration_resolution`` (ascending), then by epsilon (descending), then
by their index (ascending, so ties keep the source's order). The resolution makes
volumes that differ by less than what the metric resolves count as equal, so that epsilon
decides between them; with resolution 0 the order is purely lexicographic. Non-finite values
rank last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import GraspInputError

__all__ = ["RankingConfig", "rank_grasps"]


@dataclass(frozen=True)
class RankingConfig:
    interpenetration_resolution: float = 0.1
    """[cm^3] volumes in the same multiple of this count as equal."""
    min_table_height: float = 0.0
    """[m] least height of the hand above the table plane for a candidate to be tried (used by
    the trial's evaluation stage, which knows the table)."""
    require_force_closure: bool = False
    """Drop candidates whose epsilon is 0 (no force closure after close-hand)."""
    force_closure_first: bool = True
    """Try every force-closure candidate before any other (a grasp without force closure can
    hold only with help from gravity or the table)."""


def rank_grasps(interpenetration_cm3, epsilon, config: RankingConfig = RankingConfig()
                ) -> np.ndarray:
    """Indices of the candidates in trial order (see the module docstring)."""
    vol = np.asarray(interpenetration_cm3, dtype=float).reshape(-1)
    eps = np.asarray(epsilon, dtype=float).reshape(-1)
    if vol.shape != eps.shape:
        raise GraspInputError(f"need one interpenetration and one epsilon per grasp, got "
                              f"{vol.shape} and {eps.shape}")
    if config.interpenetration_resolution < 0:
        raise GraspInputError("interpenetration_resolution must be >= 0 cm^3")
    res = config.interpenetration_resolution
    bucket = np.where(np.isfinite(vol), np.floor(vol / res) if res > 0 else vol, np.inf)
    score = np.where(np.isfinite(eps), eps, -np.inf)
    index = np.arange(len(vol))
    keys = (index, -score, bucket)
    if config.force_closure_first:
        keys += (~(score > 0.0),)
    order = np.lexsort(keys)
    if config.require_force_closure:
        order = order[score[order] > 0.0]
    return order
