"""The ``multifingan`` grasp source: Multi-FinGAN (``models.multifingan``) on the trial's view.

From the perception stage's RGB-D crop and the completed mesh (its SDF, in the estimated object
frame O) it samples ``grasps`` grasps (default 550 = the paper's 5 views x 110, here all from
the one trial view), refined by the finger refinement layer onto the completed mesh; the trial
then evaluates and ranks them exactly as it does SA's. With the table's plane, the initial
approach directions are spread over the directions from which the hand comes from above the
table (``SamplingConfig.approach_cone_deg``). The pre-grasp posture of each grasp is its refined
posture opened by the small gap ``SamplingConfig.pregrasp_gap``, the refinement stopping the
fingers on the table as on the object: the evaluation's close-hand closes from there, and so
does the robot (it approaches in that posture, or a wider one where that approach would
collide, ``PRESHAPE_OPENINGS``, then moves its fingers to it before closing). Its options: the
checkpoint (``--checkpoint``; None: the committed one, loaded and checked before any work) and the
grasps per view (``--grasps``); it needs the camera view (none with oracle perception)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from cell.barrett import PROXIMAL_MAX
from models.multifingan import (
    DEFAULT_CHECKPOINT,
    MultiFinGan,
    MultiFinGanCheckpointError,
    MultiFinGanConfigError,
    SamplingConfig,
    SdfVolumes,
    prepare_image,
    view_context,
)
from planner.evaluate import ObjectInfo
from planner.hand import PlannerHand
from trial.errors import GraspSourceError
from trial.grasp_sources.base import (
    CandidateSet,
    SourceContext,
    SourceOptionError,
    SourceOptions,
    SourceView,
    option,
    register_grasp_source,
)

__all__ = ["DEFAULT_GRASPS", "PRESHAPE_OPENINGS", "MultiFinGanGraspSource", "MultiFinGanOptions"]

LOGGER = logging.getLogger(__name__)

DEFAULT_GRASPS = 550
"""Grasps per trial: the paper's 5 views x 110 (the trial has one view)."""
PRESHAPE_OPENINGS = (0.0, 0.25, 0.5, 1.0, PROXIMAL_MAX)
"""[rad] the approach's pre-shapes tried in turn on top of the pre-grasp posture: first the
pre-grasp itself (the refined posture opened by the gap), wider only where its straight
approach would collide (fingers wrapped round the object cannot come straight at it); at the
grasp pose the fingers then move to the pre-grasp and close from there."""
WARM_UP_GRASPS = 2
"""Grasps of the warm-up run (``MultiFinGanOptions.warm_up``)."""


def _load(path: str | None) -> MultiFinGan:
    """The network of ``path`` (None: the committed checkpoint); GraspSourceError else."""
    try:
        return MultiFinGan.load(path or DEFAULT_CHECKPOINT)
    except MultiFinGanCheckpointError as exc:
        raise SourceOptionError("multifingan", "checkpoint", str(exc)) from exc


@dataclass(frozen=True)
class MultiFinGanOptions(SourceOptions):
    checkpoint: str | None = option(
        "--checkpoint", "Multi-FinGAN checkpoint of the multifingan source",
        "models/checkpoints/multifingan.pt", value_type=str, path=True)
    grasps: int | None = option(
        "--grasps", "grasps the multifingan source samples on a view (a trial has one view)",
        str(DEFAULT_GRASPS), minimum=1)
    approach_cone: float | None = option(
        "--approach-cone", "[deg] the multifingan source's initial approach directions: the cap "
        "within this angle of the table's up direction", f"{SamplingConfig().approach_cone_deg:g}",
        value_type=float, minimum=1e-9)

    def sampling(self) -> SamplingConfig:
        """The sampling settings these options give (``SamplingConfig``'s own otherwise)."""
        if self.approach_cone is None:
            return SamplingConfig()
        try:
            return SamplingConfig(approach_cone_deg=float(self.approach_cone))
        except MultiFinGanConfigError as exc:
            raise SourceOptionError("multifingan", "approach_cone", str(exc)) from exc

    def record(self) -> dict:
        return {**self.logged(), "approach_cone": self.sampling().approach_cone_deg}

    def describe(self) -> dict:
        path = str(self.checkpoint or DEFAULT_CHECKPOINT)
        return {"checkpoint": path, "checkpoint_epochs": _load(path).record.get("epochs_run")}

    def per_view(self, grasps: int) -> MultiFinGanOptions:
        return replace(self, grasps=grasps)

    def warm_up(self) -> MultiFinGanOptions:
        return replace(self, grasps=WARM_UP_GRASPS)

    def check(self) -> None:
        self.sampling()
        _load(self.checkpoint)


