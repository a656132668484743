"""Benchmark (not a test): Multi-FinGAN's speed and quality against the SA baseline.

    .venv/bin/python benchmarks/bench_multifingan.py [--objects 3] [--sets ycb,egad]
        [--split test] [--views 5] [--grasps 110] [--checkpoint PATH] [--sa-iterations N]
        [--out results/bench_multifingan.json]

Per object of the split (the first ``--objects``): ``--views`` rendered views through the twin's
perception; the trial's own sources sample on them (``grasp_data.sampling``: each view's crop,
table plane and completed mesh as in a trial): Multi-FinGAN samples and refines ``--grasps`` per
view (5 x 110 = 550 by default), then all are evaluated (close-hand, 6-D epsilon,
interpenetration) on the true mesh; SA runs its full schedule on the first view's completed mesh
and its kept grasps are evaluated the same way.
Prints per object and as medians: sampled + refined time, + evaluation, SA time and the ratio,
and the top-10 epsilon and interpenetration of each source; per set, one-sided Wilcoxon
signed-rank tests over the objects (Multi-FinGAN's epsilon greater, its interpenetration
smaller) and Fig. 5-style histograms (``<out>.png``). ``--objects`` counts per set. Run it
alone: timings are wall times of this machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from grasp_data.config import RenderedViewConfig
from grasp_data.sampling import ViewSampler
from grasp_data.views import render_view
from models.multifingan import DEFAULT_CHECKPOINT, MultiFinGan
from models.shape_completion.baselines import make_completer
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf
from station.scenario import ObjectConfig, Scenario
from trial.cli import require_results, run_app, summary
from trial.grasp_sources import SourceSpec
from trial.grasp_sources.arguments import (
    add_source_options,
    check_source_options,
    source_spec_from_args,
)
from trial.inputs import InputError
from trial.perception_stage import true_object_mesh
from trial.setup import choose_object, object_names


def _top(ev, k: int = 10) -> tuple[float, float, float]:
    order = np.argsort(-ev.epsilon)[:k]
    return (float(np.mean(ev.epsilon[order])), float(np.mean(ev.interpenetration_cm3[order])),
            float(np.mean(ev.force_closure)))


SOURCE_DEFAULTS = {"--grasps": 110}
"""The paper's 110 Multi-FinGAN grasps per view."""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--objects", type=int, default=3)
    p.add_argument("--sets", default="ycb,egad", help="comma-separated: ycb, egad, primitives")
    p.add_argument("--split", default="test")
    p.add_argument("--views", type=int, default=5)
    add_source_options(p, sources=("multifingan", "sa"), defaults=SOURCE_DEFAULTS)
    p.add_argument("--baseline-checkpoint", type=Path, default=None,
                   help="also score this Multi-FinGAN checkpoint on the same views (e.g. an "
                        "untrained one: what training adds to the prior and the refinement)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/bench_multifingan.json"))
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"),
                   help="the object sets (made by `make objects`)")
    args = p.parse_args(argv)
    mf, sa = (source_spec_from_args(name, args, defaults=SOURCE_DEFAULTS, others="ignore")
              for name in ("multifingan", "sa"))
    check_source_options(mf)  # a bad checkpoint stops here
    record = MultiFinGan.load(mf.options.checkpoint or DEFAULT_CHECKPOINT).record
    hand = PlannerHand()
    mu = Scenario().contact.mu_grasp
    mf_sampler = ViewSampler(mf, mu, hand)
    sa_sampler = ViewSampler(sa, mu, hand)
    baseline = None if args.baseline_checkpoint is None else ViewSampler(
        SourceSpec("multifingan", replace(mf.options, checkpoint=str(args.baseline_checkpoint))),
        mu, hand)
    completer = make_completer()
    evaluation = EvaluationConfig(close_hand=True, workers=1)
    names = [(set_name, n) for set_name in args.sets.split(",")
             for n in object_names(set_name, args.split, args.objects_root)[:args.objects]]
    if not names:
        raise InputError(f"no {args.sets} objects in split {args.split} under "
                         f"{args.objects_root}; run `make objects` (or pass --objects-root)")
    rows = []
    print(f"{'object':26s} {'MF s+r':>8s} {'MF +eval':>8s} {'SA':>8s} {'ratio':>7s} "
          f"{'MF eps10':>8s} {'SA eps10':>8s} {'MF int':>7s} {'SA int':>7s}")
    for set_name, name in names:
        rng = np.random.default_rng(args.seed)
        choice = choose_object(name, set_name, args.split, args.objects_root, rng)
        base = Scenario()
        base.object = ObjectConfig(set=choice.set, name=choice.name,
                                   root=str(args.objects_root))
        views = [render_view(base, choice, completer, rng, RenderedViewConfig(count=args.views))
                 for _ in range(args.views)]
        info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(true_object_mesh(base.object)))
        mf = mf_sampler.sample(views, args.seed)
        t = time.perf_counter()
        mf_ev = evaluate_grasps(hand, info, mf.X_OH, mf.q_pregrasp, evaluation)
        t_eval = time.perf_counter() - t
        sa = sa_sampler.sample(views, args.seed)
        sa_ev = evaluate_grasps(hand, info, sa.X_OH, sa.q_pregrasp, evaluation)
        row = {"object": name, "set": set_name, "views_ok": sum(v.ok for v in views),
               "mf_grasps": len(mf),
               "mf_sample_refine_s": mf.timings["sample_and_refine"],
               "mf_volume_s": mf.timings.get("volume", 0.0),
               "mf_with_eval_s": mf.timings["sample_and_refine"] + t_eval,
               "sa_s": sa.timings["sample_and_refine"], "sa_grasps": len(sa)}
        row["ratio"] = row["sa_s"] / row["mf_sample_refine_s"]
        (row["mf_eps10"], row["mf_int10"], row["mf_fc"]) = _top(mf_ev)
        (row["sa_eps10"], row["sa_int10"], row["sa_fc"]) = _top(sa_ev)
        if baseline is not None:
            base = baseline.sample(views, args.seed)
            (row["base_eps10"], row["base_int10"], row["base_fc"]) = _top(evaluate_grasps(
                hand, info, base.X_OH, base.q_pregrasp, evaluation))
        rows.append(row)
        print(f"{name:26s} {row['mf_sample_refine_s']:8.3f} {row['mf_with_eval_s']:8.3f} "
              f"{row['sa_s']:8.1f} {row['ratio']:7.0f} {row['mf_eps10']:8.4f} "
              f"{row['sa_eps10']:8.4f} {row['mf_int10']:7.3f} {row['sa_int10']:7.3f}",
              flush=True)
    require_results("bench_multifingan", rows)
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]
           if k not in ("object", "set")}
    print(f"{'median':26s} {med['mf_sample_refine_s']:8.3f} {med['mf_with_eval_s']:8.3f} "
          f"{med['sa_s']:8.1f} {med['ratio']:7.0f} {med['mf_eps10']:8.4f} "
          f"{med['sa_eps10']:8.4f} {med['mf_int10']:7.3f} {med['sa_int10']:7.3f}")
    tests = _table_one(rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                    "checkpoint_epochs": record.get("epochs_run"),
                                    "rows": rows, "median": med, "table_one": tests},
                                   indent=1) + "\n")
    png = _histograms(rows, args.out.with_suffix(".png"))
    print(f"wrote {args.out}" + (f" and {png}" if png else ""))


