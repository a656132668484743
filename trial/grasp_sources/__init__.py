"""Grasp sources behind one seam (``trial.grasp_sources.base``): a registry keyed by name.

Every module of this package is imported here, and a source module registers itself: ``sa``,
the simulated-annealing baseline, and ``multifingan``, the learned sampler on the trial's view.
A new source is one more module of this package that calls ``register_grasp_source`` with its
name, its options and its factory (``docs/architecture.md``, Seams); nothing else changes.
``arguments`` gives the apps the registered sources' options.
"""

import importlib
import pkgutil

from trial.grasp_sources.base import (
    CandidateSet,
    GraspSource,
    GraspSourceType,
    SourceContext,
    SourceOptionError,
    SourceOptions,
    SourceSpec,
    SourceView,
    grasp_source_names,
    grasp_source_type,
    make_grasp_source,
    option,
    register_grasp_source,
)

for _module in pkgutil.iter_modules(__path__):  # each source module registers its source
    importlib.import_module(f"{__name__}.{_module.name}")

from trial.grasp_sources.multifingan import MultiFinGanOptions  # noqa: E402
from trial.grasp_sources.sa import SaGraspSource, SaOptions  # noqa: E402

__all__ = [
    "CandidateSet",
    "GraspSource",
    "GraspSourceType",
    "MultiFinGanOptions",
    "SaGraspSource",
    "SaOptions",
    "SourceContext",
    "SourceOptionError",
    "SourceOptions",
    "SourceSpec",
    "SourceView",
    "grasp_source_names",
    "grasp_source_type",
    "make_grasp_source",
    "option",
    "register_grasp_source",
]