class MultiFinGanGraspSource:
    name = "multifingan"

    def __init__(self, model: MultiFinGan, grasps: int = DEFAULT_GRASPS, seed: int = 0,
                 hand: PlannerHand | None = None,
                 sampling: SamplingConfig = SamplingConfig(),
                 should_stop: Callable[[], bool] | None = None) -> None:
        if grasps < 1:
            raise GraspSourceError(f"multifingan: grasps must be >= 1, got {grasps}")
        self.model, self.grasps, self.seed = model, int(grasps), seed
        self.hand = hand or PlannerHand()
        self.sampling = sampling
        self.should_stop = should_stop
        """Read by the sampling (``MultiFinGan.sample``: ``ModelsStopped``)."""

    @classmethod
    def from_options(cls, options: MultiFinGanOptions, context: SourceContext
                     ) -> MultiFinGanGraspSource:
        return cls(_load(options.checkpoint), options.grasps or DEFAULT_GRASPS, context.seed,
                   context.hand, options.sampling(), context.should_stop)

    def generate(self, obj: ObjectInfo, table_plane_O=None,
                 view: SourceView | None = None) -> CandidateSet:
        start = time.perf_counter()
        if view is None:
            return CandidateSet(False, "multifingan: needs the camera view (oracle perception "
                                "has none; use --grasp-source sa)")
        volume = SdfVolumes.from_sdfs([obj.sdf])
        t_volume = time.perf_counter() - start
        image = prepare_image(view.crop_rgbd, view.crop_mask,
                              self.model.config.network.depth_scale)
        X_WV, centre_C, extent = view_context(np.asarray(view.X_WC), np.asarray(view.X_WO),
                                              obj.sdf.mesh.extents)
        X_OV = np.linalg.inv(np.asarray(view.X_WO)) @ X_WV
        up_V = None if table_plane_O is None else \
            X_OV[:3, :3].T @ np.asarray(table_plane_O, dtype=float)[:3]
        rng = np.random.default_rng(self.seed)
        sampled = self.model.sample(image[None], centre_C[None], extent[None], X_OV[None],
                                    volume, self.grasps, rng,
                                    None if up_V is None else up_V[None], self.sampling,
                                    table_plane_O, self.should_stop)
        timings = {"volume": t_volume, **{f"sample_{k}": v for k, v in sampled.timings.items()},
                   "total": time.perf_counter() - start}
        classes = np.bincount(sampled.grasp_class, minlength=7).tolist()
        meta = {"grasps": len(sampled), "seed": self.seed, "classes": classes,
                "class_probability": np.round(sampled.class_probability[0], 4).tolist(),
                "checkpoint_epochs": self.model.record.get("epochs_run"),
                "pregrasp_gap": self.sampling.pregrasp_gap,
                "approach_cone_deg": None if up_V is None else self.sampling.approach_cone_deg}
        LOGGER.info("multifingan: %d grasps in %.3f s (classes %s)", len(sampled),
                    timings["total"], classes)
        return CandidateSet(True, "ok", sampled.X_OH, sampled.q_pregrasp, timings, meta,
                            PRESHAPE_OPENINGS, close_from_pregrasp=True)


register_grasp_source(MultiFinGanGraspSource.name, MultiFinGanOptions,
                      MultiFinGanGraspSource.from_options, needs_view=True)
