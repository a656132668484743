"""The report's tables, from the trial log's unit rows (``experiment.report`` assembles them):
Table I twice (the paper's and as the trial filters), Table II, the Table III analogue, the
executed grasps, the Table I grasps' shapes and each source's settings."""

from __future__ import annotations

from collections import Counter

import numpy as np

from experiment.unit import NOT_RUN
from trial.stats import wilson_interval
from trial.stop import ABORTED_STAGE

__all__ = ["BASELINE", "EXCLUDED_STAGES", "LEARNED", "TABLE_ONE_METRICS", "executed",
           "judged", "mcnemar_greater", "role_of", "settings", "shapes", "source_of",
           "table_one", "table_three", "table_two", "table_variants"]

BASELINE = "sa"
LEARNED = "multifingan"
EXCLUDED_STAGES = (NOT_RUN, ABORTED_STAGE)
"""``failed_stage`` of units without a verdict: left out of the success rates."""
TABLE_ONE_METRICS = {"paper": lambda q: q, "table": lambda q: q.get("table")}
"""Where each Table I's per-unit metrics sit in a unit's quality dict: the paper's (close-hand
on the true mesh, every grasp) and as the trial filters (``experiment.table_one``)."""


def source_of(row) -> str:
    return row.extra["benchmark"]["unit"]["source"]


def role_of(row) -> str:
    """``"source"``, ``"variant"`` (Multi-FinGAN with another checkpoint on every set) or
    ``"ablation"`` (Table II), as ``BenchmarkConfig.role_of`` logged it; units logged before
    roles were recorded: every ``multifingan:<name>`` an ablation."""
    role = (row.extra["benchmark"].get("settings") or {}).get("role")
    if role is not None:
        return role
    return "ablation" if source_of(row).startswith(LEARNED + ":") else "source"


def pose_of(row) -> int:
    return int(row.extra["benchmark"]["unit"]["pose"])


def quality_of(row) -> dict:
    return row.extra["benchmark"]["quality"]


def mean_std(values) -> list[float] | None:
    values = np.asarray([v for v in values if v is not None], dtype=float)
    return [float(values.mean()), float(values.std())] if len(values) else None


def median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def wilcoxon(x, y, alternative: str) -> float | None:
    """One-sided Wilcoxon signed-rank p of the pairs (x, y) (None: under 2 pairs or all
    equal)."""
    from scipy.stats import wilcoxon as test

    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 2 or np.allclose(x, y):
        return None
    return float(test(x, y, alternative=alternative).pvalue)


def _metrics(row, which: str) -> dict | None:
    quality = quality_of(row)
    return TABLE_ONE_METRICS[which](quality) if quality.get("status") == "ok" else None


def pairs(rows, source: str, baseline: str, object_set: str | None, which: str = "paper"):
    """{(object, pose): (source's metrics, baseline's metrics)} where both have them."""
    by_unit = {}
    for row in rows:
        if object_set is not None and row.object_set != object_set:
            continue
        metrics = _metrics(row, which)
        if metrics is not None:
            by_unit[(row.object_name, pose_of(row), source_of(row))] = metrics
    return {(n, p): (q, by_unit[(n, p, baseline)]) for (n, p, s), q in by_unit.items()
            if s == source and (n, p, baseline) in by_unit}


def _paired(pair_list, key: str, alternative: str) -> float | None:
    both = [(a[key], b[key]) for a, b in pair_list if a[key] is not None and b[key] is not None]
    return wilcoxon([a for a, _ in both], [b for _, b in both], alternative)


def _vs_sa(rows, source: str, object_set: str, which: str) -> dict | None:
    found = list(pairs(rows, source, BASELINE, object_set, which).values())
    if not found:
        return None
    out = {"pairs": len(found), "p_eps_greater": _paired(found, "eps10", "greater"),
           "p_int_less": _paired(found, "int10_cm3", "less")}
    if which == "paper":
        out["speed_ratio_median"] = median([b["sample_s"] / a["sample_s"]
                                            for a, b in found if a["sample_s"]])
    return out


