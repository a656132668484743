"""A third grasp source, written as a new module of ``trial/grasp_sources/`` would be: this one
module, nothing else edited. ``fixed`` returns ``--fixed-count`` copies of one candidate, the
palm half a metre under the object's centre (below any table: the trial's evaluation drops
them all, a cheap end for a trial). Importing the module registers it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.hand import PlannerHand
from trial.grasp_sources import CandidateSet, SourceOptions, option, register_grasp_source

PALM_BELOW = 0.5
"""[m] the palm under the object's centre."""


@dataclass(frozen=True)
class FixedOptions(SourceOptions):
    count: int | None = option("--fixed-count", "candidates the fixed source returns", "1",
                               minimum=1, logged="fixed_count")


class FixedSource:
    name = "fixed"

    def __init__(self, options: FixedOptions, context) -> None:
        self.count, self.seed = options.count or 1, context.seed
        self.hand = context.hand or PlannerHand()

    def generate(self, obj, table_plane_O=None, view=None) -> CandidateSet:
        X_OH = np.tile(np.eye(4), (self.count, 1, 1))
        X_OH[:, 2, 3] = -PALM_BELOW
        return CandidateSet(True, "ok", X_OH, np.zeros((self.count, 7)),
                            metadata={"seed": self.seed})


register_grasp_source(FixedSource.name, FixedOptions, FixedSource)
