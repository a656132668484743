"""Train Multi-FinGAN on the grasp data and write its checkpoint with a record of the training.

Example (the default CPU model; the data from apps/make_grasp_data.py)::

    python apps/train_multifingan.py --data data/grasps --minutes 110
    python apps/train_multifingan.py --minutes 60 --resume      # go on where it stopped
    python apps/train_multifingan.py --untrained --out data/multifingan/untrained.pt

``--untrained`` writes the same network at its seeded initial weights (no epoch run), with its
contact vertices and one validation, for the benchmark's ``--variant untrained=PATH``: does the
training carry the result? A trained checkpoint's record holds the same epoch-0 validation
(``untrained_validation``).

Ctrl-C or SIGTERM ends the run after the current batch (or the epoch's validation): the unfinished
epoch is dropped, the checkpoint and its record hold the finished ones, exit 130 / 143.

``--resume`` goes on from ``--state`` when it exists (weights, optimisers, data order), else
from the checkpoint ``--out`` (weights, contact vertices, epochs of its record; fresh Adam).

Every epoch: a CSV row of every loss (``--csv``), a validation on the val split's objects
(top-10 epsilon and interpenetration with the project's metrics, force-closure share, the
classifier's F1), the full state (``--state``, not committed) and the half-precision checkpoint
``--out`` with its record ``<out>.json`` and loss curves ``<csv>.png``. Switch a loss off for
the ablation with its weight, e.g. ``--w-contact 0``.
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from grasp_data.errors import GraspDataError
from grasp_data.training_set import load_training_set
from grasp_data.validation import multifingan_validator
from models.multifingan import (
    DEFAULT_CHECKPOINT,
    LossWeights,
    MultiFinGan,
    MultiFinGanConfig,
    MultiFinGanConfigError,
    NetworkConfig,
    TrainingConfig,
    start_untrained,
    train,
)
from trial.cli import run_app, summary
from trial.stop import exit_code, stop_on_signals

_log = logging.getLogger("train_multifingan")


def _parse_args(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--data", type=Path, default=Path("data/grasps"))
    p.add_argument("--train-split", default="train")
    p.add_argument("--val-split", default="val", help="'none' to skip validation")
    p.add_argument("--objects", type=int, default=None, help="use only the first N objects")
    p.add_argument("--out", type=Path, default=DEFAULT_CHECKPOINT)
    p.add_argument("--state", type=Path, default=Path("data/multifingan/train_state.pt"))
    p.add_argument("--csv", type=Path, default=Path("results/multifingan/train_log.csv"))
    p.add_argument("--epochs", type=int, default=TrainingConfig.epochs)
    p.add_argument("--constant-epochs", type=int, default=None,
                   help="epochs at the full learning rate before the linear decay "
                        "(default: half of --epochs)")
    p.add_argument("--batch-size", type=int, default=TrainingConfig.batch_size)
    p.add_argument("--lr", type=float, default=TrainingConfig.learning_rate)
    p.add_argument("--generator-every", type=int, default=TrainingConfig.generator_every,
                   help="the generator steps every N-th batch (the critic and the classifier "
                        "every batch)")
    p.add_argument("--minutes", type=float, default=None, help="wall-time budget of this run")
    p.add_argument("--encoder", choices=("small", "resnet50"), default="small")
    p.add_argument("--val-objects", type=int, default=TrainingConfig.val_objects)
    p.add_argument("--val-grasps", type=int, default=TrainingConfig.val_grasps)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    for name in LossWeights.__dataclass_fields__:
        p.add_argument(f"--w-{name.replace('_', '-')}", type=float,
                       default=getattr(LossWeights(), name), help=f"weight of the {name} loss")
    p.add_argument("--untrained", action="store_true",
                   help="write the network at its initial weights (no training) to --out")
    p.add_argument("--resume", action="store_true",
                   help="go on from --state, or without it from the checkpoint --out (fresh "
                        "optimisers)")
    return p.parse_args(argv)


def _config(args) -> MultiFinGanConfig:
    weights = LossWeights(**{n: getattr(args, f"w_{n}") for n in LossWeights.__dataclass_fields__})
    constant = args.epochs // 2 if args.constant_epochs is None else args.constant_epochs
    training = TrainingConfig(
        epochs=args.epochs, constant_epochs=constant, batch_size=args.batch_size,
        learning_rate=args.lr, generator_every=args.generator_every,
        val_objects=args.val_objects, val_grasps=args.val_grasps,
        seed=args.seed, threads=args.threads,
        time_limit_s=None if args.minutes is None else 60.0 * args.minutes)
    return MultiFinGanConfig(network=NetworkConfig(encoder=args.encoder), losses=weights,
                             training=training)


def _curves(csv_path: Path) -> Path | None:
    try:
        import csv

        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    rows = list(csv.DictReader(csv_path.open()))
    if not rows:
        return None
    keys = [k for k in rows[0] if k not in ("epoch", "lr", "seconds", "val_objects")
            and rows[0][k] not in ("", None)]
    rows_of_plots = int(np.ceil(len(keys) / 4))
    fig, axes = plt.subplots(rows_of_plots, 4, figsize=(16, 3 * rows_of_plots), squeeze=False)
    epochs = [int(r["epoch"]) for r in rows]
    for ax, key in zip(axes.flat, keys, strict=False):
        ax.plot(epochs, [float(r[key]) if r[key] else np.nan for r in rows])
        ax.set_title(key)
        ax.set_xlabel("epoch")
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    fig.suptitle(f"Multi-FinGAN training: {len(rows)} epoch(s), losses on train, metrics on val")
    fig.tight_layout()
    out = csv_path.with_suffix(".png")
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def _data_record(root: Path, split: str, data) -> dict:
    card = root / "README.md"
    return {"root": str(root), "split": split, "objects": len(data.names),
            "views": data.num_views, "grasps": int(len(data.grasp_q)),
            "card_modified": time.strftime("%Y-%m-%d %H:%M:%S",
                                           time.gmtime(card.stat().st_mtime))
            if card.is_file() else None}


def _cell(row: dict, key: str, fmt: str = "{:.4g}") -> str:
    return fmt.format(row[key]) if row.get(key) is not None else ""


def _record_markdown(path: Path, record: dict, curves: Path | None) -> Path:
    """``<out>.md``: how the checkpoint was trained and what its last epochs measured."""
    rows = record["epochs"]
    cfg = record["config"]
    lines = [f"# {path.stem}.pt — how it was trained", "",
             f"Multi-FinGAN of `models.multifingan`, written by `apps/train_multifingan.py`. "
             f"Machine-readable record: `{path.stem}.json` (also inside the checkpoint).", "",
             f"* Command: `{record['command']}`",
             *(["* Runs: " + "; ".join(
                 f"`{r['command']}` to epoch {r['epochs_after']}"
                 + (f" in {r['wall_s'] / 60:.1f} min" if r.get("wall_s") else "")
                 for r in record["runs"])] if len(record.get("runs") or []) > 1 else []),
             f"* Data: {record['train_data']}",
             f"* Validation data: {record['val_data']}",
             f"* Encoder: {cfg['network']['encoder']}; loss weights: {cfg['losses']}",
             f"* Epochs: {record['epochs_run']} of {cfg['training']['epochs']} "
             f"(constant lr for {cfg['training']['constant_epochs']}), batch "
             f"{cfg['training']['batch_size']}, lr {cfg['training']['learning_rate']}",
             f"* Contact vertices: {record['contact_vertices']}; torch {record['torch']}, "
             f"{record['machine']}",
             f"* Curves: `{curves}`" if curves else (
                 "* Curves: none (untrained: no epoch run)" if record.get("untrained")
                 else "* Curves: not written (no matplotlib)"), "",
             "Validation as the trial sees grasps (`grasp_data.validation`; records from before "
             "the table-aware validation have no table-feasible share: table-free validation).", "",
             "| epoch | lr | class | critic | contact [m] | interp | table [m] | val top-10 eps "
             "| val top-10 interp [cm^3] | val FC share | val table-feasible | val class F1 | s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    initial = record.get("untrained_validation")
    if initial:  # epoch 0: the seeded initial weights, before any training
        rows = [{"epoch": "0 (untrained)", **initial}, *rows]
    for r in rows:
        cells = [_cell(r, "lr", "{:.2e}")] + [_cell(r, k) for k in (
            "classification", "critic", "contact", "interpenetration", "table",
            "val_top_epsilon",
            "val_top_interpenetration_cm3", "val_force_closure", "val_table_feasible",
            "val_class_f1")]
        lines.append(f"| {r['epoch']} | " + " | ".join(cells)
                     + f" | {_cell(r, 'seconds', '{:.0f}')} |")
    out = path.with_suffix(".md")
    out.write_text("\n".join(lines) + "\n")
    return out


def main(argv=None) -> int:
    args = _parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        config = _config(args)
        committed = args.out.resolve() == DEFAULT_CHECKPOINT.resolve()
        if args.untrained and (args.resume or committed):
            raise MultiFinGanConfigError("--untrained writes a fresh network: give it an --out "
                                         "other than the committed checkpoint, without --resume")
        if args.resume and not args.state.is_file() and not args.out.is_file():
            raise MultiFinGanConfigError(f"--resume: no training state at {args.state} and no "
                                         f"checkpoint at {args.out} to go on from")
        if not args.resume and not args.untrained and args.state.is_file():
            raise MultiFinGanConfigError(f"{args.state} exists: pass --resume to go on from "
                                         "it, or delete it to start afresh")
        train_set = load_training_set(args.data, args.train_split, args.objects,
                                      config.network.depth_scale)
        val_set = None if args.val_split == "none" else load_training_set(
            args.data, args.val_split, None, config.network.depth_scale)
    except (GraspDataError, MultiFinGanConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    model = MultiFinGan(config)
    start = time.perf_counter()
    if args.untrained:
        validator = None if val_set is None else multifingan_validator(val_set, args.seed)
        record = start_untrained(model, train_set, validator)
        return _write(args, argv, model, record, train_set, val_set, start, curves=False)
    if args.resume and not args.state.is_file():  # a fresh clone: from the checkpoint
        loaded = MultiFinGan.load(args.out)
        model.net.load_state_dict(loaded.net.state_dict())
        model.contact_index, model.record = loaded.contact_index, loaded.record
    args.state.parent.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=None, unit="batch", desc="train")

    def progress(epoch, batch, batches):
        if bar.total != batches:
            bar.reset(total=batches)
        bar.set_description(f"epoch {epoch + 1}/{config.training.epochs}")
        bar.update(1)

    validator = None if val_set is None else multifingan_validator(val_set, args.seed)
    with stop_on_signals() as stop:  # Ctrl-C / SIGTERM: the batch ends, the epoch is dropped
        record = train(model, train_set, validator, args.state, args.csv, args.resume, progress,
                       should_stop=lambda: stop.requested)
    bar.close()
    if stop.requested and not record["epochs"]:
        print(f"stopped by {stop.signal_name} before the first epoch ended: no checkpoint "
              "written", file=sys.stderr)
        return exit_code(stop)
    code = _write(args, argv, model, record, train_set, val_set, start, curves=True)
    if stop.requested:
        print(f"stopped by {stop.signal_name}: the checkpoint holds the {record['epochs_run']} "
              f"finished epochs; go on with --resume", file=sys.stderr)
        return exit_code(stop)
    return code


def _earlier_runs(args) -> list[dict]:
    """The runs a resumed training went on from (the record at ``--out``, if any): each its
    command, the epochs done after it and its wall time [s]."""
    path = args.out.with_suffix(".json")
    if not args.resume or not path.is_file():
        return []
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    return old.get("runs") or [{"command": old.get("command"), "epochs_after":
                                old.get("epochs_run"), "wall_s": old.get("this_run_s")}]


def _write(args, argv, model, record, train_set, val_set, start, curves: bool) -> int:
    """The checkpoint ``--out`` with its record (``.json``, ``.md``) and the loss curves."""
    command = "python " + " ".join(["apps/train_multifingan.py", *sys.argv[1:]]) \
        if argv is None else "apps/train_multifingan.py " + " ".join(argv)
    record.update({"command": command,
                   "runs": [*_earlier_runs(args), {"command": command, "epochs_after":
                                                   record.get("epochs_run"), "wall_s": round(
                                                       time.perf_counter() - start, 1)}],
                   "train_data": _data_record(args.data, args.train_split, train_set),
                   "val_data": None if val_set is None else _data_record(
                       args.data, args.val_split, val_set),
                   "machine": platform.machine(), "this_run_s": time.perf_counter() - start,
                   "contact_vertices": int(len(model.contact_index))})
    model.record = record
    model.save(args.out, record)
    args.out.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n")
    curves = _curves(args.csv) if curves else None
    _record_markdown(args.out, record, curves)
    print(f"checkpoint {args.out} ({args.out.stat().st_size / 1e6:.1f} MB), "
          + ("untrained (initial weights)" if record.get("untrained")
             else f"{record['epochs_run']} epochs in all, log {args.csv}")
          + (f", curves {curves}" if curves else ""))
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main, errors=(GraspDataError,)))
