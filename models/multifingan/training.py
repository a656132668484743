"""Training Multi-FinGAN (``train``), resumable from its state file, with a CSV row of every
loss per epoch and a validation of each epoch by a ``Validator`` (the app passes
``grasp_data.validation``'s: the project's grasp metrics on held-out objects)."""

from __future__ import annotations

import csv
import logging
import time
from collections.abc import Callable
from pathlib import Path

import torch

from models.kinematics import axis_angle_to_matrix
from models.multifingan.config import MultiFinGanConfig
from models.multifingan.data import TrainingSet
from models.multifingan.losses import (
    contact_loss,
    contact_vertices,
    gradient_penalty,
    interpenetration_loss,
    orientation_loss,
    table_loss,
)
from models.multifingan.model import MultiFinGan
from models.multifingan.network import Discriminator

__all__ = ["CSV_FIELDS", "Validator", "compute_contact_vertices", "generator_terms",
           "start_untrained", "train"]

_log = logging.getLogger(__name__)

CSV_FIELDS = ("epoch", "lr", "classification", "adversarial_g", "critic", "gradient_penalty",
              "contact", "interpenetration", "orientation", "table", "val_top_epsilon",
              "val_top_interpenetration_cm3", "val_force_closure", "val_class_f1",
              "val_table_feasible", "seconds")


def compute_contact_vertices(model: MultiFinGan, data: TrainingSet, near: float,
                             fraction: float, grasps: int = 2000, seed: int = 0) -> torch.Tensor:
    """Hand vertices within ``near`` of the object in >= ``fraction`` of (up to ``grasps``
    random) training grasps, at their stored closed postures."""
    g = torch.Generator().manual_seed(seed)
    rows = torch.randperm(len(data.grasp_q), generator=g)[:grasps]
    obj = torch.searchsorted(data.grasp_start, rows, right=True) - 1
    distances = []
    with torch.no_grad():
        for chunk in torch.split(torch.arange(len(rows)), 200):
            X = data.grasp_X_OH[rows[chunk]].float()
            hand = model.kinematics(data.grasp_q[rows[chunk]].float(), X[:, :3, 3], X[:, :3, :3])
            distances.append(data.volumes.distance(hand.points.contiguous(), obj[chunk]))
    index = contact_vertices(torch.cat(distances), near, fraction)
    _log.info("contact vertices: %d of %d hand samples", len(index), model.kinematics.num_points)
    return index


def _class_pos_weight(data: TrainingSet) -> torch.Tensor:
    positive = data.class_vector.float().sum(0).clamp(min=1.0)
    return ((len(data.class_vector) - positive) / positive).clamp(0.5, 20.0)


def _view_batch(data: TrainingSet, views: torch.Tensor, g: torch.Generator, noise: float):
    grasps = data.sample_grasps(views, g)
    X_VO = torch.linalg.inv(data.X_OV[views])
    X_VH = X_VO @ data.grasp_X_OH[grasps]
    R_gt, T_gt = X_VH[:, :3, :3].float(), X_VH[:, :3, 3].float()
    spread_gt = data.grasp_q[grasps, 0].float()
    R0 = axis_angle_to_matrix(noise * torch.randn(len(views), 3, generator=g)) @ R_gt
    return grasps, R_gt, T_gt, spread_gt, R0


def _lr_factor(config: MultiFinGanConfig, epoch: int) -> float:
    t = config.training
    if epoch < t.constant_epochs:
        return 1.0
    # Decay epochs constant .. epochs-1 step down linearly towards 0 (the last one above it).
    return (t.epochs - epoch) / (t.epochs - t.constant_epochs + 1)


Validator = Callable[[MultiFinGan], dict]
"""Scores the model after each epoch (``grasp_data.validation.multifingan_validator``: the
project's grasp metrics on held-out objects); its dict joins the epoch's CSV row."""


