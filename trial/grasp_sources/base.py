"""The grasp-source seam: what a source is (:class:`GraspSource`), what it returns
(:class:`CandidateSet`) and the registry that maps a name to a factory.

A source turns the estimated object (signed-distance grid and mesh data in its frame O) into
candidate grasps: hand poses X_OH and pre-grasp hand postures (the posture that leaves a small
gap, closed on the object by close-hand). Evaluation and ranking are the same for every source
(``trial.evaluation``). Adding a source is one module that calls :func:`register_grasp_source`
plus its import in ``trial/grasp_sources/__init__.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from cell.barrett import PAD_FRICTION
from planner.evaluate import ObjectInfo
from planner.hand import PlannerHand
from trial.errors import GraspSourceError

__all__ = ["CandidateSet", "GraspSource", "GraspSourceOptions", "SourceView",
           "grasp_source_names", "make_grasp_source", "register_grasp_source"]


@dataclass
class CandidateSet:
    """A source's output: ``success`` and ``status`` (``ok`` or why nothing was found), hand
    poses ``X_OH`` (N, 4, 4) in the object frame, pre-grasp postures ``q_pregrasp`` (N, 7)
    [rad], wall ``timings`` [s], free-form ``metadata`` (seed, schedule) and the
    ``preshape_openings`` [rad] the motion planner tries in turn on top of ``q_pregrasp`` for
    the approach (None: ``MotionPlanConfig.preshape_openings``; a source whose ``q_pregrasp``
    already is the posture to arrive in starts with 0); ``close_from_pregrasp``: at the grasp
    pose the fingers first move to ``q_pregrasp`` (from the approach's wider pre-shape, where
    one was needed), and the close starts there."""

    success: bool
    status: str
    X_OH: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    q_pregrasp: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    timings: dict[str, float] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    preshape_openings: tuple[float, ...] | None = None
    close_from_pregrasp: bool = False


@dataclass(frozen=True)
class SourceView:
    """The camera view the object was estimated from: the perception stage's S x S x 4 RGB-D
    crop (RGB in [0, 1], depth [m]) and S x S mask, the camera pose X_WC and the estimated
    object frame X_WO (4 x 4 each; O is world-aligned at the completed mesh's centroid)."""

    crop_rgbd: np.ndarray
    crop_mask: np.ndarray
    X_WC: np.ndarray
    X_WO: np.ndarray


@runtime_checkable
class GraspSource(Protocol):
    """What the trial needs from a grasp source."""

    name: str
    hand: PlannerHand
    """The hand model the candidates are for (shared with the evaluation)."""

    def generate(self, obj: ObjectInfo, table_plane_O: np.ndarray | None = None,
                 view: SourceView | None = None) -> CandidateSet:
        """Candidates on ``obj``; ``table_plane_O``: ``(nx, ny, nz, offset)`` of the table in
        O (``n . p + offset >= 0`` is above it), or None; ``view``: the camera view (None with
        oracle perception; sources that learn from images need it)."""
        ...


@dataclass(frozen=True)
class GraspSourceOptions:
    """What a factory gets: the trial's seed, the ``sa`` source's iteration count (None: its
    full schedule), a hand model to share between trials (None: the source makes one), the
    hand-object friction ``mu`` [-] the candidates are judged with (the scenario's), and for
    learned sources a checkpoint (None: the committed one) and the number of grasps;
    ``should_stop``, read between the blocks of a long search (the annealing), ends it early
    when it returns True (a Ctrl-C or SIGTERM of the trial: ``trial.stop``)."""

    seed: int = 0
    sa_iterations: int | None = None
    hand: PlannerHand | None = None
    mu: float = PAD_FRICTION
    checkpoint: str | None = None
    grasps: int | None = None
    should_stop: Callable[[], bool] | None = None


GraspSourceFactory = Callable[[GraspSourceOptions], GraspSource]
_REGISTRY: dict[str, GraspSourceFactory] = {}
_ANNOUNCED: dict[str, str] = {}
"""Names users may already try, with the reason they are not available."""


def register_grasp_source(name: str, factory: GraspSourceFactory) -> None:
    """Make ``factory`` the source called ``name`` (a name is registered once)."""
    if name in _REGISTRY and _REGISTRY[name] is not factory:
        raise GraspSourceError(f"grasp source {name!r} is registered twice")
    _REGISTRY[name] = factory


def grasp_source_names() -> tuple[str, ...]:
    """The registered sources, sorted."""
    return tuple(sorted(_REGISTRY))


def make_grasp_source(name: str, seed: int = 0, sa_iterations: int | None = None,
                      hand: PlannerHand | None = None, mu: float = PAD_FRICTION,
                      checkpoint: str | None = None, grasps: int | None = None,
                      should_stop: Callable[[], bool] | None = None) -> GraspSource:
    """The grasp source called ``name`` (one of :func:`grasp_source_names`), seeded, for
    hand-object friction ``mu`` [-] (``GraspSourceOptions``)."""
    valid = ", ".join(grasp_source_names())
    if name not in _REGISTRY:
        if name in _ANNOUNCED:
            raise GraspSourceError(f"grasp source {name!r}: {_ANNOUNCED[name]}; valid: {valid}")
        raise GraspSourceError(f"unknown grasp source {name!r}; valid: {valid}")
    return _REGISTRY[name](GraspSourceOptions(seed, sa_iterations, hand, mu, checkpoint, grasps,
                                              should_stop))
