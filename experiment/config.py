"""What one benchmark run is: its settings (:class:`BenchmarkConfig`) and its units
(:class:`Unit`: one object at one pose with one grasp source).

A unit's seed is ``seed + pose``: every source of an (object, pose) sees the same rendered views
and the same placement in its physics trial, so the sources are compared pair by pair. A unit's
source runs as the trial's registry makes it (``trial.grasp_sources``) from
:meth:`BenchmarkConfig.spec_of`: the source's options given in ``options`` (else its defaults),
on Table I's views with ``grasps`` per view (``SourceOptions.per_view``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from trial.errors import TrialError
from trial.grasp_sources import SourceSpec

__all__ = ["BenchmarkConfig", "BenchmarkError", "Unit", "list_units", "source_label"]

ABLATION_PREFIX = "multifingan:"
"""A source ``multifingan:<name>`` is Multi-FinGAN with the checkpoint ``<name>`` of
``BenchmarkConfig.ablations`` (Table II, EGAD only) or of ``BenchmarkConfig.variants`` (every
set)."""


class BenchmarkError(TrialError):
    """The benchmark cannot run as asked (bad settings, a log made with other settings)."""


@dataclass(frozen=True)
class BenchmarkConfig:
    sources: tuple[str, ...] = ("multifingan", "sa")
    sets: tuple[str, ...] = ("ycb", "egad")
    split: str | None = "test"
    poses: int = 2
    """Seeded random upright poses per object."""
    views: int = 5
    """Rendered views per unit for the Table I metrics."""
    grasps: int = 110
    """Grasps per view on Table I's views for a source that samples a number of them per view
    (Multi-FinGAN: ``SourceOptions.per_view``; SA runs its schedule once, on the first view).
    The physics trial's one view gets the source's own setting (550 for Multi-FinGAN)."""
    options: tuple[SourceSpec, ...] = ()
    """The sources' options (``trial.grasp_sources.SourceSpec``, one per source name, e.g.
    SA's iterations, Multi-FinGAN's checkpoint); a source not given runs with its defaults."""
    ablations: tuple[tuple[str, str], ...] = ()
    """(name, checkpoint path) of Table II's variants; each is the source
    ``multifingan:<name>``, run on the EGAD set only (as the paper's Table II)."""
    variants: tuple[tuple[str, str], ...] = ()
    """(name, checkpoint path) of Multi-FinGAN variants run on every set beside the full model
    (e.g. the same network untrained: does the training carry the result?); each is the source
    ``multifingan:<name>``."""
    seed: int = 0
    scenario: str = "default"
    objects_root: str = "data/objects"
    objects: int | None = None
    """At most this many objects per set (manifest order); None: all of the split."""
    physics_trial: bool = True
    """Run each unit's trial in the twin (the success rate); False: Table I metrics only."""
    names: tuple[str, ...] = field(default=())
    """Only these objects (of the sets), when given."""

    def key_fields(self) -> dict:
        """The settings that decide a unit's result (not which units run: ``poses``,
        ``objects``, ``names`` and the sources may grow between a run and its ``--resume``),
        as JSON values; of the sources' options those that are set (``SourceSpec.key_fields``)
        over :data:`KEY_SOURCE_FIELDS`."""
        values = asdict(self)
        for name in ("poses", "objects", "names", "sources", "sets", "ablations", "variants",
                     "options"):
            values.pop(name)
        values["objects_root"] = str(Path(self.objects_root).resolve())
        values.update(KEY_SOURCE_FIELDS)
        for spec in self.options:
            values.update(spec.options.key_fields())
        return json.loads(json.dumps(values, sort_keys=True, default=str))

    def key(self) -> str:
        """The hash of ``key_fields``: units of one run share it."""
        text = json.dumps(self.key_fields(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def unknown_names(self) -> dict[str, list[str]]:
        """{name: the closest known names} for each of ``names`` that is no object of
        ``sets`` in ``split``."""
        import difflib

        from trial.setup import object_names

        known = set()
        for object_set in self.sets:
            split = None if object_set == "primitives" else self.split
            known.update(object_names(object_set, split, self.objects_root))
        return {n: difflib.get_close_matches(n, sorted(known), n=3) for n in self.names
                if n not in known}

    def __post_init__(self) -> None:
        names = [name for name, _ in self.ablations + self.variants]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise BenchmarkError(f"checkpoint name {', '.join(twice)} given more than once "
                                 "(--ablation and --variant names are the sources "
                                 "multifingan:NAME and must differ)")
        given = [spec.name for spec in self.options]
        if len(set(given)) < len(given):
            raise BenchmarkError(f"options given twice for a source: {', '.join(given)}")
        own = {f.name for f in fields(self)} - {"options"}
        for spec in self.options:
            clash = sorted(own & set(spec.options.key_fields()))
            if clash:
                raise BenchmarkError(f"source {spec.name}: its option {', '.join(clash)} is "
                                     "the benchmark's own setting here (e.g. grasps per view); "
                                     "leave it unset in the source's options")

    def role_of(self, source: str) -> str:
        """``"variant"`` or ``"ablation"`` for a source ``multifingan:<name>`` (which list
        names it), else ``"source"``."""
        if not source.startswith(ABLATION_PREFIX):
            return "source"
        return ("variant" if source[len(ABLATION_PREFIX):] in dict(self.variants)
                else "ablation")

    def spec_of(self, source: str) -> SourceSpec:
        """The spec a unit's ``source`` runs in its physics trial: the registered source's
        options of ``options`` (else its defaults); ``multifingan:<name>`` is Multi-FinGAN's
        with the checkpoint ``<name>`` of ``ablations`` or ``variants``."""
        name = source_label(source)
        spec = next((s for s in self.options if s.name == name), None) or SourceSpec(name)
        if source.startswith(ABLATION_PREFIX):
            variant = source[len(ABLATION_PREFIX):]
            found = dict(self.ablations + self.variants).get(variant)
            if found is None:
                given = ", ".join(dict(self.ablations + self.variants)) or "none"
                raise BenchmarkError(f"source {source}: no ablation or variant checkpoint "
                                     f"named {variant!r} (given: {given})")
            spec = SourceSpec(name, replace(spec.options, checkpoint=found))
        return spec

    def table_one_spec(self, source: str) -> SourceSpec:
        """The spec a unit's ``source`` samples Table I's views with: :meth:`spec_of` with
        ``grasps`` per view."""
        return self.spec_of(source).per_view(self.grasps)


KEY_SOURCE_FIELDS = {"sa_iterations": None, "checkpoint": None}
"""Every benchmark key holds these, None unless a source's options set them: the keys were made
so when the benchmark's settings held SA's iterations and Multi-FinGAN's checkpoint, and a run
logged then must keep its key (``--resume``)."""


def source_label(source: str) -> str:
    """The registry's source name that a unit's source runs (``multifingan:<x>`` runs
    ``multifingan``)."""
    return "multifingan" if source.startswith(ABLATION_PREFIX) else source


@dataclass(frozen=True)
class Unit:
    object_set: str
    object_name: str
    split: str | None
    pose: int
    source: str

    @property
    def key(self) -> str:
        return f"{self.object_set}/{self.object_name}/pose{self.pose}/{self.source}"

    def seed(self, config: BenchmarkConfig) -> int:
        return config.seed + self.pose


def list_units(config: BenchmarkConfig) -> list[Unit]:
    """Every unit of ``config``: pose 0 of every object first (the sets interleaved), then pose
    1, ..., the sources of an (object, pose) one after the other (the variants after the
    sources, the ablations on EGAD last); so a run stopped early has paired sources over as
    many objects of every set as it could."""
    from trial.setup import object_names

    ablations = [ABLATION_PREFIX + name for name, _ in config.ablations]
    sources = (list(config.sources) + [ABLATION_PREFIX + name for name, _ in config.variants]
               + ablations)
    per_set = []
    for object_set in config.sets:
        split = None if object_set == "primitives" else config.split
        names = object_names(object_set, split, config.objects_root)
        if config.names:
            names = [n for n in names if n in config.names]
        per_set.append([(object_set, name, split) for name in names[:config.objects]])
    objects = [entry for group in itertools.zip_longest(*per_set) for entry in group
               if entry is not None]
    return [Unit(object_set, name, split, pose, source)
            for pose in range(config.poses) for object_set, name, split in objects
            for source in sources
            if not (source in ablations and object_set != "egad")]