def generator_terms(model: MultiFinGan, data: TrainingSet, views: torch.Tensor,
                    feature: torch.Tensor, grasp_class: torch.Tensor, R0: torch.Tensor,
                    centre: torch.Tensor, extent: torch.Tensor, area: torch.Tensor
                    ) -> dict[str, torch.Tensor]:
    """The generator's loss terms on a batch of views (unweighted means): generate, refine the
    fingers onto each view's object (and, where the set has the views' tables, stop them on the
    table as the trial's refinement does), pose the refined hand and score it; ``table`` is 0
    without tables."""
    net = model.net
    obj = data.view_object[views]
    R, T, spread = net.generator(feature, grasp_class, R0, centre, extent)
    X_OV = data.X_OV[views].float()
    table_O = None if data.table_O is None else data.table_O[views].float()
    q0 = torch.zeros(len(views), 7)
    q0[:, 0] = spread
    q = model.refinement(q0, R, T, data.volumes, obj, X_OV, table_O)
    hand = model.kinematics(q, T, R)
    points = hand.points @ X_OV[:, :3, :3].transpose(1, 2) + X_OV[:, None, :3, 3]
    d = data.volumes.distance(points, obj)
    scale = model.config.network.critic_translation_scale
    below = torch.zeros((), dtype=points.dtype) if table_O is None else \
        table_loss(points, table_O, model.config.training.table_margin).mean()
    return {"adversarial_g": -net.discriminator(
                Discriminator.features(R, T, spread, scale)).mean(),
            "contact": contact_loss(d, model.contact_index,
                                    model.config.training.contact_dead_zone).mean(),
            "interpenetration": interpenetration_loss(d, area).mean(),
            "orientation": orientation_loss(R, T, torch.zeros_like(T)).mean(),
            "table": below}


def train(model: MultiFinGan, data: TrainingSet, validator: Validator | None, state_path: Path,
          csv_path: Path, resume: bool = False, progress=None,
          should_stop: Callable[[], bool] | None = None) -> dict:
    """Train for ``config.training.epochs`` (or until ``time_limit_s``); the state file holds
    everything to go on (``resume``; without one, ``resume`` goes on from a model loaded from
    a checkpoint, with fresh optimisers); ``validator`` scores each epoch. ``should_stop`` is
    read after every batch: when it returns True the unfinished epoch is dropped (the weights
    go back to the state file's last finished epoch) and the record says ``stopped``. Returns
    the record: config, epochs run, per-epoch rows."""
    config = model.config
    t = config.training
    torch.set_num_threads(t.threads)
    net = model.net
    g_params = [*net.encoder.parameters(), *net.classifier.parameters(),
                *net.generator.parameters()]
    opt_g = torch.optim.Adam(g_params, lr=t.learning_rate, betas=t.betas)
    opt_d = torch.optim.Adam(net.discriminator.parameters(), lr=t.learning_rate, betas=t.betas)
    rows: list[dict] = []
    epoch0 = 0
    gen = torch.Generator().manual_seed(t.seed)
    if resume and state_path.is_file():
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        net.load_state_dict(state["net"])
        opt_g.load_state_dict(state["opt_g"])
        opt_d.load_state_dict(state["opt_d"])
        model.contact_index = state["contact_index"]
        rows, epoch0 = state["rows"], state["epoch"]
        model.record["untrained_validation"] = state.get("untrained_validation")
        gen.set_state(state["generator"])
        _log.info("resumed at epoch %d from %s", epoch0, state_path)
    elif resume and model.record.get("epochs"):
        # No state (e.g. a fresh clone): go on from the checkpoint's weights, contact vertices
        # and epoch count; the optimisers start afresh.
        rows = list(model.record["epochs"])
        epoch0 = len(rows)
        gen.manual_seed(t.seed + epoch0)
        _log.info("no training state at %s: going on from the checkpoint's %d epochs with "
                  "fresh optimisers", state_path, epoch0)
    else:
        start_untrained(model, data, validator)
    pos_weight = _class_pos_weight(data)
    area = model.kinematics.point_area.float()
    w = config.losses
    started = time.perf_counter()
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    stopped = False
    for epoch in range(epoch0, t.epochs):
        if t.time_limit_s is not None and time.perf_counter() - started > t.time_limit_s:
            _log.info("time limit reached before epoch %d", epoch + 1)
            break
        factor = _lr_factor(config, epoch)
        for opt in (opt_g, opt_d):
            for group in opt.param_groups:
                group["lr"] = t.learning_rate * factor
        net.train()
        epoch_start = time.perf_counter()
        means = _Means()
        add = means.add

        order = torch.randperm(data.num_views, generator=gen)
        batches = [order[i:i + t.batch_size] for i in range(0, len(order), t.batch_size)
                   if len(order[i:i + t.batch_size]) >= 2]
        for b, views in enumerate(batches):
            obj = data.view_object[views]
            grasps, R_gt, T_gt, spread_gt, R0 = _view_batch(data, views, gen,
                                                            config.network.rotation_noise)
            grasp_class = data.grasp_class[grasps]  # the class of the paired real grasp
            images = data.images[views].float()
            centre, extent = data.centre_C[views].float(), data.extent[views].float()
            generator_step = (b % t.generator_every) == 0
            # critic
            feature = net.encoder(images)
            with torch.no_grad():
                R_f, T_f, s_f = net.generator(feature.detach(), grasp_class, R0, centre, extent)
            scale = config.network.critic_translation_scale
            real = Discriminator.features(R_gt, T_gt, spread_gt, scale)
            fake = Discriminator.features(R_f, T_f, s_f, scale)
            if w.adversarial > 0:
                critic = net.discriminator(fake).mean() - net.discriminator(real).mean()
                gp = gradient_penalty(net.discriminator, real, fake, gen)
                opt_d.zero_grad()
                (critic + w.gradient_penalty * gp).backward()
                opt_d.step()
                add("critic", critic.item())
                add("gradient_penalty", gp.item())
            # classifier every batch, generator every n-th
            logits = net.classifier(feature)
            loss = w.classification * torch.nn.functional.binary_cross_entropy_with_logits(
                logits, data.class_vector[obj].float(), pos_weight=pos_weight)
            add("classification", loss.item() / max(w.classification, 1e-12))
            if generator_step:
                terms = generator_terms(model, data, views, feature, grasp_class, R0, centre,
                                        extent, area)
                weights = {"adversarial_g": w.adversarial, "contact": w.contact,
                           "interpenetration": w.interpenetration,
                           "orientation": w.orientation, "table": w.table}
                for name, value in terms.items():
                    add(name, value.item())
                    if weights[name] > 0:
                        loss = loss + weights[name] * value
            opt_g.zero_grad()
            loss.backward()
            opt_g.step()
            if progress is not None:
                progress(epoch, b, len(batches))
            if should_stop is not None and should_stop():
                stopped = True
                break
        if stopped:
            _log.info("stopped in epoch %d: its batches are dropped", epoch + 1)
            if state_path.is_file():
                state = torch.load(state_path, map_location="cpu", weights_only=False)
                net.load_state_dict(state["net"])
            break
        row = {"epoch": epoch + 1, "lr": t.learning_rate * factor,
               **means.values()}
        if validator is not None:
            row.update(validator(model))
        row["seconds"] = time.perf_counter() - epoch_start
        rows.append(row)
        _log.info("epoch %d: %s", epoch + 1, {k: round(v, 5) if isinstance(v, float) else v
                                              for k, v in row.items()})
        _write_csv(csv_path, rows)
        tmp = state_path.with_suffix(".tmp")
        torch.save({"net": net.state_dict(), "opt_g": opt_g.state_dict(),
                    "opt_d": opt_d.state_dict(), "contact_index": model.contact_index,
                    "rows": rows, "epoch": epoch + 1, "generator": gen.get_state(),
                    "config": config.to_dict(),
                    "untrained_validation": model.record.get("untrained_validation")}, tmp)
        tmp.replace(state_path)
    return {"config": config.to_dict(), "epochs": rows, "epochs_run": len(rows),
            "untrained_validation": model.record.get("untrained_validation"),
            "stopped": stopped, "torch": torch.__version__}


