"""Grasps of one object from rendered views, by a grasp source of the trial's registry
(``trial.grasp_sources``), in the object's true frame: what ``apps/sample_grasps.py`` writes,
``benchmarks/bench_multifingan.py`` times and the benchmark's Table I scores.

Each view is the twin's D435 image of the object at a random resting pose, through the trial's
perception and shape completion (``grasp_data.views.render_view``). On a view the source gets
exactly what it gets in a trial (``trial.run``): the completed mesh's ``ObjectInfo``
(``trial.evaluation.object_info``), the view's table plane in the estimated frame raised by
``TrialConfig.source_table_margin`` (``trial.evaluation.source_table_plane``) and the
``SourceView`` (crop, mask, X_WC, X_WÔ). A source that samples from the view (registered with
``needs_view``: ``multifingan``) runs on every usable view with the options of its
``SourceSpec`` (for Multi-FinGAN its grasps per view), each view with its own seed
(:func:`view_seed`: views do not share their random draws); one that does not (``sa``) runs
once, on the first usable view, with the seed itself. Every grasp is then expressed in the
object's true frame O (``inv(X_WO) X_WÔ X_ÔH``), so grasps from different views and sources
compare on one mesh. The sources are made once per seed by the registry
(``make_grasp_source``: a checkpoint is loaded then) and kept by the :class:`ViewSampler`,
which a process may reuse across objects and units."""

from __future__ import annotations

import logging
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from cell.barrett import PAD_FRICTION
from grasp_data.errors import GraspDataError
from grasp_data.views import View

__all__ = ["ViewGrasps", "ViewSampler", "view_seed"]

_log = logging.getLogger(__name__)

MAX_CACHED_SOURCES = 16
"""Sources (one per seed) a :class:`ViewSampler` keeps; the oldest goes first."""


@dataclass
class ViewGrasps:
    """Grasps in the true object frame: X_OH (N x 4 x 4), pre-grasp joints (N x 7), the view
    each came from (its index in the list given to :meth:`ViewSampler.sample`), wall times [s]
    (``sdf``: the completed meshes' signed-distance grids, ``generate``: the source's calls,
    ``sample_and_refine``: those less the source's own ``volume`` time, i.e. the network and its
    refinement or the annealing; then the source's own timings, summed over views) and
    metadata (``source``, ``seed``, ``views_used``, ``options``: the source's settings as a
    trial records them, ``source_metadata``: the
    source's metadata per view used, ``failed``: the views where it found nothing)."""

    X_OH: np.ndarray
    q_pregrasp: np.ndarray
    view: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.X_OH)


def view_seed(seed: int, index: int) -> int:
    """The seed of view ``index`` of a unit seeded ``seed`` (independent streams per view)."""
    return int(np.random.SeedSequence((int(seed), int(index))).generate_state(1)[0])


def _to_true(view: View, X_OhatH: np.ndarray) -> np.ndarray:
    return np.linalg.inv(view.X_WO) @ view.X_WOhat @ X_OhatH


class ViewSampler:
    """The registered source of ``spec`` (``trial.grasp_sources.SourceSpec``, or a source's
    name: its defaults) on rendered views (module docstring). ``mu`` [-] the hand-object
    friction, ``hand`` shared by the sources (None: one is made), ``clearance`` [m] the hand is
    kept above the table (None: ``TrialConfig.source_table_margin``, as in a trial)."""

    def __init__(self, spec, mu: float = PAD_FRICTION, hand=None,
                 clearance: float | None = None) -> None:
        from planner.hand import PlannerHand
        from trial.grasp_sources import SourceSpec
        from trial.run import TrialConfig

        self.spec = SourceSpec(spec) if isinstance(spec, str) else spec
        self.name, self.mu = self.spec.name, mu
        self.clearance = TrialConfig().source_table_margin if clearance is None else clearance
        self.hand = hand or PlannerHand()
        self._sources: OrderedDict[int, object] = OrderedDict()

    def source(self, seed: int):
        """The source seeded ``seed``, made by the registry once and kept."""
        from trial.grasp_sources import SourceContext, make_grasp_source

        if seed not in self._sources:
            self._sources[seed] = make_grasp_source(
                self.spec, SourceContext(seed, self.hand, self.mu))
            while len(self._sources) > MAX_CACHED_SOURCES:
                self._sources.popitem(last=False)
        self._sources.move_to_end(seed)
        return self._sources[seed]

    def sample(self, views: list[View], seed: int) -> ViewGrasps:
        """The source's grasps on ``views`` (module docstring), in the true object frame."""
        usable = [i for i, v in enumerate(views) if v.ok]
        if not usable:
            raise GraspDataError("no view of the object was segmented and completed; nothing "
                                 "to sample on (see the views' status)")
        first_only = not self.spec.kind.needs_view  # the paper's SA: once per object
        chosen = usable[:1] if first_only else usable
        X, q, which, metas, failed = [], [], [], [], []
        timings: dict[str, float] = {"sdf": 0.0, "generate": 0.0}
        for i in chosen:
            candidates, t = self._generate(views[i], seed if first_only else view_seed(seed, i))
            for key, value in {**t, **candidates.timings}.items():
                timings[key] = timings.get(key, 0.0) + float(value)
            metas.append(candidates.metadata)
            if not candidates.success or len(candidates.X_OH) == 0:
                _log.info("%s on view %d: %s", self.name, i, candidates.status)
                failed.append({"view": i, "status": candidates.status})
                continue
            X.append(_to_true(views[i], np.asarray(candidates.X_OH)))
            q.append(np.asarray(candidates.q_pregrasp).reshape(-1, 7))
            which.append(np.full(len(X[-1]), i))
        timings["sample_and_refine"] = timings["generate"] - timings.get("volume", 0.0)
        meta = {"source": self.name, "seed": seed, "views_used": chosen,
                "options": self.spec.options.record(), "source_metadata": metas,
                "failed": failed}
        if not X:
            return ViewGrasps(np.zeros((0, 4, 4)), np.zeros((0, 7)), np.zeros(0, dtype=int),
                              timings, meta)
        return ViewGrasps(np.concatenate(X), np.concatenate(q), np.concatenate(which),
                          timings, meta)

    def _generate(self, view: View, seed: int):
        """One view: the source's CandidateSet (estimated frame) and the wall times."""
        from trial.evaluation import object_info, source_table_plane
        from trial.grasp_sources import SourceView

        source = self.source(seed)
        t = time.perf_counter()
        info = object_info(view.completed)
        t_sdf = time.perf_counter() - t
        table_O = None if view.table_plane is None else \
            source_table_plane(view.X_WOhat, view.table_plane, self.clearance)
        source_view = SourceView(view.crop, view.crop_mask, view.X_WC, view.X_WOhat)
        t = time.perf_counter()
        candidates = source.generate(info, table_O, view=source_view)
        return candidates, {"sdf": t_sdf, "generate": time.perf_counter() - t}
