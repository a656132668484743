"""Shared fixtures of the grasp-analysis tests: the hand and a 35 mm x 15 cm cylinder's SDF
(a module may define its own ``hand`` or ``cylinder`` instead)."""

from __future__ import annotations

import pytest
import trimesh

from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf


@pytest.fixture(scope="session")
def hand():
    return PlannerHand()


@pytest.fixture(scope="session")
def cylinder():
    return ObjectSdf.from_mesh(trimesh.creation.cylinder(0.035, 0.15, sections=96))
