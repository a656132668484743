"""Hand orientations and poses the grasp-analysis tests share.

Hand frame H: +z approach, fingers 1, 2 along -y and finger 3 along +y at spread 0."""

from __future__ import annotations

import numpy as np

SIDE_GRASP = np.column_stack([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # approach along world -x
TOP_DOWN = np.diag([1.0, -1.0, -1.0])  # approach along world -z


def pose(R, p) -> np.ndarray:
    """4 x 4 pose with rotation R and translation p."""
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, p
    return X
