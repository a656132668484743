"""What a source's Table I grasps look like (``planner.grasp_stats``), per unit and pooled over
units: where the hand comes from (above, the side, below the object, against the true frame's
world up), the palm's gap to the true mesh at the closed posture, how often the palm touches
(a contact on ``cell.barrett.HAND_BASE_LINK`` after close-hand) and the taxonomy class of the
closed grasp (``planner.taxonomy.label_grasps``).

A unit stores raw counts (:func:`shape_counts`: grasps per approach kind, palm contacts, grasps
per class) and every grasp's palm gap [mm], so that :func:`pool_shapes` pools the grasps of
many units exactly (each grasp counts once; the gap quantiles are those of all the gaps)."""

from __future__ import annotations

import numpy as np

from cell.taxonomy import GRASP_CLASSES
from planner.grasp_stats import APPROACH_KINDS, GAP_QUANTILES

__all__ = ["GAP_DECIMALS_MM", "pool_shapes", "shape_counts"]

GAP_DECIMALS_MM = 2
"""Decimals [mm] the stored palm gaps keep (0.01 mm: far below the SDF grid's resolution)."""


def shape_counts(hand, sdf, X_OH: np.ndarray, evaluation, up_O: np.ndarray) -> dict:
    """One unit's raw shape counts (module docstring) of the grasps ``X_OH`` (N x 4 x 4, true
    frame) after close-hand on the true mesh (``evaluation``: its ``q`` and ``contacts``);
    ``sdf`` the true mesh's grid; ``up_O`` the world's up in O. ``stats``: the unit's own
    shares (``planner.grasp_stats.grasp_shape_stats``)."""
    from cell.barrett import HAND_BASE_LINK
    from planner.grasp_stats import approach_kind, grasp_shape_stats, palm_gap
    from planner.taxonomy import label_grasps

    X = np.asarray(X_OH, dtype=float).reshape(-1, 4, 4)
    q = np.asarray(evaluation.q, dtype=float).reshape(-1, 7)
    palm_index = hand.link_names.index(HAND_BASE_LINK)
    palm = np.array([bool(np.any(c.link == palm_index)) for c in evaluation.contacts],
                    dtype=bool)
    gap = palm_gap(hand, sdf, X, q)
    classes = label_grasps(q, palm) if len(X) else np.zeros(0, dtype=int)
    kinds = approach_kind(X, up_O) if len(X) else np.zeros(0, dtype=int)
    return {"n": len(X),
            "approach": np.bincount(kinds, minlength=len(APPROACH_KINDS)).tolist(),
            "palm_contact": int(palm.sum()),
            "classes": np.bincount(classes, minlength=len(GRASP_CLASSES)).tolist(),
            "palm_gap_mm": np.round(gap * 1e3, GAP_DECIMALS_MM).tolist(),
            "stats": grasp_shape_stats(X, up_O, gap, palm, classes)}


def pool_shapes(units: list[dict]) -> dict | None:
    """The grasps of ``units`` (each :func:`shape_counts`' dict) pooled: ``units``, ``n``
    grasps, the shares from above / the side / below, the palm gap's quantiles [mm]
    (``GAP_QUANTILES``), the palm-contact share and each class's share; None without grasps."""
    units = [u for u in units if u and u.get("n")]
    n = sum(int(u["n"]) for u in units)
    if not n:
        return None
    approach = np.sum([u["approach"] for u in units], axis=0)
    classes = np.sum([u["classes"] for u in units], axis=0)
    gaps = np.concatenate([np.asarray(u["palm_gap_mm"], dtype=float) for u in units])
    return {"units": len(units), "n": n,
            **{f"from_{kind}": float(approach[k] / n) for k, kind in enumerate(APPROACH_KINDS)},
            "palm_gap_mm": {f"q{int(p * 100)}": float(np.quantile(gaps, p))
                            for p in GAP_QUANTILES},
            "palm_contact": sum(int(u["palm_contact"]) for u in units) / n,
            "classes": {name: float(classes[i] / n) for i, name in enumerate(GRASP_CLASSES)}}
