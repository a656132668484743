"""The project's goals, each met or not, with its figure and its p.

A goal that says a source is better than SA ("epsilon above SA", "N points above SA") is met
only when its one-sided test rejects at ``GOALS["alpha"]``: epsilon by the paired Wilcoxon
signed-rank test of Table I; the physics success margin by the one-sided score test of
``rate - rate_SA <= margin`` (:func:`margin_p`, Farrington and Manning 1990), so a margin seen
on a handful of trials is not a goal met. The other goals compare a figure with its target.
"""

from __future__ import annotations

import math

from experiment.report_tables import BASELINE, LEARNED

__all__ = ["GOALS", "SHARES", "goals", "margin_p", "shape_differences"]

GOALS = {"speed_ratio": 30.0, "success_rate": 0.80, "success_margin": 0.15, "alpha": 0.05,
         "shape_points": 0.10}
"""The project's goals: Multi-FinGAN's epsilon above SA's (one-sided p < alpha) and its
interpenetration no worse, sampling >= 30x faster, physics success >= 80 % and >= 15 points above
SA (one-sided p < alpha); its Table I grasps' shares (approach from above / the side / below,
palm contact, each class) within ``shape_points`` of the training data's."""

SHARES = ("from_above", "from_side", "from_below", "palm_contact")
"""The shares of a grasp-shape summary compared with the data's (besides each class's)."""


def shape_differences(generated: dict, data: dict) -> dict[str, float]:
    """{share: generated - data} of two grasp-shape summaries (``pool_shapes``' layout): the
    approach and palm-contact shares and each class's (``class <name>``)."""
    out = {k: float(generated[k] - data[k]) for k in SHARES}
    for name, share in data["classes"].items():
        out[f"class {name}"] = float(generated["classes"].get(name, 0.0) - share)
    return out


def _restricted(p1: float, p2: float, n1: int, n2: int, margin: float) -> tuple[float, float]:
    """The maximum-likelihood rates (p1, p2) under p1 - p2 = margin (Farrington and Manning
    1990, closed form)."""
    theta = n2 / n1
    a = 1.0 + theta
    b = -(1.0 + theta + p1 + theta * p2 + margin * (theta + 2.0))
    c = margin ** 2 + margin * (2.0 * p1 + theta + 1.0) + p1 + theta * p2
    d = -p1 * margin * (1.0 + margin)
    v = b ** 3 / (27.0 * a ** 3) - b * c / (6.0 * a ** 2) + d / (2.0 * a)
    u = math.copysign(math.sqrt(max(b ** 2 / (9.0 * a ** 2) - c / (3.0 * a), 0.0)), v)
    if u == 0.0:
        r1 = -b / (3.0 * a)
    else:
        w = (math.pi + math.acos(max(-1.0, min(1.0, v / u ** 3)))) / 3.0
        r1 = 2.0 * u * math.cos(w) - b / (3.0 * a)
    return r1, r1 - margin


def margin_p(successes: int, trials: int, base_successes: int, base_trials: int,
             margin: float) -> float | None:
    """One-sided p of ``rate - base_rate <= margin`` (against ``> margin``): the score test of
    Farrington and Manning (1990) with the rates' maximum-likelihood estimate under the null
    (``margin`` 0: the pooled two-proportion z test). None without trials."""
    from scipy.stats import norm

    if trials < 1 or base_trials < 1:
        return None
    p1, p2 = successes / trials, base_successes / base_trials
    r1, r2 = _restricted(p1, p2, trials, base_trials, margin)
    variance = r1 * (1.0 - r1) / trials + r2 * (1.0 - r2) / base_trials
    if variance <= 0.0:
        return 0.0 if p1 - p2 > margin else 1.0
    return float(norm.sf((p1 - p2 - margin) / math.sqrt(variance)))


def _p(value) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _fmt(pair, digits=3) -> str:
    return "—" if pair is None else f"{pair[0]:.{digits}f} ± {pair[1]:.{digits}f}"


def _table_one_goals(table_one: dict, alpha: float) -> dict:
    goals = {}
    for object_set, cell in table_one.items():
        vs = cell.get(LEARNED, {}).get("vs_sa")
        if vs is None or BASELINE not in cell:
            continue
        p_eps, p_int = vs["p_eps_greater"], vs["p_int_less"]
        mf, sa = cell[LEARNED], cell[BASELINE]
        goals[f"{object_set}: epsilon above SA (p < {alpha})"] = {
            "met": p_eps is not None and p_eps < alpha, "p": p_eps,
            "figure": f"mean {_fmt(mf['eps10'])} vs {_fmt(sa['eps10'])} ({vs['pairs']} pairs)"}
        no_worse = (p_int is not None and p_int < alpha) or (
            mf["int10_cm3"] is not None and sa["int10_cm3"] is not None
            and mf["int10_cm3"][0] <= sa["int10_cm3"][0])
        goals[f"{object_set}: interpenetration no worse than SA"] = {
            "met": bool(no_worse), "p": p_int,
            "figure": f"mean {_fmt(mf['int10_cm3'], 2)} vs {_fmt(sa['int10_cm3'], 2)} cm^3; "
                      "p: one-sided, interpenetration less"}
        ratio = vs.get("speed_ratio_median")
        goals[f"{object_set}: sampling >= {GOALS['speed_ratio']:.0f}x faster than SA"] = {
            "met": ratio is not None and ratio >= GOALS["speed_ratio"], "p": None,
            "figure": "n/a" if ratio is None else f"median ratio {ratio:.0f}x"}
    return goals