def _table_one(rows: list[dict]) -> dict:
    """Per set: mean +- std of each source's top-10 epsilon and interpenetration, and the
    one-sided Wilcoxon signed-rank p of MF > SA (epsilon) and MF < SA (interpenetration)."""
    from scipy.stats import wilcoxon
    out = {}
    print(f"{'set':6s} {'n':>3s} {'MF eps':>16s} {'SA eps':>16s} {'p':>7s} "
          f"{'MF int':>14s} {'SA int':>14s} {'p':>7s}")
    for set_name in sorted({r["set"] for r in rows}):
        sub = [r for r in rows if r["set"] == set_name]
        mf_e, sa_e = (np.array([r[k] for r in sub]) for k in ("mf_eps10", "sa_eps10"))
        mf_i, sa_i = (np.array([r[k] for r in sub]) for k in ("mf_int10", "sa_int10"))

        def p_value(x, y, alternative):
            if len(x) < 2 or np.allclose(x, y):
                return None
            return float(wilcoxon(x, y, alternative=alternative).pvalue)

        out[set_name] = {
            "objects": len(sub),
            "mf_eps": [float(mf_e.mean()), float(mf_e.std())],
            "sa_eps": [float(sa_e.mean()), float(sa_e.std())],
            "p_eps_mf_greater": p_value(mf_e, sa_e, "greater"),
            "mf_int": [float(mf_i.mean()), float(mf_i.std())],
            "sa_int": [float(sa_i.mean()), float(sa_i.std())],
            "p_int_mf_less": p_value(mf_i, sa_i, "less")}
        t = out[set_name]
        if "base_eps10" in sub[0]:
            base_e = np.array([r["base_eps10"] for r in sub])
            t["baseline_eps"] = [float(base_e.mean()), float(base_e.std())]
            t["baseline_int"] = [float(np.mean([r["base_int10"] for r in sub])),
                                 float(np.std([r["base_int10"] for r in sub]))]
            t["p_eps_mf_greater_than_baseline"] = p_value(mf_e, base_e, "greater")

        def fmt(pair):
            return f"{pair[0]:.4f} +- {pair[1]:.4f}"

        def pfmt(p):
            return "   n/a" if p is None else f"{p:7.3g}"

        print(f"{set_name:6s} {len(sub):3d} {fmt(t['mf_eps']):>16s} {fmt(t['sa_eps']):>16s} "
              f"{pfmt(t['p_eps_mf_greater'])} {fmt(t['mf_int']):>14s} "
              f"{fmt(t['sa_int']):>14s} {pfmt(t['p_int_mf_less'])}")
        if "baseline_eps" in t:
            print(f"{'':10s} baseline checkpoint: eps {fmt(t['baseline_eps'])}, interpenetration "
                  f"{fmt(t['baseline_int'])}; p(MF eps > baseline) "
                  f"{pfmt(t['p_eps_mf_greater_than_baseline'])}")
    return out


def _histograms(rows: list[dict], path: Path) -> Path | None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator
    except ImportError:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for ax, (key, label) in zip(axes, (("eps10", "top-10 epsilon"),
                                       ("int10", "top-10 interpenetration [cm^3]")),
                                strict=True):
        values = [[r[f"mf_{key}"] for r in rows], [r[f"sa_{key}"] for r in rows]]
        ax.hist(values, bins=10, label=["Multi-FinGAN", "SA"])
        ax.set_xlabel(label)
        ax.set_ylabel("number of objects")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend()
    fig.suptitle(f"Table I per object ({len(rows)} objects): Multi-FinGAN against SA")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


if __name__ == "__main__":
    sys.exit(run_app(main))