def table_one(rows, sources, sets, which: str = "paper") -> dict:
    """Per set and source: units, those with metrics, mean +- std of the top-10 epsilon and
    interpenetration and of the force-closure share; the paper's adds the median times, the
    trial-filtered one the table-feasible share and the pooled feasible count; against SA,
    paired by unit, the one-sided Wilcoxon p (epsilon greater, interpenetration less)."""
    table = {}
    for object_set in sets:
        cell = {}
        for source in sources:
            units = [r for r in rows if r.object_set == object_set and source_of(r) == source]
            ok = [m for m in (_metrics(r, which) for r in units) if m is not None]
            if not units:
                continue
            entry = {"units": len(units), "units_ok": len(ok),
                     "eps10": mean_std([q["eps10"] for q in ok]),
                     "int10_cm3": mean_std([q["int10_cm3"] for q in ok]),
                     "int10_cm3_median": median([q["int10_cm3"] for q in ok]),
                     "fc_share": mean_std([q["fc_share"] for q in ok])}
            if which == "paper":
                entry["sample_s_median"] = median([q["sample_s"] for q in ok])
                entry["evaluate_s_median"] = median([q["evaluate_s"] for q in ok])
            else:
                entry["feasible_share"] = mean_std([q["feasible_share"] for q in ok])
                entry["feasible"] = sum(q["feasible"] for q in ok)
                entry["grasps"] = sum(q["grasps"] for q in ok)
            vs = None if source == BASELINE else _vs_sa(rows, source, object_set, which)
            if vs is not None:
                entry["vs_sa"] = vs
            cell[source] = entry
        if cell:
            table[object_set] = cell
    return table


def table_two(rows) -> dict:
    """Ablations on EGAD against the full model, paired by unit."""
    egad = [r for r in rows if r.object_set == "egad"]
    variants = sorted({source_of(r) for r in egad if role_of(r) == "ablation"})
    out = {}
    for variant in variants:
        found = list(pairs(egad, variant, LEARNED, "egad").values())
        out[variant] = {
            "pairs": len(found),
            "eps10": mean_std([a["eps10"] for a, _ in found]),
            "int10_cm3": mean_std([a["int10_cm3"] for a, _ in found]),
            "full_eps10": mean_std([b["eps10"] for _, b in found]),
            "full_int10_cm3": mean_std([b["int10_cm3"] for _, b in found]),
            "p_full_eps_greater": wilcoxon([b["eps10"] for _, b in found],
                                           [a["eps10"] for a, _ in found], "greater")}
    return out


def mcnemar_greater(wins: int, losses: int) -> float | None:
    """One-sided exact McNemar p that the first of a paired comparison succeeds more often:
    P(X >= wins) for X ~ Binomial(wins + losses, 1/2), ``wins`` the pairs only the first held,
    ``losses`` those only the second held (None: no discordant pair)."""
    from scipy.stats import binom

    n = wins + losses
    return None if n == 0 else float(binom.sf(wins - 1, n, 0.5))


def _physics_pairs(rows, source: str, other: str, object_set: str | None) -> list:
    """(source's success, other's success) of every (object, pose) both have a verdict of."""
    verdicts = {(r.object_set, r.object_name, pose_of(r), source_of(r)): bool(r.success)
                for r in judged(rows) if object_set is None or r.object_set == object_set}
    return [(won, verdicts[(s, n, p, other)]) for (s, n, p, src), won in verdicts.items()
            if src == source and (s, n, p, other) in verdicts]


def table_variants(rows, sets) -> dict:
    """Each Multi-FinGAN variant (role ``variant``: the same sampling and refinement with
    another checkpoint, e.g. the network untrained) against the full model, over all sets and
    per set, paired by unit: physics successes of both with the one-sided exact McNemar p
    (full model more often) and Fisher's on the totals; the top-10 epsilon of both Table I's
    (the paper's and as the trial filters) with the one-sided Wilcoxon p (full model
    greater)."""
    from scipy.stats import fisher_exact

    names = sorted({source_of(r) for r in rows if role_of(r) == "variant"})
    out = {}
    for variant in names:
        entry = {}
        for object_set in [None, *sets]:
            physics = _physics_pairs(rows, LEARNED, variant, object_set)
            full, var = sum(a for a, _ in physics), sum(b for _, b in physics)
            n = len(physics)
            cell = {"pairs": n, "full_successes": full, "variant_successes": var,
                    "p_mcnemar_full_greater": mcnemar_greater(
                        sum(a and not b for a, b in physics),
                        sum(b and not a for a, b in physics)),
                    "p_fisher_full_greater": float(fisher_exact(
                        [[full, n - full], [var, n - var]], alternative="greater").pvalue)
                    if n else None}
            for which in TABLE_ONE_METRICS:
                found = list(pairs(rows, LEARNED, variant, object_set, which).values())
                cell[f"eps10_{which}"] = {
                    "pairs": len(found), "full": mean_std([a["eps10"] for a, _ in found]),
                    "variant": mean_std([b["eps10"] for _, b in found]),
                    "p_full_greater": _paired(found, "eps10", "greater")}
            entry["all" if object_set is None else object_set] = cell
        out[variant] = entry
    return out


