"""Materialize the object sets into ``<root>/<set>/<name>/`` and write the manifests."""

from __future__ import annotations

import logging
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from objects.config import ObjectSetConfig
from objects.egad import build_egad_object
from objects.errors import MeshProcessingError, UnknownObjectError
from objects.manifest import (
    MANIFEST_NAME,
    ObjectRecord,
    write_combined_manifest,
    write_manifest,
)
from objects.primitives import PRIMITIVES, build_primitive_object, primitive_spec
from objects.ycb import build_ycb_object, ycb_names

__all__ = ["MaterializeResult", "ProgressCallback", "materialize_objects", "planned_names"]

_log = logging.getLogger(__name__)

ProgressCallback = Callable[[str, int, int], None]
"""Called as ``progress(set_name, done, total)`` after each object."""


@dataclass
class MaterializeResult:
    """Outcome of :func:`materialize_objects`."""

    success: bool
    """True when every planned object was written."""
    status: str
    """``ok`` or a one-line description of what failed."""
    records: list[ObjectRecord] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    """``"<set>/<name>"`` -> error message, for objects that could not be built."""
    manifest_path: Path | None = None
    """The combined manifest ``<root>/manifest.csv``."""
    set_seconds: dict[str, float] = field(default_factory=dict)
    """Wall time [s] per set."""


def _limited(names: list[str], config: ObjectSetConfig) -> list[str]:
    return names if config.limit is None else names[: config.limit]


def planned_names(set_name: str, config: ObjectSetConfig) -> list[str]:
    """Names (YCB, primitives) or indices as strings (EGAD) that ``config`` builds for a set.

    Raises:
        UnknownObjectError: if ``config.names`` names a YCB or primitive object that is unknown.
    """
    if set_name == "egad":
        return _limited([str(i) for i in range(config.egad.count)], config)
    valid = ycb_names() if set_name == "ycb" else [spec.name for spec in PRIMITIVES]
    if config.names is None:
        return _limited(valid, config)
    wanted = [n for n in config.names if n in valid]
    others = {n for names in (ycb_names(), [s.name for s in PRIMITIVES]) for n in names}
    for name in config.names:
        if name not in others:
            raise UnknownObjectError(name, sorted(others))
    return _limited(wanted, config)


def _build_one(set_name: str, key: str, config: ObjectSetConfig) -> ObjectRecord:
    """Worker entry point (top-level so that it pickles)."""
    if set_name == "ycb":
        return build_ycb_object(key, config.root, config.density, config.hand, config.collision)
    if set_name == "egad":
        return build_egad_object(
            config.seed,
            int(key),
            config.root,
            config.density,
            config.hand,
            config.collision,
            config.egad,
        )
    return build_primitive_object(primitive_spec(key), config.root, config.density, config.hand)


def _run_set(
    set_name: str, keys: list[str], config: ObjectSetConfig, progress: ProgressCallback | None
) -> tuple[list[ObjectRecord], dict[str, str]]:
    records: list[ObjectRecord] = []
    failures: dict[str, str] = {}

    def collect(key: str, call: Callable[[], ObjectRecord]) -> None:
        try:
            records.append(call())
        except MeshProcessingError as error:
            _log.error("%s/%s failed: %s", set_name, key, error)
            failures[f"{set_name}/{key}"] = str(error)
        if progress is not None:
            progress(set_name, len(records) + len(failures), len(keys))

    if config.workers == 1 or set_name == "primitives" or len(keys) <= 1:
        for key in keys:
            collect(key, lambda key=key: _build_one(set_name, key, config))
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(config.workers, mp_context=context) as pool:
            futures = {pool.submit(_build_one, set_name, key, config): key for key in keys}
            for future in as_completed(futures):
                collect(futures[future], future.result)
    records.sort(key=lambda record: record.name)
    return records, failures


def materialize_objects(
    config: ObjectSetConfig, progress: ProgressCallback | None = None
) -> MaterializeResult:
    """Build every set of ``config.sets`` into ``config.root`` (deterministic for a seed).

    Each set's manifest ``<root>/<set>/manifest.csv`` lists the objects of this run; the combined
    ``<root>/manifest.csv`` is rebuilt from every per-set manifest present under ``root``.
    Objects that fail are reported in ``failures`` (the run goes on); configuration errors and
    unknown names raise.
    """
    plans = {set_name: planned_names(set_name, config) for set_name in config.sets}
    root = Path(config.root)
    root.mkdir(parents=True, exist_ok=True)
    result = MaterializeResult(success=True, status="ok")
    for set_name, keys in plans.items():
        start = time.perf_counter()
        records, failures = _run_set(set_name, keys, config, progress)
        write_manifest(records, root / set_name / MANIFEST_NAME)
        result.records.extend(records)
        result.failures.update(failures)
        result.set_seconds[set_name] = time.perf_counter() - start
        _log.info(
            "%s: %d objects, %d failed, %.1f s",
            set_name,
            len(records),
            len(failures),
            result.set_seconds[set_name],
        )
    result.manifest_path = write_combined_manifest(root)
    if result.failures:
        result.success = False
        result.status = f"{len(result.failures)} objects failed: " + ", ".join(
            sorted(result.failures)[:5]
        )
    return result