def start_untrained(model: MultiFinGan, data: TrainingSet, validator: Validator | None) -> dict:
    """Prepare a fresh model for training on ``data``: its contact vertices; and score its
    initial weights (the seeded initialisation) with ``validator``, the epoch-0 row that the
    trained epochs are compared with (``model.record["untrained_validation"]``). Returns the
    record of the untrained model."""
    t = model.config.training
    torch.set_num_threads(t.threads)
    model.contact_index = compute_contact_vertices(model, data, t.contact_distance,
                                                   t.contact_fraction, seed=t.seed)
    initial = None
    if validator is not None:
        model.net.eval()
        initial = validator(model)
        _log.info("untrained: %s", {k: round(v, 5) if isinstance(v, float) else v
                                    for k, v in initial.items()})
    model.record = {**model.record, "untrained_validation": initial}
    return {"config": model.config.to_dict(), "epochs": [], "epochs_run": 0,
            "untrained": True, "untrained_validation": initial, "torch": torch.__version__}


class _Means:
    """Running means of named losses over an epoch."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def add(self, name: str, value: float) -> None:
        self.sums[name] = self.sums.get(name, 0.0) + float(value)
        self.counts[name] = self.counts.get(name, 0) + 1

    def values(self) -> dict[str, float]:
        return {k: self.sums[k] / self.counts[k] for k in self.sums}


def _write_csv(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=[*CSV_FIELDS, "val_objects"],
                                extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in row.items()})
    tmp.replace(path)

