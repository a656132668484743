"""Epsilon quality of many contact sets on both cores (a lazily created process pool).

Qhull holds the GIL, so threads do not help; processes forked from this one do. The pool is
created on first use (no import-time side effects) and reused; small batches run serially.
A ``should_stop`` callable is read between chunks of :data:`STOP_CHUNK` sets when serial, and
every :data:`STOP_POLL` seconds while the pool works (its chunks are as small, so a stopped
call leaves the workers at most one chunk to finish).
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, wait

import numpy as np

from planner.errors import check_stop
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
STOP_CHUNK = 32
"""Contact sets per chunk (pool or serial) when ``should_stop`` is given (about 0.1 s)."""
STOP_POLL = 0.05
"""[s] between reads of ``should_stop`` while the pool works."""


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
                 workers: int = 2, min_parallel: int = 64, screen: bool = True,
                 should_stop: Callable[[], bool] | None = None) -> list[QualityResult]:
    """epsilon_quality for each (points, inward normals, tangent refs) set, in order.

    The edge wrenches are built once here. screen: first certify, for all sets at once, those
    whose wrenches lie on one side of a hyperplane through the origin
    (``separated_from_origin``, exact); they are not force closure without a hull. Only the
    rest reach qhull (on ``workers`` processes). ``should_stop`` (None: never; module
    docstring): when it returns True the call ends with ``PlannerStopped`` (the pool's chunks
    not yet started are cancelled)."""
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
    serial = workers == 1 or len(rest) < min_parallel
    if serial and should_stop is None:
        computed = _chunk((rest, config))
    else:
        size = STOP_CHUNK if serial else -(-len(rest) // (2 * workers))
        if should_stop is not None:
            size = min(size, STOP_CHUNK)
        chunks = [(rest[i:i + size], config) for i in range(0, len(rest), size)]
        parts = _serial(chunks, should_stop) if serial else \
            _parallel(_pool(workers), chunks, should_stop)
        computed = [r for part in parts for r in part]
    for i, r in zip(todo, computed, strict=True):
        results[i] = r
    return results


def _serial(chunks: list[tuple], should_stop: Callable[[], bool] | None) -> list[list]:
    parts = []
    for chunk in chunks:
        check_stop(should_stop, "epsilon")
        parts.append(_chunk(chunk))
    return parts


def _parallel(pool: ProcessPoolExecutor, chunks: list[tuple],
              should_stop: Callable[[], bool] | None) -> list[list]:
    """The chunks' results from the pool, in order; ``should_stop`` read every ``STOP_POLL``
    seconds while they run."""
    if should_stop is None:
        return list(pool.map(_chunk, chunks))
    futures = [pool.submit(_chunk, chunk) for chunk in chunks]
    try:
        while wait(futures, timeout=STOP_POLL).not_done:
            check_stop(should_stop, "epsilon")
    except BaseException:
        for future in futures:
            future.cancel()
        raise
    return [future.result() for future in futures]
