"""The grasp taxonomy of Multi-FinGAN for the Barrett hand, defined once: the 7 Barrett-feasible
classes and their class-average closed postures in the public data.

The public data gives the averages under labels 1-7 without names. This project indexes the
classes 0-6 in the order of ``GRASP_CLASSES`` and assigns the averages by what each posture
does: the three averages with the fingers opposed (spread about 0) and the palm wrapping are the
wraps, the more closed the smaller the diameter they wrap (label 3, proximal joints at 88 deg:
small wrap; label 2, 74 deg: medium; label 1, 63 deg: large); the two at a spread of about 47 deg
(fingers spaced round a ball) are the spheres, the slightly more closed one (label 4) the power
sphere; label 6, spread 89 deg, is the precision grasp; label 7, opposed fingers with the least
distal flexion, the pinch. Postures are in the grasp order ``cell.barrett.GRASP_JOINTS``
([spread, prox1..3, dist1..3]). No pydrake import here.
"""

from __future__ import annotations

import math

__all__ = ["CLASS_AVERAGE_DEG", "CLASS_AVERAGE_RAD", "GRASP_CLASSES", "POWER_CLASSES",
           "PUBLIC_LABEL"]

GRASP_CLASSES = ("small_wrap", "medium_wrap", "large_wrap", "power_sphere", "precision_sphere",
                 "precision_grasp", "pinch")
"""Class index c (0-6) -> name."""

PUBLIC_LABEL = (3, 2, 1, 4, 5, 6, 7)
"""The public data's label (1-7) whose average each class takes (see the module docstring)."""

_PUBLIC_AVERAGE_DEG = {
    1: (1.0, 64.1, 63.3, 61.1, 28.3, 27.8, 26.9),
    2: (0.0, 75.5, 74.2, 72.5, 27.4, 25.6, 26.5),
    3: (0.0, 87.0, 87.3, 90.5, 31.0, 32.1, 32.9),
    4: (48.5, 70.5, 71.7, 62.1, 26.1, 26.9, 23.9),
    5: (45.3, 70.5, 68.3, 58.1, 24.0, 23.6, 21.3),
    6: (89.1, 74.8, 72.2, 59.0, 25.9, 24.6, 22.8),
    7: (0.0, 67.7, 67.3, 66.8, 22.7, 22.6, 22.5),
}

CLASS_AVERAGE_DEG = tuple(_PUBLIC_AVERAGE_DEG[label] for label in PUBLIC_LABEL)
"""Per class (GRASP_CLASSES order), its average closed posture [deg], grasp order."""

CLASS_AVERAGE_RAD = tuple(tuple(math.radians(v) for v in q) for q in CLASS_AVERAGE_DEG)
"""``CLASS_AVERAGE_DEG`` in radians."""

POWER_CLASSES = (0, 1, 2, 3)
"""Classes whose grasps hold the object against the palm (wraps, power sphere)."""
