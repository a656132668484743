"""Train the shape-completion network and write a small checkpoint with its training record.

Example::

    python apps/train_completion.py --train data/completion/train.npz \
        --val data/completion/val.npz --minutes 18 --out models/checkpoints/shape_completion.pt

Each epoch is validated (BCE, IoU at 0.5) and the checkpoint (float16) plus
``<out>.json`` (the record: data, config, epochs, losses, metrics) are rewritten.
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
    TrainConfig,
    VoxelGridConfig,
    load_samples,
    save_checkpoint,
    train,
)
from models.shape_completion.checkpoint import DEFAULT_CHECKPOINT

_log = logging.getLogger("train_completion")


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    return parser.parse_args(argv)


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
                         time_limit=60.0 * args.minutes, seed=args.seed)
    grid = VoxelGridConfig(resolution=int(train_set["resolution"]),
                           edge=float(train_set["edge"]))
    record = {"command": " ".join(["apps/train_completion.py", *(argv or sys.argv[1:])]),
              "train_data": {"file": str(args.train), "samples": len(train_set["inputs"]),
                             "objects": len(train_set["object_names"])},
              "val_data": {"file": str(args.val), "samples": len(val_set["inputs"]),
                           "objects": len(val_set["object_names"])},
              "config": dataclasses.asdict(config), "torch": str(torch.__version__),
              "machine": platform.processor() or platform.machine(), "epochs": []}
    bar = tqdm(total=config.epochs * len(train_set["inputs"]), desc="samples", unit="sample")
    start = time.time()

    def progress(n: int, loss: float) -> None:
        bar.update(n)
        bar.set_postfix(bce=f"{loss:.4f}")

    def on_epoch(net, stats) -> None:
        record["epochs"].append(dataclasses.asdict(stats))
        record["train_seconds"] = time.time() - start
        save_checkpoint(args.out, net, grid, record)
        args.out.with_suffix(".json").write_text(json.dumps(record, indent=1))

    train((train_set["inputs"], train_set["targets"]), (val_set["inputs"], val_set["targets"]),
          config, progress, on_epoch)
    bar.close()
    _log.info("checkpoint %s (%.1f MB)", args.out, args.out.stat().st_size / 1e6)
    return 0


if __name__ == "__main__":
    sys.exit(main())
