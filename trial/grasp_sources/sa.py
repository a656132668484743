"""The ``sa`` grasp source: the GraspIt!-style simulated-annealing baseline
(``planner.annealing``) on the estimated object. Its one option is the number of annealing
iterations (``--sa-iterations``; None: GraspIt!'s full schedule); it does not look at the camera
view, so on rendered views it runs once per object (``grasp_data.sampling``)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from planner.annealing import FULL_ITERATIONS, AnnealingConfig, plan_grasps_sa
from planner.evaluate import ObjectInfo
from planner.hand import PlannerHand
from trial.grasp_sources.base import (
    CandidateSet,
    SourceContext,
    SourceOptions,
    option,
    register_grasp_source,
)

__all__ = ["SaGraspSource", "SaOptions"]

LOGGER = logging.getLogger(__name__)


BLOCKS = 200
"""The schedule runs in this many blocks, ``should_stop`` read after each: GraspIt!'s full
schedule took 25-35 s here, so a stop waits about 0.15 s (with 50 blocks one of them took up
to 1.8 s under load, measured by ``benchmarks/bench_stop_latency.py``). The kept grasps do not
depend on the blocks (the annealing's steps and draws run on across them)."""
WARM_UP_ITERATIONS = 50
"""Iterations of the warm-up run that compiles the annealing kernel (``SaOptions.warm_up``)."""


@dataclass(frozen=True)
class SaOptions(SourceOptions):
    iterations: int | None = option(
        "--sa-iterations", "annealing iterations of the sa source",
        f"GraspIt!'s full schedule, {FULL_ITERATIONS}, its step counter running from 30000 to "
        "70000", minimum=1, logged="sa_iterations")
    """None: GraspIt!'s full schedule (``planner.annealing.FULL_ITERATIONS``)."""

    def record(self) -> dict:
        return {"sa_iterations": FULL_ITERATIONS if self.iterations is None
                else self.iterations}

    def describe(self) -> dict:
        return {**self.record(), "sa_full_schedule": self.iterations is None}

    def warm_up(self) -> SaOptions:
        return SaOptions(WARM_UP_ITERATIONS)


class SaGraspSource:
    """The simulated-annealing baseline on the estimated mesh (``planner.plan_grasps_sa``)."""

    name = "sa"

    def __init__(self, config: AnnealingConfig = AnnealingConfig(),
                 hand: PlannerHand | None = None,
                 should_stop: Callable[[], bool] | None = None):
        self.config = replace(config, evaluate=False)
        self.hand = hand or PlannerHand()
        self.should_stop = should_stop

    @classmethod
    def from_options(cls, options: SaOptions, context: SourceContext) -> SaGraspSource:
        config = AnnealingConfig(seed=context.seed).with_friction(context.mu)
        if options.iterations is not None:
            config = config.with_iterations(options.iterations)
        return cls(config, context.hand, context.should_stop)

    def generate(self, obj: ObjectInfo, table_plane_O=None, view=None) -> CandidateSet:
        """Candidates on ``obj``; ``table_plane_O``: ``(nx, ny, nz, offset)`` of the table in O
        (an obstacle for the annealer's legality test), or None; ``view`` is not used."""
        start = time.perf_counter()
        total = self.config.steps - self.config.k0

        block = max(1, total // BLOCKS)
        logged = [self.config.k0]

        def progress(step: int, best: float) -> None:
            if step - logged[0] >= total // 5 or step == self.config.steps:
                logged[0] = step
                LOGGER.info("sa: %d/%d iterations, best energy %.4g, %.0f s",
                            step - self.config.k0, total, best, time.perf_counter() - start)

        plane = None if table_plane_O is None else tuple(float(v) for v in table_plane_O)
        config = replace(self.config, progress_every=block, table_plane=plane)
        result = plan_grasps_sa(self.hand, obj, config, progress, self.should_stop)
        timings = {"anneal": time.perf_counter() - start}
        meta = {"iterations": self.config.iterations, "k0": self.config.k0,
                "chains": self.config.chains,
                "seed": self.config.seed, "status": result.status}
        if not result.success or len(result.X_OH) == 0:
            return CandidateSet(False, f"sa: {result.status}", timings=timings, metadata=meta)
        return CandidateSet(True, "ok", np.asarray(result.X_OH), np.asarray(result.q_pregrasp),
                            timings, meta)


register_grasp_source(SaGraspSource.name, SaOptions, SaGraspSource.from_options)
