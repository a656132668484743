"""The taxonomy rule: class averages map to their own classes, and a table of synthetic
postures maps as the rule says."""

from __future__ import annotations

import numpy as np
import pytest

from cell.taxonomy import CLASS_AVERAGE_RAD, GRASP_CLASSES, POWER_CLASSES
from planner.errors import GraspInputError
from planner.taxonomy import TaxonomyRule, class_vector, label_grasps


def test_class_averages_map_to_their_own_class():
    q = np.array(CLASS_AVERAGE_RAD)
    palm = np.isin(np.arange(len(GRASP_CLASSES)), POWER_CLASSES)
    assert label_grasps(q, palm).tolist() == list(range(len(GRASP_CLASSES)))


@pytest.mark.parametrize(("spread", "closure", "palm", "expected"), [
    (0, 90, True, "small_wrap"),
    (5, 75, True, "medium_wrap"),
    (10, 55, True, "large_wrap"),
    (0, 75, False, "pinch"),
    (20, 90, False, "pinch"),
    (30, 70, True, "power_sphere"),
    (60, 60, False, "precision_sphere"),
    (70, 70, True, "precision_grasp"),
    (180, 40, False, "precision_grasp"),
])
def test_synthetic_postures(spread, closure, palm, expected):
    q = np.radians([spread, closure, closure, closure, 30, 30, 30])
    assert GRASP_CLASSES[label_grasps(q[None], [palm])[0]] == expected


def test_thresholds_are_midpoints_and_validated():
    rule = TaxonomyRule()
    assert np.degrees(rule.opposed_spread) == pytest.approx((0.25 + 46.9) / 2, abs=0.01)
    assert np.degrees(rule.sphere_spread) == pytest.approx((46.9 + 89.1) / 2, abs=0.01)
    assert np.degrees(rule.small_wrap_closure) == pytest.approx((88.27 + 74.07) / 2, abs=0.01)
    with pytest.raises(GraspInputError):
        TaxonomyRule(opposed_spread=1.0, sphere_spread=0.5)
    with pytest.raises(GraspInputError):
        label_grasps(np.zeros((2, 6)), [True, False])


def test_class_vector():
    assert class_vector([0, 0, 6]).tolist() == [True, False, False, False, False, False, True]
    assert not class_vector([]).any()