def _variant_goals(variants: dict, alpha: float) -> dict:
    """The full model above each variant (e.g. untrained): physics success by the paired exact
    McNemar test, the paper's top-10 epsilon by the paired Wilcoxon test, one-sided."""
    goals = {}
    for variant, entry in variants.items():
        cell = entry["all"]
        if cell["pairs"]:
            goals[f"physics success above {variant} (McNemar p < {alpha})"] = _significant(
                cell["p_mcnemar_full_greater"], alpha,
                f"{cell['full_successes']}/{cell['pairs']} vs "
                f"{cell['variant_successes']}/{cell['pairs']} (paired units)")
        eps = cell["eps10_paper"]
        if eps["pairs"]:
            goals[f"top-10 epsilon above {variant} (p < {alpha})"] = _significant(
                eps["p_full_greater"], alpha,
                f"mean {_fmt(eps['full'])} vs {_fmt(eps['variant'])} ({eps['pairs']} pairs)")
    return goals


def _significant(p: float | None, alpha: float, figure: str) -> dict:
    """A goal met only with a one-sided p below ``alpha`` (None: no test could be made)."""
    return {"met": p is not None and p < alpha, "p": p, "figure": figure}


def _shape_goal(shapes: dict | None, data_shapes: dict | None) -> dict:
    generated = (shapes or {}).get(LEARNED)
    if not generated or not data_shapes:
        return {}
    diff = shape_differences(generated, data_shapes)
    worst = max(diff, key=lambda k: abs(diff[k]))
    points = GOALS["shape_points"] * 100
    return {f"generated grasp shares within {points:.0f} points of the data's": {
        "met": all(abs(v) <= GOALS["shape_points"] for v in diff.values()), "p": None,
        "figure": f"largest difference {worst} {diff[worst] * 100:+.1f} points (data: the "
                  f"{data_shapes['split']} split, {data_shapes['n']} grasps; "
                  f"{sum(abs(v) > GOALS['shape_points'] for v in diff.values())} of "
                  f"{len(diff)} shares beyond)"}}


def goals(table_one: dict, table_three: dict, variants: dict | None = None,
          shapes: dict | None = None, data_shapes: dict | None = None) -> dict:
    """{goal: {"met", "p", "figure"}} of the paper's Table I, the Table III analogue, the
    full model against its variants (``report_tables.table_variants``) and, given the training
    data's shapes (``grasp_data.card.split_shapes``), the generated grasps' shapes
    (``report_tables.shapes``) against them."""
    alpha = GOALS["alpha"]
    out = _table_one_goals(table_one, alpha)
    out.update(_variant_goals(variants or {}, alpha))
    out.update(_shape_goal(shapes, data_shapes))
    mf, sa = table_three.get(LEARNED), table_three.get(BASELINE)
    if mf and mf["overall"]["trials"]:
        o = mf["overall"]
        out[f"physics success >= {GOALS['success_rate']:.0%}"] = {
            "met": o["rate"] >= GOALS["success_rate"], "p": None,
            "figure": f"{o['successes']}/{o['trials']} = {o['rate']:.0%}"}
        if sa and sa["overall"]["trials"]:
            b, margin = sa["overall"], GOALS["success_margin"]
            fisher = mf.get("fisher_p_greater_than_sa")
            out[f"physics success above SA (one-sided Fisher p < {alpha})"] = {
                "met": fisher is not None and fisher < alpha, "p": fisher,
                "figure": f"{o['successes']}/{o['trials']} vs SA {b['successes']}/"
                          f"{b['trials']}"}
            p = margin_p(o["successes"], o["trials"], b["successes"], b["trials"], margin)
            out[f"physics success >= {margin * 100:.0f} points above SA (p < {alpha})"] = {
                "met": p is not None and p < alpha, "p": p,
                "figure": f"{(o['rate'] - b['rate']) * 100:+.0f} points (SA "
                          f"{b['successes']}/{b['trials']} = {b['rate']:.0%}); p: score test "
                          f"of a margin <= {margin * 100:.0f} points; Fisher p (> SA) = "
                          f"{_p(mf.get('fisher_p_greater_than_sa'))}"}
    return out
