"""Making the training data of one object and of a whole split (``apps/make_grasp_data.py``).

Each object is one task, seeded by (seed, object name) so its data do not depend on which
worker runs it or in which order; a worker process builds the hand model and the shape completer
once. Tasks run on local processes (spawned: the children start clean of the parent's rendering
and threads; each makes ``TASKS_PER_WORKER`` objects before a fresh one takes over, since the
views free their stations, ``station.twin.lifetime``), or as Ray tasks on a cluster
(``ray_address``; every node needs this project installed and the output folder shared). A
finished object is written atomically (``grasp_data.store``), so a killed run is resumed by
skipping the complete objects.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import os
import time
import zlib
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cell.taxonomy import GRASP_CLASSES
from grasp_data.config import GraspSearchConfig, RenderedViewConfig
from grasp_data.errors import GraspDataError
from grasp_data.grasps import SOURCES, find_object_grasps
from grasp_data.store import write_object
from grasp_data.views import render_view
from planner.taxonomy import class_vector

_log = logging.getLogger(__name__)

TASKS_PER_WORKER = 16
"""Objects a worker process makes before it is replaced. One per process cost about 5 s of
start-up per object (imports, the hand model, the completer; measured), needed while each view's
station stayed in memory (about 30 MB); with the stations freed, memory stayed flat over four
objects in one process (855-892 MB, measured), and the recycling bounds what else may build up.
"""


@dataclass(frozen=True)
class ObjectTask:
    """One object to make: its set, name and split, where to write, the settings, the seed and
    the object-set root."""

    set: str
    name: str
    split: str
    out: str
    views: RenderedViewConfig = field(default_factory=RenderedViewConfig)
    search: GraspSearchConfig = field(default_factory=GraspSearchConfig)
    seed: int = 0
    objects_root: str = "data/objects"
    completion: str | None = None


def task_rng(seed: int, name: str) -> np.random.Generator:
    """The generator of one object's task: the same for a seed and name wherever it runs."""
    return np.random.default_rng([int(seed), zlib.crc32(name.encode())])


class _Tools:
    """Per process: the planner's hand model and the shape completer (built on first use)."""

    hand = None
    completers: dict = {}

    @classmethod
    def get(cls, completion: str | None):
        from models.shape_completion.baselines import make_completer
        from planner.hand import PlannerHand

        if cls.hand is None:
            cls.hand = PlannerHand()
        if completion not in cls.completers:
            cls.completers[completion] = (make_completer() if completion is None
                                          else make_completer(completion))
        return cls.hand, cls.completers[completion]


def make_object(task: ObjectTask) -> dict:
    """Views and grasps of one object, written to its folder; returns its summary."""
    from planner.evaluate import ObjectInfo
    from planner.sdf_grid import ObjectSdf
    from station.scenario import ObjectConfig, Scenario
    from trial.perception_stage import true_object_mesh
    from trial.setup import ObjectChoice

    start = time.perf_counter()
    hand, completer = _Tools.get(task.completion)
    rng = task_rng(task.seed, task.name)
    base = Scenario()
    base = dataclasses.replace(base, object=ObjectConfig(set=task.set, name=task.name,
                                                         root=task.objects_root))
    mesh = true_object_mesh(base.object)
    choice = ObjectChoice(task.set, task.name, task.split)
    t = time.perf_counter()
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh))
    grasps = find_object_grasps(hand, info, mesh, task.search, rng)
    grasp_time = time.perf_counter() - t
    # Views only of objects with grasps: the training set leaves the others out (rendering
    # took 30-70 s of each object, measured), on an rng of their own.
    t = time.perf_counter()
    view_rng = task_rng(task.seed, f"{task.name}/views")
    views = [render_view(base, choice, completer, view_rng, task.views)
             for _ in range(task.views.count if len(grasps) else 0)]
    view_time = time.perf_counter() - t
    per_class = np.bincount(grasps.grasp_class, minlength=len(GRASP_CLASSES))
    summary = {
        "name": task.name, "set": task.set, "split": task.split, "seed": task.seed,
        "views": len(views), "views_ok": int(sum(v.ok for v in views)),
        "view_status": sorted({v.status for v in views}),
        "grasps": len(grasps), "grasps_target": task.search.target,
        "grasps_per_class": {c: int(n) for c, n in zip(GRASP_CLASSES, per_class, strict=True)},
        "class_vector": class_vector(grasps.grasp_class).astype(int).tolist(),
        "candidates": grasps.candidates, "kept_by_source": grasps.kept_by_source,
        "epsilon_median": float(np.median(grasps.epsilon)) if len(grasps) else None,
        **shape_summary(hand, info, grasps),
        "timings_s": {"views": view_time, "grasps": grasp_time, **grasps.timings,
                      "total": time.perf_counter() - start},
        "mu": task.search.mu,
    }
    write_object(Path(task.out), task.split, task.name, views, grasps, mesh, hand.link_names,
                 task.search.mu, summary)
    _log.info("%s: %d/%d views, %d grasps in %.0f s", task.name, summary["views_ok"],
              len(views), len(grasps), summary["timings_s"]["total"])
    return summary


