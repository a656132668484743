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

from planner.quality import QualityConfig, QualityResult, epsilon_quality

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
                 workers: int = 2, min_parallel: int = 64) -> list[QualityResult]:
    """epsilon_quality for each (points, inward normals, tangent refs) set, in order."""
    workers = max(1, min(workers, os.cpu_count() or 1))
    if workers == 1 or len(sets) < min_parallel:
        return _chunk((sets, center, max_radius, config))
    size = -(-len(sets) // (2 * workers))
    chunks = [(sets[i:i + size], center, max_radius, config) for i in range(0, len(sets), size)]
    return [r for part in _pool(workers).map(_chunk, chunks) for r in part]