def judged(rows) -> list:
    return [r for r in rows if r.failed_stage not in EXCLUDED_STAGES]


def rate(rows) -> dict:
    n, s = len(rows), sum(bool(r.success) for r in rows)
    low, high = wilson_interval(s, n) if n else (None, None)
    return {"trials": n, "successes": s, "rate": s / n if n else None,
            "wilson95": [low, high]}


def table_three(rows, sources, sets) -> dict:
    from scipy.stats import fisher_exact

    done = judged(rows)
    out = {}
    for source in sources:
        mine = [r for r in done if source_of(r) == source]
        if not mine and not [r for r in rows if source_of(r) == source]:
            continue
        entry = {"overall": rate(mine),
                 "per_set": {s: rate([r for r in mine if r.object_set == s]) for s in sets},
                 "median_s": {stage: median([r.stage_times.get(stage) for r in mine])
                              for stage in ("completion", "grasp_source", "evaluation",
                                            "planning")}}
        base = [r for r in done if source_of(r) == BASELINE]
        if source != BASELINE and mine and base:
            a, b = entry["overall"]["successes"], len(mine) - entry["overall"]["successes"]
            c = sum(bool(r.success) for r in base)
            d = len(base) - c
            entry["fisher_p_greater_than_sa"] = float(
                fisher_exact([[a, b], [c, d]], alternative="greater").pvalue)
        out[source] = entry
    return out


def failure(row) -> str:
    if row.success:
        return "success"
    if row.failed_stage == "judge" and row.reason and ":" in row.reason:
        return f"judge: {row.reason.split(':')[0]}"
    return row.failed_stage or "unknown"


TOP_DOWN_COS = 0.7071
"""An executed grasp approaches from above when its approach axis is within 45 deg of straight
down (world)."""


def _grip(row) -> dict | None:
    """What the judge saw at the grip (``close``) of a trial that executed a grasp."""
    return (((row.extra or {}).get("judge") or {}).get("phases") or {}).get("close")


def _from_above(row) -> bool | None:
    grasp = row.chosen_grasp or {}
    if "X_OH" not in grasp or "X_WO_estimate" not in grasp:
        return None
    X_WH = np.asarray(grasp["X_WO_estimate"], dtype=float) @ np.asarray(grasp["X_OH"], float)
    return bool(-X_WH[2, 2] > TOP_DOWN_COS)


def executed(rows, sources) -> dict:
    """Per source, the executed grasps as the physics saw them: approach from above or from the
    side (each with its success), hand links touching at the grip, grips touching nothing
    (the object missed or pushed away by the approach or the closing fingers), force closure
    (on the estimated mesh) and its success."""
    out = {}
    for source in sources:
        mine = [(r, grip, _from_above(r)) for r in judged(rows) if source_of(r) == source
                for grip in [_grip(r)] if grip is not None]
        if not mine:
            continue
        links = [(r, grip.get("hand_links")) for r, grip, _ in mine]
        nothing = [r for r, n in links if n == 0]
        out[source] = {
            "executed": len(mine),
            "from_above": rate([r for r, _, above in mine if above]),
            "from_side": rate([r for r, _, above in mine if above is False]),
            "grip_links_median": median([n for _, n in links if n is not None]),
            "grip_touching_nothing": len(nothing),
            "grip_touching_nothing_successes": sum(bool(r.success) for r in nothing),
            "force_closure": rate([r for r, _, _ in mine if r.force_closure])}
    return out


def shapes(rows, sources) -> dict:
    """Per source, the Table I grasps' shapes pooled over its units
    (``experiment.grasp_shapes.pool_shapes``)."""
    from experiment.grasp_shapes import pool_shapes

    out = {}
    for source in sources:
        pooled = pool_shapes([quality_of(r).get("shape") for r in rows
                              if source_of(r) == source and quality_of(r).get("status") == "ok"])
        if pooled is not None:
            out[source] = pooled
    return out


def settings(rows, sources) -> dict:
    """Per source: its units and the settings its units ran with (each setting's distinct
    values; units logged before settings were recorded add nothing)."""
    out = {}
    for source in sources:
        mine = [r for r in rows if source_of(r) == source]
        values: dict[str, Counter] = {}
        for row in mine:
            for key, value in (row.extra["benchmark"].get("settings") or {}).items():
                if key not in ("source", "role"):
                    values.setdefault(key, Counter())[value] += 1
        out[source] = {"units": len(mine),
                       **{key: sorted(c, key=str) for key, c in sorted(values.items())}}
    return out
