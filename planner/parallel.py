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
    rank_deficient,
    separated_from_origin,
    wrench_epsilon,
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
def shutdown_pool() -> None:
    """Stop the pool's processes (at exit, or earlier by a process that must end promptly)."""
    global _POOL
    if _POOL is not None:
        _POOL.shutdown(cancel_futures=True)
        _POOL = None


def _chunk(args: tuple) -> list[QualityResult]:
    wrench_sets, config = args
    return [wrench_epsilon(w, n, config) for w, n in wrench_sets]


def epsilon_many(sets: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]],
                 center: np.ndarray, max_radius: float, config: QualityConfig,
                 workers: int = 2, min_parallel: int = 64, screen: bool = True
                 ) -> list[QualityResult]:
    """epsilon_quality for each (points, inward normals, tangent refs) set, in order.

    The edge wrenches are built once here. screen: first certify, for all sets at once, those
    whose wrenches lie on one side of a hyperplane through the origin
    (``separated_from_origin``, exact); they are not force closure without a hull. Only the
    rest reach qhull (on ``workers`` processes)."""
    results: list[QualityResult | None] = [None] * len(sets)
    todo, wrenches = [], []
    for i, (p, n, t) in enumerate(sets):
        if len(p) < 2:  # nothing to build: the single-set path says why
            results[i] = epsilon_quality(p, n, center, max_radius, config, t)
        else:
            todo.append(i)
            wrenches.append(contact_wrenches(p, n, center, max_radius, config, t))
    if screen and not config.volume and todo:
        certified = separated_from_origin(wrenches, tol=config.interior_tol)
        for i, w, sure in zip(todo, wrenches, certified, strict=True):
            if sure:
                status = "rank_deficient" if rank_deficient(w, config) else "not_force_closure"
                results[i] = QualityResult(0.0, float("nan"), False, status, len(sets[i][0]))
        wrenches = [w for w, sure in zip(wrenches, certified, strict=True) if not sure]
        todo = [i for i, sure in zip(todo, certified, strict=True) if not sure]
    rest = [(w, len(sets[i][0])) for i, w in zip(todo, wrenches, strict=True)]
    workers = max(1, min(workers, os.cpu_count() or 1))
    if workers == 1 or len(rest) < min_parallel:
        computed = _chunk((rest, config))
    else:
        size = -(-len(rest) // (2 * workers))
        chunks = [(rest[i:i + size], config) for i in range(0, len(rest), size)]
        computed = [r for part in _pool(workers).map(_chunk, chunks) for r in part]
    for i, r in zip(todo, computed, strict=True):
        results[i] = r
    return results
