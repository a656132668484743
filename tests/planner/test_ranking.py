"""The ranking rule of candidates (``planner.ranking``): interpenetration in buckets, then
epsilon, force-closure grasps first; the order in which the motion planner tries them."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import GraspInputError
from planner.ranking import RankingConfig, rank_grasps


def test_ranking_rule():
    vol = [0.0, 0.02, 0.5, 0.0, np.nan]
    eps = [0.01, 0.05, 0.2, 0.01, 0.3]
    # 0.0 and 0.02 cm^3 share the first 0.1 cm^3 bucket: epsilon decides, ties by index.
    assert rank_grasps(vol, eps).tolist() == [1, 0, 3, 2, 4]
    assert rank_grasps(vol, eps, RankingConfig(interpenetration_resolution=0.0)).tolist() == [
        0, 3, 1, 2, 4]
    with pytest.raises(GraspInputError):
        rank_grasps([0.0], [0.1, 0.2])


def test_force_closure_candidates_are_tried_first():
    vol = [0.0, 0.0, 0.3, 0.6]
    eps = [0.0, 0.0, 0.02, 0.01]  # the two lowest volumes have no force closure
    assert rank_grasps(vol, eps).tolist() == [2, 3, 0, 1]
    assert rank_grasps(vol, eps, RankingConfig(force_closure_first=False)).tolist() == [
        0, 1, 2, 3]
    assert rank_grasps(vol, [0.0] * 4).tolist() == [0, 1, 2, 3]  # none: the paper's order
