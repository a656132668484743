"""Epsilon quality of many contact sets on both cores (a lazily created process pool).

Qhull holds the GIL, so threads do not help; processes forked from this one do. The pool is
created on first use (no import-time side effects) and reused; small batches run serially.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from planner.quality import (
    QualityConfig,
    QualityResult,
    contact_wrenches,
    epsilon_quality,
    separated_from_origin,
)

_POOL: ProcessPoolExecutor | None = None
_POOL_WORKERS = 0


def _pool(workers: int) -> ProcessPoolExecutor:
    global _POOL, _POOL_WORKERS
    if _POOL is None or _POOL_WORKERS != workers:
        if _POOL is not None:
            _POOL.shutdown()
        # fork: workers inherit the loaded modules, so starting costs milliseconds; they only
        # run numpy/scipy code, never torch.
        _POOL = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"))
        _POOL_WORKERS = workers
    return _POOL


@atexit.register
def _shutdown() -> None:
    if _POOL is not None:
        _POOL.shutdown(cancel_futures=True)


def _chunk(args: tuple) -> list[QualityResult]:
    sets, center, max_radius, config = args
    return [epsilon_quality(p, n, center, max_radius, config, t) for p, n, t in sets]


def epsilon_many(sets: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]],
                 center: np.ndarray, max_radius: float, config: QualityConfig,
                 workers: int = 2, min_parallel: int = 64, screen: bool = True
                 ) -> list[QualityResult]:
    """epsilon_quality for each (points, inward normals, tangent refs) set, in order.

    screen: first certify, for all sets at once, those whose wrenches lie on one side of a
    hyperplane through the origin (``separated_from_origin``, exact); they are not force
    closure without a hull. Only the rest reach qhull (on ``workers`` processes)."""
    results: list[QualityResult | None] = [None] * len(sets)
    todo = list(range(len(sets)))
    if screen and not config.volume:
        todo = _screen(sets, center, max_radius, config, results)
    workers = max(1, min(workers, os.cpu_count() or 1))
    rest = [sets[i] for i in todo]
    if workers == 1 or len(rest) < min_parallel:
        computed = _chunk((rest, center, max_radius, config))
    else:
        size = -(-len(rest) // (2 * workers))
        chunks = [(rest[i:i + size], center, max_radius, config)
                  for i in range(0, len(rest), size)]
        computed = [r for part in _pool(workers).map(_chunk, chunks) for r in part]
    for i, r in zip(todo, computed, strict=True):
        results[i] = r
    return results


def _screen(sets, center, max_radius, config: QualityConfig, results: list) -> list[int]:
    """Fill ``results`` for the sets certified as not force closure; the indices left."""
    candidates, wrenches = [], []
    for i, (p, n, t) in enumerate(sets):
        if len(p) >= 2:
            candidates.append(i)
            wrenches.append(contact_wrenches(p, n, center, max_radius, config, t))
    certified = separated_from_origin(wrenches, tol=config.interior_tol)
    for i, w, sure in zip(candidates, wrenches, certified, strict=True):
        if sure:
            singular = np.linalg.svd(w, compute_uv=False)
            flat = singular[-1] <= config.rank_tol * singular[0] or len(singular) < 6
            results[i] = QualityResult(0.0, float("nan"), False,
                                       "rank_deficient" if flat else "not_force_closure",
                                       len(sets[i][0]))
    return [i for i in range(len(sets)) if results[i] is None]