def shape_summary(hand, info, grasps) -> dict:
    """What an object's kept grasps look like (``planner.grasp_stats``), in counts and values
    the card pools over objects: approaches from above / the side / below the upright table
    (up = +z of O), the palm's gaps to the surface [mm] at the closed postures, palm contacts."""
    from planner.grasp_stats import APPROACH_KINDS, approach_kind, palm_gap

    kinds = approach_kind(grasps.X_OH, [0.0, 0.0, 1.0]) if len(grasps) else np.zeros(0, int)
    gaps = palm_gap(hand, info.sdf, grasps.X_OH, grasps.q)
    return {"approach_counts": {k: int(np.sum(kinds == i))
                                for i, k in enumerate(APPROACH_KINDS)},
            "palm_gaps_mm": [round(float(g) * 1e3, 1) for g in gaps],
            "palm_contacts": int(np.sum(grasps.palm_contact))}


def _worker_init(threads: int) -> None:
    """A pool worker's threads, sized once: the cores shared by the workers (two workers of
    two torch threads each on two cores slowed each other's SDF lookups and completion)."""
    import torch

    torch.set_num_threads(threads)


def _run_one(task: ObjectTask) -> dict:
    try:
        return make_object(task)
    except Exception as error:  # reported per object; the run goes on
        _log.exception("object %s failed", task.name)
        return {"name": task.name, "error": f"{type(error).__name__}: {error}"}


def run_tasks(tasks: list[ObjectTask], workers: int = 1,
              on_done: Callable[[dict], None] | None = None,
              ray_address: str | None = None) -> list[dict]:
    """Run the tasks on ``workers`` local processes (1: in this process), or with
    ``ray_address`` as Ray tasks on that cluster (``"local"``: a Ray instance started here
    with ``workers`` CPUs); ``on_done`` is called with each summary as it finishes."""
    if workers < 1:
        raise GraspDataError(f"workers must be >= 1, got {workers}.")
    if ray_address is not None:
        return _run_on_ray(tasks, workers, on_done, ray_address)
    results = []
    if workers == 1:  # in this process (tests, a few objects)
        for t in tasks:
            results.append(_run_one(t))
            if on_done:
                on_done(results[-1])
        return results
    # A worker that dies (e.g. out of memory) fails its object instead of hanging the run.
    context = multiprocessing.get_context("spawn")
    threads = max(1, (os.cpu_count() or 1) // workers)
    with ProcessPoolExecutor(workers, mp_context=context, max_tasks_per_child=TASKS_PER_WORKER,
                             initializer=_worker_init, initargs=(threads,)) as pool:
        futures = {pool.submit(_run_one, t): t for t in tasks}
        for future in as_completed(futures):
            try:
                r = future.result()
            except BrokenProcessPool as error:
                r = {"name": futures[future].name, "error": f"worker died ({error})"}
            results.append(r)
            if on_done:
                on_done(r)
    return results


def _run_on_ray(tasks: list[ObjectTask], workers: int,
                on_done: Callable[[dict], None] | None, address: str) -> list[dict]:
    """Each task a Ray task of one CPU; the output folder must be shared by the nodes."""
    try:
        import ray
    except ImportError as error:
        raise GraspDataError("--ray-address needs Ray: .venv/bin/pip install 'ray>=2.40'") \
            from error
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_run_one)
        pending = [remote.remote(t) for t in tasks]
        results = []
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                r = ray.get(ref)
                results.append(r)
                if on_done:
                    on_done(r)
        return results
    finally:
        if started:
            ray.shutdown()


__all__ = ["SOURCES", "ObjectTask", "make_object", "run_tasks", "task_rng"]
