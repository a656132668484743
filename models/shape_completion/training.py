"""Training loop of the completion network: BCE on voxels, Adam, time-bounded epochs, resumable
(from a :class:`TrainStart`), stopped when the validation loss has been flat for ``patience``
epochs (converged) or at the epoch or time limit."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from models.shape_completion.config import CompletionNetConfig
from models.shape_completion.errors import CompletionInputError
from models.shape_completion.network import CompletionNet

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    net: CompletionNetConfig = field(default_factory=CompletionNetConfig)
    epochs: int = 20
    batch_size: int = 16
    learning_rate: float = 1e-3
    """Adam step size."""
    pos_weight: float = 1.0
    """BCE weight of occupied voxels."""
    time_limit: float = 1200.0
    """Stop after the epoch that crosses this wall time [s]."""
    flip_x: bool = True
    """Augment by mirroring the grid's x axis (left-right in the image: same camera geometry)."""
    seed: int = 0
    threads: int = 2
    patience: int = 5
    """Stop when the best validation loss has not improved by more than ``min_improvement``
    (relative) for this many epochs: converged."""
    min_improvement: float = 0.005


@dataclass
class TrainStart:
    """Where a resumed training starts: the network, Adam's state (None: a fresh Adam, e.g.
    from a float16 checkpoint) and the epochs already run."""

    net: CompletionNet
    optimizer_state: dict | None = None
    history: list = field(default_factory=list)


def converged(history: list, config: TrainConfig) -> bool:
    """Whether the validation loss has been flat (no relative improvement above
    ``config.min_improvement`` over the best before) for the last ``config.patience``
    epochs."""
    if len(history) <= config.patience:
        return False
    losses = [h.val_loss for h in history]
    best_before = min(losses[:-config.patience])
    return min(losses[-config.patience:]) > best_before * (1.0 - config.min_improvement)


@dataclass
class EpochStats:
    epoch: int
    train_loss: float
    val_loss: float
    val_iou: float
    seconds: float


def batch_iou(logits: torch.Tensor, targets: torch.Tensor, threshold: float = 0.5) -> float:
    """Mean per-sample IoU of ``sigmoid(logits) > threshold`` against boolean targets."""
    pred, truth = torch.sigmoid(logits) > threshold, targets > 0.5
    inter = (pred & truth).flatten(1).sum(1).float()
    union = (pred | truth).flatten(1).sum(1).float().clamp(min=1.0)
    return float((inter / union).mean())


def _tensor(grids: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(grids.astype(np.float32)).unsqueeze(1)


def evaluate(net: CompletionNet, inputs: np.ndarray, targets: np.ndarray,
             batch_size: int = 32) -> tuple[float, float]:
    """(mean BCE, mean IoU) of the network (eval mode) on boolean N x R^3 grids."""
    net.eval()
    loss_fn, losses, ious = nn.BCEWithLogitsLoss(), [], []
    with torch.no_grad():
        for s in range(0, len(inputs), batch_size):
            x, y = _tensor(inputs[s:s + batch_size]), _tensor(targets[s:s + batch_size])
            logits = net(x)
            losses.append(float(loss_fn(logits, y)) * len(x))
            ious.append(batch_iou(logits, y) * len(x))
    return sum(losses) / len(inputs), sum(ious) / len(inputs)


def _epoch(net, optimizer, loss_fn, inputs, targets, rng, config, progress) -> float:
    net.train()
    order, total = rng.permutation(len(inputs)), 0.0
    for s in range(0, len(order), config.batch_size):
        idx = np.sort(order[s:s + config.batch_size])
        x, y = _tensor(inputs[idx]), _tensor(targets[idx])
        if config.flip_x and rng.random() < 0.5:
            x, y = x.flip(2), y.flip(2)
        loss = loss_fn(net(x), y)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        total += loss.item() * len(idx)
        progress(len(idx), loss.item())
    return total / len(inputs)


def train(train_data: tuple[np.ndarray, np.ndarray], val_data: tuple[np.ndarray, np.ndarray],
          config: TrainConfig = TrainConfig(),
          progress: Callable[[int, float], None] = lambda n, loss: None,
          on_epoch: Callable[..., None] = lambda net, stats, optimizer: None,
          start: TrainStart | None = None) -> tuple[CompletionNet, list[EpochStats]]:
    """Train on boolean (inputs, targets) N x R^3, from scratch or from ``start`` (epochs go on
    from its history); returns the net and the whole history. ``on_epoch(net, stats,
    optimizer)`` runs after every epoch (checkpointing)."""
    inputs, targets = train_data
    if inputs.shape != targets.shape or inputs.ndim != 4 or len(inputs) == 0:
        raise CompletionInputError(f"need matching N x R^3 grids, got {inputs.shape}, "
                                   f"{targets.shape}")
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    history = list(start.history) if start is not None else []
    rng = np.random.default_rng([config.seed, len(history)])
    net = start.net if start is not None else CompletionNet(config.net, inputs.shape[1])
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    if start is not None and start.optimizer_state is not None:
        optimizer.load_state_dict(start.optimizer_state)
    loss_fn = nn.BCEWithLogitsLoss(pos_weight=torch.tensor(config.pos_weight))
    began = time.time()
    for epoch in range(len(history) + 1, config.epochs + 1):
        t0 = time.time()
        train_loss = _epoch(net, optimizer, loss_fn, inputs, targets, rng, config, progress)
        val_loss, val_iou = evaluate(net, *val_data)
        stats = EpochStats(epoch, train_loss, val_loss, val_iou, time.time() - t0)
        history.append(stats)
        _log.info("epoch %d: train BCE %.4f, val BCE %.4f, val IoU %.3f (%.0f s)", epoch,
                  train_loss, val_loss, val_iou, stats.seconds)
        on_epoch(net, stats, optimizer)
        if converged(history, config):
            _log.info("converged after epoch %d: validation loss flat for %d epochs", epoch,
                      config.patience)
            break
        if time.time() - began > config.time_limit:
            _log.info("time limit %.0f s reached after epoch %d", config.time_limit, epoch)
            break
    return net, history
