"""Grasps of one object from rendered views, by a named source, in the object's true frame:
what ``apps/sample_grasps.py`` writes and ``benchmarks/bench_multifingan.py`` times.

Each view is the twin's D435 image of the object at a random resting pose, through the trial's
perception and shape completion (``grasp_data.views.render_view``). ``multifingan`` samples
``grasps`` grasps per view on that view's crop and completed mesh; ``sa`` runs the annealing
baseline (its full schedule unless ``sa_iterations``) on the first view's completed mesh. Every
grasp is then expressed in the object's true frame O (``inv(X_WO) X_WÔ X_ÔH``), so grasps from
different views and sources compare on one mesh."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from grasp_data.errors import GraspDataError
from grasp_data.views import View

__all__ = ["SOURCES", "ViewGrasps", "sample_on_views"]

_log = logging.getLogger(__name__)

SOURCES = ("multifingan", "sa")


@dataclass
class ViewGrasps:
    """Grasps in the true object frame: X_OH (N x 4 x 4), pre-grasp joints (N x 7), the view
    each came from, and wall times [s] per stage (``sample``: the network or the annealer,
    ``refine``: the finger refinement, ``volume``: the SDF volume of the completed meshes)."""

    X_OH: np.ndarray
    q_pregrasp: np.ndarray
    view: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.X_OH)


def _to_true(view: View, X_OhatH: np.ndarray) -> np.ndarray:
    return np.linalg.inv(view.X_WO) @ view.X_WOhat @ X_OhatH


def sample_on_views(source: str, views: list[View], grasps: int, seed: int, model=None,
                    sa_iterations: int | None = None, mu: float | None = None,
                    hand=None) -> ViewGrasps:
    """``grasps`` per view (multifingan, ``model`` a loaded MultiFinGan) or one SA run on the
    first usable view (sa)."""
    usable = [v for v in views if v.ok]
    if not usable:
        raise GraspDataError("no view of the object was segmented and completed; nothing to "
                             "sample on (see the views' status)")
    if source == "multifingan":
        return _multifingan(usable, grasps, seed, model)
    if source == "sa":
        return _sa(usable[0], seed, sa_iterations, mu, hand)
    raise GraspDataError(f"unknown source {source!r}; valid: {', '.join(SOURCES)}")


def _multifingan(views: list[View], grasps: int, seed: int, model) -> ViewGrasps:
    from models.multifingan import SdfVolumes, prepare_image, view_context
    from planner.sdf_grid import ObjectSdf
    rng = np.random.default_rng(seed)
    X, q, which = [], [], []
    timings = {"volume": 0.0, "sample": 0.0, "refine": 0.0, "encode": 0.0}
    for i, view in enumerate(views):
        t = time.perf_counter()
        volume = SdfVolumes.from_sdfs([ObjectSdf.from_mesh(view.completed)])
        timings["volume"] += time.perf_counter() - t
        image = prepare_image(view.crop, view.crop_mask, model.config.network.depth_scale)
        X_WV, centre_C, extent = view_context(view.X_WC, view.X_WOhat, view.completed.extents)
        X_OV = np.linalg.inv(view.X_WOhat) @ X_WV
        out = model.sample(image[None], centre_C[None], extent[None], X_OV[None], volume,
                           grasps, rng)
        timings["sample"] += out.timings["encode"] + out.timings["generate"]
        timings["encode"] += out.timings["encode"]
        timings["refine"] += out.timings["refine"]
        X.append(_to_true(view, out.X_OH))
        q.append(out.q_pregrasp)
        which.append(np.full(len(out), i))
    timings["sample_and_refine"] = timings["sample"] + timings["refine"]
    return ViewGrasps(np.concatenate(X), np.concatenate(q), np.concatenate(which), timings,
                      {"views": len(views), "per_view": grasps, "seed": seed})


def _sa(view: View, seed: int, sa_iterations: int | None, mu: float | None,
        hand) -> ViewGrasps:
    from planner.annealing import AnnealingConfig, plan_grasps_sa
    from planner.evaluate import ObjectInfo
    from planner.hand import PlannerHand
    from planner.sdf_grid import ObjectSdf
    config = AnnealingConfig(seed=seed, evaluate=False)
    if mu is not None:
        config = config.with_friction(mu)
    if sa_iterations is not None:
        config = config.with_iterations(sa_iterations)
    t = time.perf_counter()
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(view.completed))
    t_sdf = time.perf_counter() - t
    t = time.perf_counter()
    result = plan_grasps_sa(hand or PlannerHand(), info, config)
    t_sa = time.perf_counter() - t
    X = _to_true(view, np.asarray(result.X_OH)) if len(result.X_OH) else np.zeros((0, 4, 4))
    return ViewGrasps(X, np.asarray(result.q_pregrasp).reshape(-1, 7),
                      np.zeros(len(X), dtype=int),
                      {"sdf": t_sdf, "sample": t_sa, "sample_and_refine": t_sa},
                      {"iterations": config.steps - config.k0, "seed": seed,
                       "status": result.status})
