"""The benchmark experiment: Tables I-III of the paper and physics-simulated success, over an
object split, resumable, on local processes or a Ray cluster (``apps/benchmark.py``).

The orchestration layer above ``trial`` (it imports ``trial``, ``grasp_data``, ``planner`` and
``models``; only ``apps`` import it)."""

from experiment.config import BenchmarkConfig, BenchmarkError, Unit, list_units
from experiment.report import GOALS, build_report, write_report
from experiment.runner import BenchmarkRun, benchmark_rows, run_benchmark
from experiment.unit import run_unit

__all__ = ["GOALS", "BenchmarkConfig", "BenchmarkError", "BenchmarkRun", "Unit",
           "benchmark_rows", "build_report", "list_units", "run_benchmark", "run_unit",
           "write_report"]
