"""``MultiFinGan``: the trained networks with the kinematics and refinement layers, sampling
grasps for views of one object; and its checkpoint (half-precision weights, the config, the
contact vertices and the training record)."""

from __future__ import annotations

import logging
import math
import pickle
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from cell.barrett import opened_posture
from cell.paths import REPO_ROOT
from models.errors import ModelsError, ModelsStopped, first_line
from models.kinematics import BarrettKinematics, HandKinematicsConfig
from models.multifingan.config import MultiFinGanConfig, SamplingConfig
from models.multifingan.network import NUM_CLASSES, MultiFinGanNet
from models.multifingan.refinement import FingerRefinement
from models.multifingan.volumes import SdfVolumes

__all__ = ["DEFAULT_CHECKPOINT", "MultiFinGan", "MultiFinGanCheckpointError", "SampledGrasps",
           "sphere_rotations"]

_log = logging.getLogger(__name__)

DEFAULT_CHECKPOINT = REPO_ROOT / "models" / "checkpoints" / "multifingan.pt"


class MultiFinGanCheckpointError(ModelsError):
    """A Multi-FinGAN checkpoint is missing or unreadable."""


def sphere_rotations(n: int, rng: np.random.Generator, up: np.ndarray | None = None,
                     cone_deg: float = 180.0) -> np.ndarray:
    """n rotations (n x 3 x 3) whose approach axes z point at the origin from n directions
    spread evenly (a Fibonacci lattice, area-uniform) over the cap of directions within
    ``cone_deg`` of ``up`` (3; None or 180 deg: the whole sphere), each with a random roll."""
    i = np.arange(n) + 0.5
    lowest = math.cos(math.radians(min(max(float(cone_deg), 0.0), 180.0)))
    height = 1.0 - (1.0 - lowest) * i / n  # cos of the angle from the pole, area-uniform
    azimuth = math.pi * (1.0 + 5.0 ** 0.5) * i
    ring = np.sqrt(np.clip(1.0 - height ** 2, 0.0, None))
    local = np.stack([ring * np.cos(azimuth), ring * np.sin(azimuth), height], axis=1)
    direction = local if up is None else local @ _pole_frame(np.asarray(up, float)).T
    z = -direction
    helper = np.where(np.abs(z[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    roll = rng.uniform(0.0, 2.0 * math.pi, n)[:, None]
    x, y = np.cos(roll) * x + np.sin(roll) * y, -np.sin(roll) * x + np.cos(roll) * y
    return np.stack([x, y, z], axis=2)


def _pole_frame(up: np.ndarray) -> np.ndarray:
    """A rotation (3 x 3) whose third column is the unit vector along ``up``."""
    norm = float(np.linalg.norm(up))
    if up.shape != (3,) or not np.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"up must be a finite non-zero 3-vector, got {up}")
    w = up / norm
    helper = np.array([1.0, 0.0, 0.0]) if abs(w[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, w)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(w, u), w], axis=1)


class SampledGrasps:
    """Grasps of one object in the volume's frame O: X_OH (N x 4 x 4), refined joints q
    (N x 7), pre-grasp joints (N x 7: refined, opened by ``SamplingConfig.pregrasp_gap``),
    class, view index, the class probabilities per view and timings [s]."""

    def __init__(self, X_OH, q, q_pregrasp, grasp_class, view, class_probability, timings):
        self.X_OH, self.q, self.q_pregrasp = X_OH, q, q_pregrasp
        self.grasp_class, self.view = grasp_class, view
        self.class_probability, self.timings = class_probability, timings

    def __len__(self) -> int:
        return len(self.X_OH)


class MultiFinGan:
    def __init__(self, config: MultiFinGanConfig | None = None,
                 net: MultiFinGanNet | None = None, contact_index: torch.Tensor | None = None,
                 record: dict | None = None) -> None:
        self.config = config or MultiFinGanConfig()
        if net is None:  # initial weights from the training seed, whatever ran before
            with torch.random.fork_rng():
                torch.manual_seed(self.config.training.seed)
                net = MultiFinGanNet(self.config.network)
        self.net = net
        self.kinematics = BarrettKinematics.from_sdf(
            config=HandKinematicsConfig(check_inputs=False)).float()
        self.refinement = FingerRefinement(self.kinematics, self.config.refinement)
        self.contact_index = contact_index if contact_index is not None else \
            torch.zeros(0, dtype=torch.long)
        self.record = record or {}

    # -- checkpoint -------------------------------------------------------------------------
    def save(self, path: str | Path, record: dict | None = None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        state = {k: (v.half() if v.is_floating_point() else v)
                 for k, v in self.net.state_dict().items()}
        tmp = path.with_suffix(path.suffix + ".tmp")
        torch.save({"config": self.config.to_dict(), "state": state,
                    "contact_index": self.contact_index, "record": record or self.record}, tmp)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path = DEFAULT_CHECKPOINT) -> MultiFinGan:
        path = Path(path)
        if not path.is_file():
            other = "" if path.resolve() != DEFAULT_CHECKPOINT.resolve() else \
                " or pass --checkpoint"
            raise MultiFinGanCheckpointError(
                f"no Multi-FinGAN checkpoint at {path}; train one with "
                f"apps/train_multifingan.py{other}")
        try:
            data = torch.load(path, map_location="cpu", weights_only=False)
            config = MultiFinGanConfig.from_dict(data["config"])
            net = MultiFinGanNet(config.network)
            net.load_state_dict({k: v.float() if v.is_floating_point() else v
                                 for k, v in data["state"].items()})
        except (OSError, KeyError, RuntimeError, TypeError, ValueError, EOFError,
                pickle.UnpicklingError) as exc:
            raise MultiFinGanCheckpointError(f"{path} is not a readable Multi-FinGAN "
                                             f"checkpoint ({first_line(exc)})") from exc
        net.eval()
        return cls(config, net, data["contact_index"], data.get("record", {}))

    # -- sampling -----------------------------------------------------------------------------
    @torch.no_grad()
    def sample(self, images: np.ndarray, centre_C: np.ndarray, extent: np.ndarray,
               X_OV: np.ndarray, volumes: SdfVolumes, per_view: int,
               rng: np.random.Generator, up_V: np.ndarray | None = None,
               sampling: SamplingConfig = SamplingConfig(),
               table_O: np.ndarray | None = None,
               should_stop: Callable[[], bool] | None = None) -> SampledGrasps:
        """``per_view`` grasps for each of n views of one object: images n x 5 x S x S
        (``prepare_image``), centre_C n x 3, extent n x 3, X_OV n x 4 x 4 (view frame -> the
        volume's object frame O), volumes: the object's SDF volume in O (one object). Each
        grasp's class is drawn uniformly among the classes the classifier gives > 0.5 for its
        view (all 7 when none); its initial rotation is one of ``per_view`` evenly spread
        approach directions with a random roll: over the whole sphere, or with ``up_V`` (n x 3,
        the table's up direction in each view's frame V) over the cap of
        ``sampling.approach_cone_deg`` about it. ``table_O`` (4: normal, offset in O, or None):
        the refinement stops the fingers on the table as on the object. Pre-grasp postures: the
        refined ones opened by ``sampling.pregrasp_gap`` (``SamplingConfig``). ``should_stop``
        (None: never) is read before the networks run and between the refinement's chunks of
        ``sampling.refine_chunk`` grasps: when it returns True, :class:`ModelsStopped`."""
        if should_stop is not None and should_stop():
            raise ModelsStopped("Multi-FinGAN sampling stopped")
        self.net.eval()
        start = time.perf_counter()
        n_views = len(images)
        feature = self.net.encoder(torch.as_tensor(np.asarray(images), dtype=torch.float32))
        probability = torch.sigmoid(self.net.classifier(feature)).numpy()
        t_encode = time.perf_counter() - start
        view = np.repeat(np.arange(n_views), per_view)
        classes = np.empty(len(view), dtype=np.int64)
        for v in range(n_views):
            allowed = np.flatnonzero(probability[v] > 0.5)
            allowed = allowed if len(allowed) else np.arange(NUM_CLASSES)
            classes[view == v] = rng.choice(allowed, per_view)
        ups = [None] * n_views if up_V is None else list(np.asarray(up_V, float).reshape(-1, 3))
        if len(ups) != n_views:
            raise ValueError(f"up_V needs one direction per view ({n_views}), got {len(ups)}")
        R0 = np.concatenate([sphere_rotations(per_view, rng, up, sampling.approach_cone_deg)
                             for up in ups])
        v_t = torch.as_tensor(view)
        R, T, spread = self.net.generator(
            feature[v_t], torch.as_tensor(classes), torch.as_tensor(R0, dtype=torch.float32),
            torch.as_tensor(np.array(centre_C), dtype=torch.float32)[v_t],
            torch.as_tensor(np.array(extent), dtype=torch.float32)[v_t])
        t_generate = time.perf_counter() - start - t_encode
        X_OV_t = torch.as_tensor(np.asarray(X_OV), dtype=torch.float32)[v_t]
        q0 = torch.zeros(len(view), 7)
        q0[:, 0] = spread
        table = None if table_O is None else \
            torch.as_tensor(np.asarray(table_O, float).reshape(1, 4),
                            dtype=torch.float32).repeat(len(view), 1)
        q = self.refinement(q0, R, T, volumes, None, X_OV_t, table, sampling.refine_chunk,
                            should_stop)
        t_refine = time.perf_counter() - start - t_encode - t_generate
        X_VH = torch.eye(4).repeat(len(view), 1, 1)
        X_VH[:, :3, :3], X_VH[:, :3, 3] = R, T
        X_OH = (X_OV_t @ X_VH).double().numpy()
        q = q.double().numpy()
        pre = np.array([opened_posture(row, sampling.pregrasp_gap) for row in q])
        timings = {"encode": t_encode, "generate": t_generate, "refine": t_refine,
                   "total": time.perf_counter() - start}
        return SampledGrasps(X_OH, q, pre, classes, view, probability, timings)
