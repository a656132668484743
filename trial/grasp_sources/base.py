"""The grasp-source seam: what a source is (:class:`GraspSource`), what it returns
(:class:`CandidateSet`), what configures it and the registry that maps a name to it.

A source turns the estimated object (signed-distance grid and mesh data in its frame O) into
candidate grasps: hand poses X_OH and pre-grasp hand postures (the posture that leaves a small
gap, closed on the object by close-hand). Evaluation and ranking are the same for every source
(``trial.evaluation``).

A source is one module of this package that registers, together (:func:`register_grasp_source`):
its name, its own options (a frozen dataclass deriving from :class:`SourceOptions`, each field
an :func:`option` that also says its command-line flag) and its factory, called with those
options and the :class:`SourceContext` every source shares (seed, hand model, friction, the stop
request). A :class:`SourceSpec` (name + options, frozen and hashable) is what the trial, the
series key, the rendered-view sampler and the benchmark carry; :func:`make_grasp_source` turns
one into a source. ``trial.grasp_sources.arguments`` gives the apps every registered source's
options and turns parsed arguments into a spec.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from cell.barrett import PAD_FRICTION
from planner.evaluate import ObjectInfo
from planner.hand import PlannerHand
from trial.errors import GraspSourceError

__all__ = ["CandidateSet", "GraspSource", "GraspSourceType", "SourceContext", "SourceOptionError",
           "SourceOptions", "SourceSpec", "SourceView", "grasp_source_names",
           "grasp_source_type", "make_grasp_source", "option", "register_grasp_source"]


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
class SourceContext:
    """What every source's factory gets besides its own options: the trial's ``seed``, a
    ``hand`` model to share between trials (None: the source makes one), the hand-object
    friction ``mu`` [-] the candidates are judged with (the scenario's), and ``should_stop``,
    read between the blocks of a long search (the annealing) or of a sampling (Multi-FinGAN's
    refinement chunks): it ends the source's work early when it returns True (a Ctrl-C or
    SIGTERM of the trial: ``trial.stop``), with an empty result or a ``ComputationStopped``."""

    seed: int = 0
    hand: PlannerHand | None = None
    mu: float = PAD_FRICTION
    should_stop: Callable[[], bool] | None = None


def option(flag: str, help: str, default_text: str, *, value_type: type = int,
           minimum: float | None = None, logged: str | None = None, path: bool = False,
           default: Any = None):
    """A field of a source's options: its command-line ``flag`` and ``help`` (what the apps
    show, with ``(default: <default_text>)``), the value's type, its ``minimum`` (checked
    before any work), the name the trial log and the series key give it (``logged``; default
    the field's name) and whether it is a file path (``path``: the benchmark stores it
    absolute). ``default`` None means the source's own default."""
    return field(default=default, metadata={"flag": flag, "help": help,
                                            "default_text": default_text, "type": value_type,
                                            "minimum": minimum, "logged": logged,
                                            "path": path})


@dataclass(frozen=True)
class SourceOptions:
    """Base of a source's own options: a frozen dataclass of :func:`option` fields, each None
    for the source's default. The methods are what the trial, the series key and the
    benchmark ask of them; a source overrides the ones its options need."""

    def logged(self) -> dict:
        """Every option under its logged name, as given (None: the default)."""
        return {f.metadata.get("logged") or f.name: getattr(self, f.name)
                for f in dataclasses.fields(self)}

    def key_fields(self) -> dict:
        """The options that are set (not None), by logged name: what a series key holds."""
        return {k: v for k, v in self.logged().items() if v is not None}

    def record(self) -> dict:
        """The source's settings in a trial's record (``extra``); default :meth:`logged`."""
        return self.logged()

    def describe(self) -> dict:
        """The settings a benchmark report shows for these options (defaults resolved);
        default :meth:`record`."""
        return self.record()

    def per_view(self, grasps: int) -> SourceOptions:
        """These options for ``grasps`` grasps per rendered view (Table I); a source that
        does not sample a count of grasps per view keeps its options."""
        return self

    def warm_up(self) -> SourceOptions:
        """The cheapest options that still run every first-call cost of the source (torch,
        numba's compilation), so that the timed runs after it do not pay them."""
        return self

    def check(self) -> None:
        """Raise :class:`SourceOptionError` for an option that cannot work (e.g. a checkpoint
        that does not load), before any work; ranges are checked from :func:`option`."""


