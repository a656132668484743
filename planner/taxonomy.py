"""The taxonomy class of a closed Barrett grasp (``cell.taxonomy``), by a fixed rule.

From the closed posture q (grasp order, [rad]) and whether the palm touches the object:

1. spread s below ``opposed_spread`` (fingers 1 and 2 opposite finger 3): with the palm touching,
   a wrap, chosen by the mean proximal closure m: small wrap above ``small_wrap_closure``,
   large wrap below ``large_wrap_closure``, medium between; without the palm, a pinch;
2. s below ``sphere_spread`` (fingers spaced round the object): power sphere with the palm
   touching, precision sphere without;
3. wider: precision grasp.

Every threshold defaults to the midpoint between the class averages it separates (spreads of the
opposed classes, the spheres and the precision grasp; mean proximal closures of the three
wraps), so each class average maps to its own class (with the palm touching exactly for the
power classes). Power and precision grasps with the same posture differ by the palm contact,
which the posture alone cannot tell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.taxonomy import CLASS_AVERAGE_RAD, GRASP_CLASSES
from planner.errors import GraspInputError

_AVG = np.array(CLASS_AVERAGE_RAD)
_C = {name: i for i, name in enumerate(GRASP_CLASSES)}
_OPPOSED = [_C[n] for n in ("small_wrap", "medium_wrap", "large_wrap", "pinch")]
_SPHERES = [_C["power_sphere"], _C["precision_sphere"]]


def _mid(a: float, b: float) -> float:
    return 0.5 * (float(a) + float(b))


def _closure(c: str) -> float:
    return float(_AVG[_C[c], 1:4].mean())


@dataclass(frozen=True)
class TaxonomyRule:
    """Thresholds of the module docstring [rad]."""

    opposed_spread: float = _mid(_AVG[_OPPOSED, 0].mean(), _AVG[_SPHERES, 0].mean())
    sphere_spread: float = _mid(_AVG[_SPHERES, 0].mean(), _AVG[_C["precision_grasp"], 0])
    small_wrap_closure: float = _mid(_closure("small_wrap"), _closure("medium_wrap"))
    large_wrap_closure: float = _mid(_closure("medium_wrap"), _closure("large_wrap"))

    def __post_init__(self) -> None:
        if not (0.0 < self.opposed_spread < self.sphere_spread
                and self.large_wrap_closure < self.small_wrap_closure):
            raise GraspInputError("TaxonomyRule needs 0 < opposed_spread < sphere_spread and "
                                  "large_wrap_closure < small_wrap_closure.")


def label_grasps(q: np.ndarray, palm_contact: np.ndarray,
                 rule: TaxonomyRule = TaxonomyRule()) -> np.ndarray:
    """Class index (N, into ``GRASP_CLASSES``) of N closed postures q (N x 7 [rad]) with the
    palm touching the object or not (N)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    palm = np.broadcast_to(np.asarray(palm_contact, dtype=bool), (len(q),))
    if q.shape[1] != 7 or not np.all(np.isfinite(q)):
        raise GraspInputError(f"label_grasps needs finite N x 7 postures, got shape {q.shape}.")
    s, m = q[:, 0], q[:, 1:4].mean(axis=1)
    wrap = np.where(m > rule.small_wrap_closure, _C["small_wrap"],
                    np.where(m < rule.large_wrap_closure, _C["large_wrap"], _C["medium_wrap"]))
    opposed = np.where(palm, wrap, _C["pinch"])
    sphere = np.where(palm, _C["power_sphere"], _C["precision_sphere"])
    return np.where(s < rule.opposed_spread, opposed,
                    np.where(s < rule.sphere_spread, sphere, _C["precision_grasp"]))


def class_vector(labels: np.ndarray) -> np.ndarray:
    """The multi-label vector (7 bools) of the classes present among ``labels``."""
    out = np.zeros(len(GRASP_CLASSES), dtype=bool)
    out[np.asarray(labels, dtype=int)] = True
    return out
