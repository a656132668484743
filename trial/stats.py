"""Success rates of logged trials: Wilson score intervals, grouped tables, failure counts, CSV.

Rows are anything with the grouped attributes (:class:`trial.log.TrialRow`) or
mappings with those keys; only ``success`` and ``failed_stage`` are read besides the groups.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from statistics import NormalDist
from typing import Any

from trial.errors import TrialError
from trial.stop import ABORTED_STAGE

__all__ = [
    "ALL",
    "SuccessRow",
    "TrialStatsError",
    "failure_counts",
    "format_failures",
    "format_success_table",
    "success_table",
    "wilson_interval",
    "write_success_csv",
]

ALL = "*"
"""Group value of a subtotal row (e.g. the object of a source's overall rate)."""


class TrialStatsError(TrialError):
    """Statistics asked for with impossible counts, levels or group fields."""


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval ``(low, high)`` of a success probability from ``successes``/``n``.

    ``z`` is the two-sided normal quantile of ``confidence`` (1.959964 at 0.95). With no
    trials (``n == 0``) nothing is known and the interval is ``(0.0, 1.0)``. The bounds are
    exactly 0 when ``successes == 0`` and exactly 1 when ``successes == n``.
    """
    if n < 0 or successes < 0 or successes > n:
        raise TrialStatsError(f"Need 0 <= successes <= n, got {successes} successes of {n}")
    if not 0.0 < confidence < 1.0:
        raise TrialStatsError(f"Confidence must lie in (0, 1), got {confidence}")
    if n == 0:
        return 0.0, 1.0
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p, z2 = successes / n, z * z
    denominator = 1.0 + z2 / n
    center = (p + z2 / (2.0 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    low = 0.0 if successes == 0 else max(0.0, center - half)
    high = 1.0 if successes == n else min(1.0, center + half)
    return low, high


@dataclass(frozen=True)
class SuccessRow:
    """Success count of one group; ``group`` maps each ``by`` field to its value or :data:`ALL`."""

    group: dict[str, Any]
    n: int
    successes: int
    rate: float  # [-] successes / n (NaN when n == 0, which grouping never produces)
    low: float  # [-] Wilson interval bounds at ``confidence``
    high: float
    confidence: float

    @property
    def is_total(self) -> bool:
        return any(v == ALL for v in self.group.values())


def _field(row: Any, name: str) -> Any:
    return row[name] if isinstance(row, Mapping) else getattr(row, name)


def perception_mode(row: Any) -> str:
    """``oracle`` for trials with the twin's true mesh and pose, else ``camera``."""
    return "oracle" if _field(row, "oracle_perception") else "camera"


def station_mode(row: Any) -> str:
    """``hardware`` or ``sim``."""
    return "hardware" if _field(row, "hardware") else "sim"


DERIVED: dict[str, Any] = {
    "perception": perception_mode,
    "station": station_mode,
    "setup": lambda row: f"{perception_mode(row)}/{station_mode(row)}",
    "mode": lambda row: f"{_field(row, 'grasp_source')}/{perception_mode(row)}/"
                        f"{station_mode(row)}",
}
"""Fields computed from a row: ``mode`` (source/perception/station) keeps trials that must not
be pooled (camera vs oracle perception, simulation vs hardware) in separate groups."""


def _get(row: Any, name: str) -> Any:
    if name in DERIVED:
        try:
            return DERIVED[name](row)
        except (KeyError, AttributeError) as err:
            raise TrialStatsError(f"Trial rows lack the fields of {name!r} (grasp_source, "
                                  "oracle_perception, hardware)") from err
    if isinstance(row, Mapping):
        if name not in row:
            raise TrialStatsError(f"Trial rows have no field {name!r}; group by existing fields")
        return row[name]
    try:
        return getattr(row, name)
    except AttributeError as err:
        raise TrialStatsError(f"Trial rows have no field {name!r}; group by existing "
                              "fields such as 'grasp_source' or 'object_name'") from err


def _sort_key(value: Any) -> tuple:
    return (value is None, str(value))


def success_table(rows: Iterable[Any], by: Sequence[str] = ("grasp_source", "object_name"),
                  confidence: float = 0.95, totals: bool = True) -> list[SuccessRow]:
    """Success rate with Wilson interval per distinct value tuple of the ``by`` fields.

    Sorted by the group values. With ``totals`` and more than one field, each value of the
    first field (e.g. each grasp source) also gets an overall row, placed before its groups,
    whose other fields are :data:`ALL`. Trials stopped by a signal (``failed_stage``
    ``aborted``, ``trial.stop``) are no verdict and are left out.
    """
    by = tuple(by)
    if not by:
        raise TrialStatsError("Group by at least one field, e.g. ('grasp_source',)")
    counts: dict[tuple, list[int]] = {}
    firsts: dict[Any, list[int]] = {}
    for row in rows:
        if not _get(row, "success") and _get(row, "failed_stage") == ABORTED_STAGE:
            continue
        key = tuple(_get(row, name) for name in by)
        ok = int(bool(_get(row, "success")))
        for bucket, k in ((counts, key), (firsts, key[0])):
            total = bucket.setdefault(k, [0, 0])
            total[0] += 1
            total[1] += ok
    table = []
    for key in sorted(counts, key=lambda k: tuple(_sort_key(v) for v in k)):
        if totals and len(by) > 1 and (not table or table[-1].group[by[0]] != key[0]):
            table.append(_row(dict.fromkeys(by, ALL) | {by[0]: key[0]}, *firsts[key[0]],
                              confidence))
        table.append(_row(dict(zip(by, key, strict=True)), *counts[key], confidence))
    return table


def _row(group: dict[str, Any], n: int, successes: int, confidence: float) -> SuccessRow:
    low, high = wilson_interval(successes, n, confidence)
    rate = successes / n if n else math.nan
    return SuccessRow(group, n, successes, rate, low, high, confidence)


def failure_counts(rows: Iterable[Any], by: str = "grasp_source") -> dict[Any, dict[str, int]]:
    """Failed trials per value of ``by`` and failing stage (``'unknown'`` when unnamed)."""
    counts: dict[Any, Counter] = {}
    for row in rows:
        if not _get(row, "success"):
            stage = _get(row, "failed_stage") or "unknown"
            counts.setdefault(_get(row, by), Counter())[stage] += 1
    return {k: dict(counts[k].most_common()) for k in sorted(counts, key=_sort_key)}


def format_success_table(table: Sequence[SuccessRow]) -> str:
    """Aligned text of a :func:`success_table` (one line per row, header first)."""
    if not table:
        return "no trials"
    by = list(table[0].group)
    level = f"Wilson {100 * table[0].confidence:g}%"
    lines = [[*by, "n", "successes", "rate", level]]
    for r in table:
        lines.append([*(str(v) for v in r.group.values()), str(r.n), str(r.successes),
                      f"{r.rate:.3f}", f"[{r.low:.3f}, {r.high:.3f}]"])
    widths = [max(len(line[i]) for line in lines) for i in range(len(lines[0]))]
    left = len(by)
    return "\n".join("  ".join(cell.ljust(w) if i < left else cell.rjust(w)
                               for i, (cell, w) in enumerate(zip(line, widths, strict=True)))
                     for line in lines)


def format_failures(counts: Mapping[Any, Mapping[str, int]], by: str = "grasp_source") -> str:
    """Text of :func:`failure_counts`: one line per group, ``stage: count`` pairs."""
    if not counts:
        return "no failed trials"
    return "\n".join(f"{by} {key}: " + ", ".join(f"{s} {c}" for s, c in stages.items())
                     for key, stages in counts.items())


def write_success_csv(path: str | Path, table: Sequence[SuccessRow],
                      by: Sequence[str] | None = None) -> Path:
    """Write the table as CSV: group fields, n, successes, rate, wilson_low/high, confidence.

    ``by`` names the group columns when the table may be empty (default: the first row's).
    Subtotal rows carry :data:`ALL`, a missing value (e.g. no split) an empty cell. Returns
    the path; its folder is created.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = list(by) if by is not None else (list(table[0].group) if table else [])
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*fields, "n", "successes", "rate", "wilson_low", "wilson_high",
                         "confidence"])
        for r in table:
            writer.writerow([*("" if r.group[k] is None else r.group[k] for k in fields),
                             r.n, r.successes, r.rate, r.low, r.high, r.confidence])
    return path
