"""Running a benchmark's units, resumably, on local processes or a Ray cluster.

The trial log (``trial.log.TrialLog``: SQLite in WAL mode, one transaction per append) is the
benchmark's only store: each finished unit is one trial row whose ``extra["benchmark"]`` holds
the unit, its settings' key and its Table I metrics (``experiment.unit``). Only this process
writes it, once per finished unit, so a run killed at any point (``kill -9`` included) loses at
most the units in flight, and ``resume`` runs exactly the units the log does not hold.

Units run on ``workers`` local processes (``spawn``, a fresh one per unit: the memory of the
twins a unit builds goes with it, and a crash is that unit's error) or, with ``ray_address``, as
Ray tasks (one CPU each) on that cluster; results come back here and are logged as they finish.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from experiment.config import BenchmarkConfig, BenchmarkError, Unit, list_units
from experiment.unit import run_unit

__all__ = ["BenchmarkRun", "benchmark_rows", "run_benchmark"]

_log = logging.getLogger(__name__)

@dataclass
class BenchmarkRun:
    units: int
    """Units of the configuration."""
    already: int
    """Found in the log at the start (resume)."""
    finished: int = 0
    """Finished and logged by this run."""
    failed: list[tuple[str, str]] = field(default_factory=list)
    """(unit, error) of units that raised; not logged, so a resume runs them again."""
    wall_s: float = 0.0


def benchmark_rows(log, config: BenchmarkConfig | None = None) -> list:
    """The log's unit rows (of ``config``'s settings when given)."""
    rows = [r for r in log.trials() if (r.extra or {}).get("benchmark")]
    if config is not None:
        rows = [r for r in rows if r.extra["benchmark"]["config"] == config.key()]
    return rows


def _done(log, config: BenchmarkConfig, resume: bool) -> set[str]:
    rows = benchmark_rows(log)
    if rows and not resume:
        raise BenchmarkError(f"{log.path} already holds {len(rows)} benchmark units: pass "
                             "--resume to finish that run, or another --out for a new one")
    other = {r.extra["benchmark"]["config"] for r in rows} - {config.key()}
    if other:
        logged = next((r.extra["benchmark"].get("config_fields") for r in rows
                       if r.extra["benchmark"]["config"] in other
                       and r.extra["benchmark"].get("config_fields")), None)
        if logged is not None:
            now = config.key_fields()
            diff = ", ".join(f"{k} {logged.get(k)!r} there, {now.get(k)!r} now"
                             for k in sorted(set(logged) | set(now))
                             if logged.get(k) != now.get(k))
            what = f"settings that differ: {diff}"
        else:  # units logged before their settings were
            what = f"keys {', '.join(sorted(other))}, these are {config.key()}"
        raise BenchmarkError(f"{log.path} holds units made with other settings ({what}): "
                             "resume with the same settings, or use another --out")
    return {r.extra["benchmark"]["key"] for r in rows}


def _eta(seconds: float) -> str:
    minutes = int(round(seconds / 60.0))
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def _describe(record) -> str:
    quality = record.extra["benchmark"]["quality"]
    verdict = "SUCCESS" if record.success else f"FAIL {record.failed_stage}"
    eps = quality.get("eps10")
    return verdict + (f", eps10 {eps:.3f}" if eps is not None else f", {quality.get('status')}")


class UnitError(RuntimeError):
    """A unit raised (in its own process: the error's type and message travel as text)."""


def _unit_process(unit_fn, unit: Unit, config, conn) -> None:
    """One unit in a fresh process: its record or its error back through ``conn``."""
    try:
        result = ("ok", unit_fn(unit, config))
    except BaseException as error:  # noqa: BLE001 (reported to the parent, which goes on)
        _log.exception("unit %s failed", unit.key)
        result = ("error", UnitError(f"{type(error).__name__}: {error}"))
    conn.send(result)
    conn.close()
    from planner.parallel import shutdown_pool
    shutdown_pool()  # the epsilon pool's forked workers, so that this process can end


def _local(pending: list[Unit], config, workers: int, unit_fn):
    """(unit, record or exception) as they finish. With ``workers`` > 1 each unit runs in a
    fresh ``spawn`` process (its twins' memory goes with it; a crash is that unit's error)."""
    if workers <= 1:
        for unit in pending:
            try:
                yield unit, unit_fn(unit, config)
            except Exception as error:  # a unit's bug must not end the run
                _log.exception("unit %s failed", unit.key)
                yield unit, error
        return
    import multiprocessing
    from multiprocessing.connection import wait

    context = multiprocessing.get_context("spawn")
    queue, running = list(pending), {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                unit = queue.pop(0)
                receiver, sender = context.Pipe(duplex=False)
                process = context.Process(target=_unit_process, name=f"unit {unit.key}",
                                          args=(unit_fn, unit, config, sender))
                process.start()
                sender.close()
                running[receiver] = (unit, process)
            for receiver in wait(list(running)):
                unit, process = running.pop(receiver)
                try:
                    _, payload = receiver.recv()
                except EOFError:
                    process.join(timeout=5.0)
                    payload = UnitError(
                        f"the unit's process ended without a result (exit code "
                        f"{process.exitcode})")
                receiver.close()
                process.join(timeout=60.0)
                if process.is_alive():
                    _log.warning("unit %s: its process did not end; killed", unit.key)
                    process.kill()
                    process.join()
                yield unit, payload
    finally:
        for _, process in running.values():
            if process.is_alive():
                process.terminate()


def _ray(pending: list[Unit], config, address: str, unit_fn):
    try:
        import ray
    except ImportError as error:
        raise BenchmarkError("--ray-address needs the ray package (pip install ray)") from error
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    task = ray.remote(num_cpus=1, max_retries=0)(unit_fn)
    refs = {task.remote(unit, config): unit for unit in pending}
    while refs:
        (ref,), _ = ray.wait(list(refs), num_returns=1)
        unit = refs.pop(ref)
        try:
            yield unit, ray.get(ref)
        except Exception as error:  # the task's error, raised again here
            yield unit, error


def run_benchmark(config: BenchmarkConfig, log_path: Path, workers: int = 2,
                  ray_address: str | None = None, resume: bool = False,
                  unit_fn: Callable = run_unit, progress: Callable[[str], None] = print
                  ) -> BenchmarkRun:
    """Run the units of ``config`` that the log at ``log_path`` does not hold yet (module
    docstring); ``progress`` gets a line per finished unit, with the estimated time left."""
    from trial.log import TrialLog

    unknown = config.unknown_names()
    if unknown:
        hints = "; ".join(f"{n}: did you mean {' or '.join(close)}?" if close else n
                          for n, close in unknown.items())
        raise BenchmarkError(f"--names: no such object in {', '.join(config.sets)} of split "
                             f"{config.split} under {config.objects_root} ({hints})")
    units = list_units(config)
    if not units:
        raise BenchmarkError(f"no objects of {', '.join(config.sets)} in split {config.split} "
                             f"under {config.objects_root}: run `make objects` (or pass "
                             "--objects-root)")
    start = time.perf_counter()
    with TrialLog(log_path) as log:
        done = _done(log, config, resume)
        pending = [u for u in units if u.key not in done]
        run = BenchmarkRun(len(units), len(units) - len(pending))
        progress(f"{len(units)} units, {run.already} in {log_path} already, {len(pending)} to "
                 f"run on {ray_address or f'{workers} local process(es)'}")
        results = (_ray(pending, config, ray_address, unit_fn) if ray_address
                   else _local(pending, config, workers, unit_fn))
        for unit, result in results:
            if isinstance(result, BaseException):
                run.failed.append((unit.key, f"{type(result).__name__}: {result}"))
                progress(f"  {unit.key}: ERROR {type(result).__name__}: {result} (not logged; "
                         "--resume runs it again)")
                continue
            log.append(result)
            run.finished += 1
            elapsed = time.perf_counter() - start
            left = len(pending) - run.finished - len(run.failed)
            eta = _eta(elapsed / (run.finished + len(run.failed)) * left)
            progress(f"[{run.already + run.finished}/{len(units)}] {unit.key}: "
                     f"{_describe(result)} ({result.extra['benchmark']['unit_s']:.0f} s); "
                     f"{left} left, ETA {eta}")
    run.wall_s = time.perf_counter() - start
    return run
