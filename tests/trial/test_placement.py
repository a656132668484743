"""Random object placement: an object drawn next to the calibration board lies beside it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from perception.twin import KEEP_OUT_GAP, resting_pose
from station.scenario import load_scenario
from trial.setup import PlacementConfig, board_footprint


def test_the_board_footprint_is_its_plate_on_the_table():
    (x0, x1, y0, y1), = board_footprint(load_scenario("default"))
    # 7 x 5 squares of 4 cm and a 1 cm margin, the pattern corner at (0.2, 0), y flipped.
    assert (x0, x1, y0, y1) == pytest.approx((0.19, 0.49, -0.21, 0.01))
    assert board_footprint(load_scenario("s", data="s: {board: {add: false}}")) == ()


def test_a_large_object_drawn_over_the_board_is_moved_beside_it():
    config = PlacementConfig()
    keep_out = board_footprint(load_scenario("default"))
    (x0, x1, y0, y1), = keep_out
    lid = np.asarray(trimesh.creation.cylinder(0.15, 0.03, sections=48).vertices)
    small = np.asarray(trimesh.creation.box((0.05, 0.05, 0.1)).vertices)
    moved = 0
    for seed in range(20):
        free = resting_pose(lid, np.random.default_rng(seed), config.x, config.y)
        X = resting_pose(lid, np.random.default_rng(seed), config.x, config.y, keep_out=keep_out)
        p = X.translation()
        turned = (lid @ X.rotation().matrix().T)[:, :2]
        lo, hi = turned.min(axis=0) + p[:2], turned.max(axis=0) + p[:2]
        g = KEEP_OUT_GAP - 1e-9
        assert (lo[0] >= x1 + g or hi[0] <= x0 - g or lo[1] >= y1 + g or hi[1] <= y0 - g), \
            (seed, p)
        moved += not np.allclose(free.translation(), p)
        np.testing.assert_allclose(X.rotation().matrix(), free.rotation().matrix())
        # A small object clear of the board is placed exactly as without the keep-out.
        a = resting_pose(small, np.random.default_rng(seed), config.x, config.y)
        b = resting_pose(small, np.random.default_rng(seed), config.x, config.y,
                         keep_out=keep_out)
        np.testing.assert_array_equal(a.translation(), b.translation())
    assert moved == 20  # a 30 cm lid drawn in the range always reaches over the board