class SourceOptionError(GraspSourceError):
    """One option of a source cannot work; ``field`` names it (the apps give its flag)."""

    def __init__(self, source: str, field_name: str, reason: str):
        super().__init__(f"{source}: option {field_name}: {reason}")
        self.source, self.field, self.reason = source, field_name, reason


@dataclass(frozen=True)
class GraspSourceType:
    """A registered source: its ``name``, its ``options`` class, its ``factory`` and whether
    it samples from the camera view (``needs_view``: nothing with oracle perception; one that
    does not runs once per object on rendered views, ``grasp_data.sampling``)."""

    name: str
    options: type[SourceOptions]
    factory: Callable[[SourceOptions, SourceContext], GraspSource]
    needs_view: bool = False


_REGISTRY: dict[str, GraspSourceType] = {}


def register_grasp_source(name: str, options: type[SourceOptions],
                          factory: Callable[[Any, SourceContext], GraspSource], *,
                          needs_view: bool = False) -> GraspSourceType:
    """Make ``factory`` (``factory(options, context) -> GraspSource``) the source called
    ``name``, configured by the frozen dataclass ``options`` (a :class:`SourceOptions`);
    a name is registered once."""
    if not (isinstance(options, type) and issubclass(options, SourceOptions)
            and options is not SourceOptions and "__dataclass_params__" in vars(options)
            and options.__dataclass_params__.frozen):  # a frozen dataclass of its own
        raise GraspSourceError(f"grasp source {name!r}: its options must be a frozen "
                               "dataclass deriving from SourceOptions")
    entry = GraspSourceType(name, options, factory, needs_view)
    if name in _REGISTRY and _REGISTRY[name] != entry:
        raise GraspSourceError(f"grasp source {name!r} is registered twice")
    _REGISTRY[name] = entry
    return entry


def grasp_source_names() -> tuple[str, ...]:
    """The registered sources, sorted."""
    return tuple(sorted(_REGISTRY))


def grasp_source_type(name: str) -> GraspSourceType:
    """The registered source ``name``; GraspSourceError naming the valid ones otherwise."""
    if name not in _REGISTRY:
        raise GraspSourceError(f"unknown grasp source {name!r}; valid: "
                               f"{', '.join(grasp_source_names())}")
    return _REGISTRY[name]


@dataclass(frozen=True)
class SourceSpec:
    """Which source a trial runs and with which of its options: a registered ``name`` and an
    instance of that source's options class (None: its defaults, filled in). Frozen and
    hashable, so it keys caches and series."""

    name: str = "sa"
    options: SourceOptions | None = None

    def __post_init__(self) -> None:
        kind = grasp_source_type(self.name)
        if self.options is None:
            object.__setattr__(self, "options", kind.options())
        elif type(self.options) is not kind.options:
            raise GraspSourceError(f"grasp source {self.name!r} takes {kind.options.__name__}, "
                                   f"not {type(self.options).__name__}")

    @property
    def kind(self) -> GraspSourceType:
        return grasp_source_type(self.name)

    def key_fields(self) -> dict:
        """``{"source": name, **the options that are set}`` (``SourceOptions.key_fields``)."""
        return {"source": self.name, **self.options.key_fields()}

    def per_view(self, grasps: int) -> SourceSpec:
        return SourceSpec(self.name, self.options.per_view(grasps))

    def warm_up(self) -> SourceSpec:
        return SourceSpec(self.name, self.options.warm_up())


def make_grasp_source(spec: SourceSpec | str, context: SourceContext = SourceContext()
                      ) -> GraspSource:
    """The source ``spec`` (a name: its defaults) made by its factory with ``context``."""
    if isinstance(spec, str):
        spec = SourceSpec(spec)
    return spec.kind.factory(spec.options, context)
