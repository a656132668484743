"""Saving and loading completion checkpoints (float16 state dict + configs + training record)."""

from __future__ import annotations

import dataclasses
import json
import pickle
from pathlib import Path

import torch

from models.errors import first_line
from models.shape_completion.config import CompletionNetConfig, VoxelGridConfig
from models.shape_completion.errors import CheckpointError
from models.shape_completion.network import CompletionNet

DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[1] / "checkpoints" / "shape_completion.pt"


def save_checkpoint(path: Path, net: CompletionNet, grid: VoxelGridConfig,
                    record: dict, half: bool = True) -> Path:
    """Write the weights (float16 if ``half``), the net and grid configs and ``record``."""
    state = {k: (v.half() if half and v.is_floating_point() else v).clone()
             for k, v in net.state_dict().items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": state, "net": dataclasses.asdict(net.config),
                "grid": dataclasses.asdict(grid), "record": json.loads(json.dumps(record))}, path)
    return path


def load_checkpoint(path: Path = DEFAULT_CHECKPOINT) -> tuple[CompletionNet, VoxelGridConfig,
                                                               dict]:
    """(network in eval mode, float32; grid config; training record) of a checkpoint file."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no completion checkpoint at {path}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        net_cfg = CompletionNetConfig(**{k: tuple(v) if isinstance(v, list) else v
                                         for k, v in blob["net"].items()})
        grid = VoxelGridConfig(**blob["grid"])
        net = CompletionNet(net_cfg, grid.resolution)
        net.load_state_dict({k: v.float() if v.is_floating_point() else v
                             for k, v in blob["state_dict"].items()})
    except pickle.UnpicklingError as error:  # not a torch file, or corrupt
        why = ("corrupt, or it holds more than tensors and settings"
               if str(error).startswith("Weights only load failed") else first_line(error))
        raise CheckpointError(f"{path} is not a readable completion checkpoint ({why})"
                              ) from error
    except (KeyError, TypeError, RuntimeError, EOFError) as error:
        raise CheckpointError(f"checkpoint {path} does not match CompletionNet: "
                              f"{first_line(error)}") from error
    return net.eval(), grid, blob.get("record", {})
