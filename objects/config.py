"""Configuration dataclasses of the object sets (every threshold with its unit)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from objects.errors import ObjectSetConfigError

__all__ = [
    "DEFAULT_DENSITY",
    "MESH_EXTENT_RANGE",
    "DEFAULT_OUTPUT_ROOT",
    "SET_NAMES",
    "CollisionConfig",
    "EgadConfig",
    "HandFitConfig",
    "ObjectSetConfig",
]

SET_NAMES: tuple[str, ...] = ("ycb", "egad", "primitives")
"""The object sets, in materialization order."""

DEFAULT_OUTPUT_ROOT = Path("data/objects")

MESH_EXTENT_RANGE: tuple[float, float] = (0.01, 1.0)
"""[m] the largest extent a user's mesh may have, once scaled: below 1 cm the Barrett's
fingers (pads ~ 2.5 cm wide) cannot resolve it, above 1 m it is not an object for a hand on a
tabletop; outside the range the file is almost surely in other units (millimetres: x 1000)."""

DEFAULT_DENSITY = 800.0
"""Default uniform density [kg/m^3] of every object.

Rationale: household objects are a mix of packaged dry goods, whose mass over the volume enclosed
by their surface is roughly 200-600 kg/m^3 (e.g. YCB's cracker box, 0.41 kg in about 2.2 L),
and liquid- or solid-filled ones near 1000 kg/m^3 (e.g. the mustard bottle, 0.60 kg in about
0.61 L). 800 kg/m^3 sits in the middle of that range so that simulated masses are the right order
of magnitude for the arm and hand. It is a simulation parameter, not a measurement.
"""


@dataclass(frozen=True)
class HandFitConfig:
    """Thresholds of the ``fits_hand`` flag, derived from the Barrett BH8-282.

    Rule: an object fits the hand iff at least one of the extents of its minimum-volume oriented
    bounding box lies in ``[min_width, max_span]``. A grasp closes the fingers across one
    direction of the object, so one graspable width suffices (a 26 cm plate fits: it can be
    pinched across its 2.7 cm rim; a 1.7 cm die does not).

    Reasoning from the BH8-282 dimensions: each finger's base is 25 mm from the palm centre, the
    knuckle-to-proximal-joint link is 50 mm, the proximal link 70 mm and the distal link about
    55 mm. Fully extended (flat) the fingertip-to-fingertip aperture is about
    2 x (25 + 50 + 70 + 55) mm = 0.40 m, but the finger pads only face the object once the
    proximal joints are flexed by about 45 degrees, which leaves a practical span of about 0.2 m.
    Below about 2 cm the 20 mm wide fingers and the palm collide with the support surface before
    the pads close on the object. Mass is deliberately not part of the rule: it depends on the
    assumed density; the payload check belongs to the planner.
    """

    min_width: float = 0.02
    """Smallest graspable width [m] (finger width ~20 mm)."""
    max_span: float = 0.20
    """Largest graspable width [m] (practical span with the pads facing the object)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.min_width < self.max_span:
            raise ObjectSetConfigError(
                f"HandFitConfig needs 0 < min_width < max_span, got "
                f"min_width={self.min_width} m, max_span={self.max_span} m"
            )


@dataclass(frozen=True)
class CollisionConfig:
    """Convex decomposition of the collision geometry.

    ``method`` is ``"coacd"`` (approximate convex decomposition) or ``"convex_hull"`` (one
    piece: the stated simplification when speed matters more than concavities, e.g. quick
    runs). With ``"coacd"``, a watertight mesh whose volume is at least
    ``near_convex_volume_ratio`` of its convex hull's gets its convex hull instead (recorded as
    ``convex_hull_near_convex``: balls, fruit, boxes; CoACD would spend 3-50 s to return one
    piece or split a rounded cube into 16), and a CoACD failure falls back to the convex hull
    (recorded as ``convex_hull_fallback``). Measured on a 2-core machine, the CoACD defaults
    take 0.1-30 s (median ~8 s) per 16k-face YCB mesh, longest for cups and Duplo bricks.
    """

    method: str = "coacd"
    near_convex_volume_ratio: float = 0.95
    """Mesh volume / convex hull volume [dimensionless] from which the hull is used (> 1: never)."""
    threshold: float = 0.1
    """CoACD concavity threshold [dimensionless, 0.01-1]; larger is coarser and faster."""
    max_convex_hull: int = 16
    """Upper bound on the number of pieces per object."""
    resolution: int = 1000
    """CoACD surface sampling resolution."""
    mcts_iterations: int = 50
    mcts_nodes: int = 10
    max_hull_vertices: int = 64
    """Each CoACD piece is decimated to at most this many vertices."""
    single_hull_vertices: int = 256
    """An object represented by its convex hull (near convex, or a CoACD fallback) keeps at
    most this many of the hull's vertices (``mesh_tools.decimated_hull``): the scanned fruit and
    balls have hulls of 6 000-16 000 faces, and the twin's compliant contact cost grows with
    them (a YCB apple simulated at 0.2x real time with its full hull, 1.9x with 256 vertices)."""
    single_hull_tolerance: float = 0.0003
    """[m] the hull stops growing once every vertex of the full hull is this close to it."""
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in ("coacd", "convex_hull"):
            raise ObjectSetConfigError(
                f"unknown collision method {self.method!r}; valid: 'coacd', 'convex_hull'"
            )
        if self.near_convex_volume_ratio <= 0.0:
            raise ObjectSetConfigError(
                f"near_convex_volume_ratio must be > 0, got {self.near_convex_volume_ratio}"
            )


@dataclass(frozen=True)
class EgadConfig:
    """EGAD-like procedural objects (see :mod:`objects.egad`)."""

    count: int = 100
    """Number of objects."""
    blob_levels: tuple[int, ...] = (2, 4, 8, 16)
    """Difficulty grid: object ``i`` uses ``blob_levels[i % len(blob_levels)]`` Gaussian blobs."""
    grid_resolution: int = 56
    """Voxels per side of the implicit-field grid."""
    min_extent: float = 0.05
    """Lower bound [m] of the uniformly drawn largest extent."""
    max_extent: float = 0.15
    """Upper bound [m] of the uniformly drawn largest extent."""
    smoothing_iterations: int = 10
    """Taubin smoothing passes after marching cubes."""
    max_attempts: int = 20
    """Redraws (deterministic) before an object is reported as failed."""

    def __post_init__(self) -> None:
        if self.count < 0:
            raise ObjectSetConfigError(f"EgadConfig.count must be >= 0, got {self.count}")
        if not self.blob_levels or min(self.blob_levels) < 1:
            raise ObjectSetConfigError(
                f"EgadConfig.blob_levels must be non-empty positive ints, got {self.blob_levels}"
            )
        if not 0.0 < self.min_extent <= self.max_extent:
            raise ObjectSetConfigError(
                f"EgadConfig needs 0 < min_extent <= max_extent, got "
                f"{self.min_extent} m, {self.max_extent} m"
            )
        if self.grid_resolution < 16:
            raise ObjectSetConfigError(
                f"EgadConfig.grid_resolution must be >= 16, got {self.grid_resolution}"
            )


@dataclass(frozen=True)
class ObjectSetConfig:
    """What :func:`~objects.materialize.materialize_objects` builds, and where."""

    root: Path = DEFAULT_OUTPUT_ROOT
    """Output folder; objects go to ``root/<set>/<name>/``."""
    sets: tuple[str, ...] = SET_NAMES
    seed: int = 0
    """Seed of every random choice (EGAD fields, CoACD)."""
    density: float = DEFAULT_DENSITY
    """Uniform density [kg/m^3]."""
    limit: int | None = None
    """Materialize at most this many objects per set (quick runs); ``None`` for all."""
    names: tuple[str, ...] | None = None
    """Restrict YCB and primitives to these names (tests); ``None`` for all."""
    workers: int = field(default_factory=lambda: max(1, min(2, os.cpu_count() or 1)))
    """Processes used for the per-object work."""
    hand: HandFitConfig = field(default_factory=HandFitConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    egad: EgadConfig = field(default_factory=EgadConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))
        unknown = [s for s in self.sets if s not in SET_NAMES]
        if unknown or not self.sets:
            raise ObjectSetConfigError(
                f"unknown object sets {unknown or list(self.sets)}; valid: {', '.join(SET_NAMES)}"
            )
        if self.density <= 0.0:
            raise ObjectSetConfigError(f"density must be > 0 kg/m^3, got {self.density}")
        if self.limit is not None and self.limit < 0:
            raise ObjectSetConfigError(f"limit must be >= 0 or None, got {self.limit}")
        if self.workers < 1:
            raise ObjectSetConfigError(f"workers must be >= 1, got {self.workers}")
