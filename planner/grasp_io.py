"""The one grasp file format of the project (JSON), documented in docs/grasp_schema.md.

A grasp is the project's representation (``docs/architecture.md``): class c in 0..6 (or null
when unknown), the hand pose X_OH (frame H = ``bh_palm``, +z the approach direction) in the
object frame O, and the joints q = [spread, prox1, prox2, prox3, dist1, dist2, dist3] [rad];
plus optional scores.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cell.taxonomy import GRASP_CLASSES
from planner.errors import GraspInputError

SCHEMA = "multifingan.grasps/1"
N_CLASSES = len(GRASP_CLASSES)


class GraspFileError(GraspInputError):
    """A grasp file is unreadable or malformed; the message names the offending field."""


@dataclass
class Grasp:
    """One grasp; ``scores`` holds optional metrics (epsilon, volume, interpenetration_cm3,
    force_closure, ...), ``contacts`` optional contact records, ``extra`` anything else."""

    X_OH: np.ndarray
    q: np.ndarray
    grasp_class: int | None = None
    scores: dict[str, Any] = field(default_factory=dict)
    contacts: list[dict[str, Any]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"class": self.grasp_class, "X_OH": self.X_OH.tolist(),
                               "q": self.q.tolist()}
        if self.scores:
            out["scores"] = self.scores
        if self.contacts:
            out["contacts"] = self.contacts
        out.update(self.extra)
        return out


@dataclass
class GraspSet:
    """Grasps on one object; ``object`` names it (and may give its mesh path); ``source`` says
    what produced them (e.g. "sa", "multifingan"); ``metadata`` free-form (seed, timings)."""

    grasps: list[Grasp]
    object: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(N x 4 x 4 poses, N x 7 joints)."""
        if not self.grasps:
            return np.zeros((0, 4, 4)), np.zeros((0, 7))
        return np.stack([g.X_OH for g in self.grasps]), np.stack([g.q for g in self.grasps])

    def to_json(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "object": self.object, "source": self.source,
                "metadata": self.metadata, "grasps": [g.to_json() for g in self.grasps]}


def save_grasps(path: str | Path, grasp_set: GraspSet) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(grasp_set.to_json(), indent=1, default=_json_default) + "\n")
    return path


def load_grasps(path: str | Path) -> GraspSet:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError as err:
        raise GraspFileError(f"Grasp file {path} does not exist.") from err
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise GraspFileError(f"Grasp file {path} is not readable JSON: {err}") from err
    return parse_grasp_set(data, str(path))


def parse_grasp_set(data: Any, where: str = "grasps") -> GraspSet:
    if not isinstance(data, dict):
        raise GraspFileError(f"{where}: the top level must be an object with 'grasps'.")
    if data.get("schema", SCHEMA) != SCHEMA:
        raise GraspFileError(f"{where}: field 'schema' is {data.get('schema')!r}; this "
                             f"program reads {SCHEMA!r}.")
    if not isinstance(data.get("grasps"), list):
        raise GraspFileError(f"{where}: field 'grasps' must be a list of grasps.")
    grasps = [_parse_grasp(g, f"{where}: grasps[{i}]") for i, g in enumerate(data["grasps"])]
    return GraspSet(grasps, dict(data.get("object") or {}), str(data.get("source", "")),
                    dict(data.get("metadata") or {}))


def _parse_grasp(g: Any, where: str) -> Grasp:
    if not isinstance(g, dict):
        raise GraspFileError(f"{where} must be an object with 'X_OH' and 'q'.")
    X = _numbers(g, "X_OH", (4, 4), where)
    if not np.allclose(X[3], [0, 0, 0, 1]):
        raise GraspFileError(f"{where}.X_OH: the last row must be [0, 0, 0, 1].")
    R = X[:3, :3]
    if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise GraspFileError(f"{where}.X_OH: the rotation block is not a proper rotation "
                             "(orthonormal, determinant +1).")
    q = _numbers(g, "q", (7,), where)
    cls = g.get("class")
    if cls is not None and (not isinstance(cls, int) or isinstance(cls, bool)
                            or not 0 <= cls < N_CLASSES):
        raise GraspFileError(f"{where}.class must be null or an integer 0..{N_CLASSES - 1}, "
                             f"got {cls!r}.")
    known = {"class", "X_OH", "q", "scores", "contacts"}
    return Grasp(X, q, cls, dict(g.get("scores") or {}), list(g.get("contacts") or []),
                 {k: v for k, v in g.items() if k not in known})


def _numbers(g: dict, key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    if key not in g:
        raise GraspFileError(f"{where}: missing field '{key}'.")
    try:
        value = np.array(g[key], dtype=float)
    except (TypeError, ValueError) as err:
        raise GraspFileError(f"{where}.{key} must be numbers of shape {shape}.") from err
    if value.shape != shape:
        raise GraspFileError(f"{where}.{key} must have shape {shape}, got {value.shape}.")
    if not np.all(np.isfinite(value)):
        raise GraspFileError(f"{where}.{key} contains NaN or infinity.")
    return value


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")

