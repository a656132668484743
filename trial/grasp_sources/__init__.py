"""Grasp sources behind one seam (``trial.grasp_sources.base``): a registry keyed by name.

Registered here (one import per source): ``sa``, the simulated-annealing baseline, and
``multifingan``, the learned sampler on the trial's view. A new source
is a module of this package that calls ``register_grasp_source`` and one import line below.
"""

from trial.grasp_sources import multifingan, sa  # noqa: F401  (register "multifingan", "sa")
from trial.grasp_sources.base import (
    CandidateSet,
    GraspSource,
    GraspSourceOptions,
    SourceView,
    grasp_source_names,
    make_grasp_source,
    register_grasp_source,
)
from trial.grasp_sources.sa import SaGraspSource

__all__ = [
    "CandidateSet",
    "GraspSource",
    "GraspSourceOptions",
    "SaGraspSource",
    "SourceView",
    "grasp_source_names",
    "make_grasp_source",
    "register_grasp_source",
]
