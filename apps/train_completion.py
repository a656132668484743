"""Train the shape-completion network and write a small checkpoint with its training record.

Example::

    python apps/train_completion.py --train data/completion/train.npz \
        --val data/completion/val.npz --minutes 18 --out models/checkpoints/shape_completion.pt

Each epoch is validated (BCE, IoU at 0.5) and the checkpoint (float16) plus
``<out>.json`` (the record: data, config, epochs, losses, metrics) are rewritten, and the full
training state (float32 weights, Adam) is saved to ``--state`` (default
``data/completion/train_state.pt``, not committed). Training stops when the validation loss has
been flat for ``--patience`` epochs (converged), at ``--epochs`` or at ``--minutes``.

``--resume`` goes on from ``--state`` when it exists (weights and Adam), else from the
float16 checkpoint ``--out`` (weights; a fresh Adam), keeping the epochs of its record::

    python apps/train_completion.py --minutes 50 --resume
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import platform
import sys
import time
from pathlib import Path

import torch
from tqdm import tqdm

from models.shape_completion import (
    CompletionNetConfig,
    EpochStats,
    TrainConfig,
    TrainStart,
    VoxelGridConfig,
    converged,
    load_samples,
    save_checkpoint,
    train,
)
from models.shape_completion.checkpoint import DEFAULT_CHECKPOINT, load_checkpoint
from models.shape_completion.network import CompletionNet
from trial.cli import run_app, summary

_log = logging.getLogger("train_completion")


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--train", type=Path, default=Path("data/completion/train.npz"))
    parser.add_argument("--val", type=Path, default=Path("data/completion/val.npz"))
    parser.add_argument("--out", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--epochs", type=int, default=50)
    parser.add_argument("--minutes", type=float, default=18.0, help="wall-time budget")
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--encoder", default="64,128,256", help="encoder channels")
    parser.add_argument("--decoder", default="64,32,16", help="decoder channels")
    parser.add_argument("--bottleneck", type=int, default=128)
    parser.add_argument("--pos-weight", type=float, default=1.0, help="BCE weight of occupied")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--patience", type=int, default=5,
                        help="epochs of flat validation loss that count as converged")
    parser.add_argument("--state", type=Path, default=Path("data/completion/train_state.pt"),
                        help="full training state, rewritten every epoch")
    parser.add_argument("--resume", action="store_true",
                        help="go on from --state (or from the checkpoint --out)")
    return parser.parse_args(argv)


def _resume(args, record: dict):
    """(TrainStart, record) to go on from, or (None, record) to start afresh."""
    if not args.resume:
        return None, record
    if args.state.is_file():
        blob = torch.load(args.state, map_location="cpu", weights_only=False)
        net = CompletionNet(CompletionNetConfig(**blob["net"]), blob["resolution"])
        net.load_state_dict(blob["state_dict"])
        old = blob["record"]
        optimizer = blob["optimizer"]
    elif args.out.is_file():
        net, _, old = load_checkpoint(args.out)
        optimizer = None
    else:
        raise SystemExit(f"--resume: neither {args.state} nor {args.out} exists")
    history = [EpochStats(**e) for e in old.get("epochs", [])]
    record["epochs"] = old.get("epochs", [])
    record["resumed"] = [*old.get("resumed", []), {"at_epoch": len(history),
                                                   "from": "state" if optimizer else "checkpoint"}]
    record["train_seconds_before"] = old.get("train_seconds", 0.0) + old.get(
        "train_seconds_before", 0.0)
    _log.info("resuming after epoch %d (%s)", len(history), record["resumed"][-1]["from"])
    return TrainStart(net.train(), optimizer, history), record


def _channels(text: str) -> tuple[int, int, int]:
    values = tuple(int(v) for v in text.split(","))
    if len(values) != 3:
        raise SystemExit(f"expected three comma-separated channel counts, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    train_set, val_set = load_samples(args.train), load_samples(args.val)
    net_cfg = CompletionNetConfig(_channels(args.encoder), _channels(args.decoder),
                                  args.bottleneck)
    config = TrainConfig(net=net_cfg, epochs=args.epochs, batch_size=args.batch_size,
                         learning_rate=args.lr, pos_weight=args.pos_weight,
                         time_limit=60.0 * args.minutes, seed=args.seed,
                         patience=args.patience)
    grid = VoxelGridConfig(resolution=int(train_set["resolution"]),
                           edge=float(train_set["edge"]))
    record = {"command": " ".join(["apps/train_completion.py", *(argv or sys.argv[1:])]),
              "train_data": {"file": str(args.train), "samples": len(train_set["inputs"]),
                             "objects": len(train_set["object_names"])},
              "val_data": {"file": str(args.val), "samples": len(val_set["inputs"]),
                           "objects": len(val_set["object_names"])},
              "config": dataclasses.asdict(config), "torch": str(torch.__version__),
              "machine": platform.processor() or platform.machine(), "epochs": []}
    start_from, record = _resume(args, record)
    done = len(start_from.history) if start_from else 0
    bar = tqdm(total=max(0, config.epochs - done) * len(train_set["inputs"]), desc="samples",
               unit="sample")
    start = time.time()

    def progress(n: int, loss: float) -> None:
        bar.update(n)
        bar.set_postfix(bce=f"{loss:.4f}")

    def on_epoch(net, stats, optimizer) -> None:
        record["epochs"].append(dataclasses.asdict(stats))
        record["train_seconds"] = time.time() - start
        history = [EpochStats(**e) for e in record["epochs"]]
        record["converged"] = converged(history, config)
        save_checkpoint(args.out, net, grid, record)
        args.out.with_suffix(".json").write_text(json.dumps(record, indent=1))
        args.state.parent.mkdir(parents=True, exist_ok=True)
        torch.save({"state_dict": net.state_dict(), "optimizer": optimizer.state_dict(),
                    "net": dataclasses.asdict(net.config), "resolution": grid.resolution,
                    "record": record}, args.state)

    train((train_set["inputs"], train_set["targets"]), (val_set["inputs"], val_set["targets"]),
          config, progress, on_epoch, start_from)
    bar.close()
    _log.info("checkpoint %s (%.1f MB)", args.out, args.out.stat().st_size / 1e6)
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
