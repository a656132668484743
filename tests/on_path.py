"""How far commands are from a motion's path: shared by the tests of a stop along the path
(``tests/motion/test_stopping.py``, ``tests/station/test_streaming.py``)."""

from __future__ import annotations

import numpy as np


def distance_to_polyline(points: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """[rad] the distance of each point (k, 7) to the polyline through Q (n, 7)."""
    a, d = Q[:-1], np.diff(Q, axis=0)
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        u = np.clip(np.sum((p - a) * d, axis=1) / length2, 0.0, 1.0)
        out[i] = np.min(np.linalg.norm(a + u[:, None] * d - p, axis=1))
    return out
