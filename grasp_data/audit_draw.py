"""Which grasps of the training data a physics audit tries (``grasp_data.audit``).

The catalogue is every grasp of a split's complete objects with what the audit groups it by:
its taxonomy class, where the hand comes from (``planner.grasp_stats.approach_kind``: from
above / the side / below the table of the view the grasp is audited in, as the dataset card
counts them), its analytic quality (epsilon, palm contact), its object's set and family. Grasps
are stored per object in the object's true frame O; the views of an object are its upright
resting poses on the table, so a grasp is audited in one of them: the one
:func:`view_of` picks from the object and grasp alone, so that a grasp's outcome does not depend
on which draw it was in.

The draw (:func:`stratified_draw`) takes grasps in turn from each stratum (class x approach)
present, and within a stratum in turn from its objects, each order shuffled by the seeded
generator: any ``n`` covers every stratum once ``n`` reaches their number, the strata's counts
differ by at most one until a stratum runs out, and a larger ``n`` with the same seed extends a
smaller one (its first ``n`` are the same).
"""

from __future__ import annotations

import hashlib
import json
import logging
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.taxonomy import GRASP_CLASSES
from grasp_data.errors import GraspDataError
from grasp_data.grasps import SOURCES
from grasp_data.store import complete_objects, load_object_grasps, objects_dir

__all__ = ["AuditGrasp", "load_catalogue", "stratified_draw", "view_of"]

_log = logging.getLogger(__name__)


@dataclass
class AuditGrasp:
    """One grasp of the data: its object (name, set, family), its index in the object's
    ``grasps.npz``, its class and approach (index into ``planner.grasp_stats.APPROACH_KINDS``)
    in view ``view``, whose true object pose ``X_WO`` (4 x 4) it is audited at, the data's
    epsilon [-] and palm contact, which source made it, ``X_OH`` (4 x 4, true frame O) and the
    closed posture ``q`` (7, grasp order [rad]); ``fingerprint``: of X_OH and q, so that a log
    of other data with the same names is not taken for this one."""

    object: str
    set: str
    family: str
    grasp: int
    grasp_class: int
    approach: int
    epsilon: float
    palm_contact: bool
    source: str
    view: int
    X_WO: np.ndarray
    X_OH: np.ndarray
    q: np.ndarray
    fingerprint: str

    @property
    def key(self) -> str:
        """``object/grasp``: what the trial log keys an audited grasp by."""
        return f"{self.object}/{self.grasp}"

    @property
    def stratum(self) -> tuple[int, int]:
        return self.grasp_class, self.approach

    @property
    def class_name(self) -> str:
        return GRASP_CLASSES[self.grasp_class]


def fingerprint(X_OH: np.ndarray, q: np.ndarray) -> str:
    data = np.concatenate([np.asarray(X_OH, float).ravel(), np.asarray(q, float).ravel()])
    return hashlib.sha256(data.astype("<f8").tobytes()).hexdigest()[:16]


def view_of(object_name: str, grasp: int, usable: list[int]) -> int:
    """The view a grasp is audited in: one of ``usable`` picked by (object, grasp) alone."""
    if not usable:
        raise GraspDataError(f"{object_name}: no usable view to place it as the data did")
    return usable[zlib.crc32(f"{object_name}/{grasp}".encode()) % len(usable)]


def load_catalogue(root: str | Path, split: str) -> list[AuditGrasp]:
    """Every grasp of the split's complete objects that has a usable view (objects without
    are left out and logged); GraspDataError when the split holds no complete object."""
    from objects.splits import object_family
    from planner.grasp_stats import approach_kind

    root = Path(root)
    names = complete_objects(root, split)
    if not names:
        raise GraspDataError(f"no complete objects in {objects_dir(root, split)}; make them "
                             f"with apps/make_grasp_data.py --split {split} --out {root}")
    out: list[AuditGrasp] = []
    skipped = []
    for name in names:
        folder = objects_dir(root, split) / name
        g = load_object_grasps(folder)
        with np.load(folder / "views.npz") as v:
            usable = [int(i) for i in np.flatnonzero(v["ok"])]
            X_WO = v["X_WO"]
        if len(g["epsilon"]) and not usable:
            skipped.append(name)
            continue
        object_set = json.loads((folder / "object.json").read_text())["set"]
        family = object_family(object_set, name)
        for i in range(len(g["epsilon"])):
            view = view_of(name, i, usable)
            up_O = X_WO[view][:3, :3].T @ np.array([0.0, 0.0, 1.0])
            out.append(AuditGrasp(
                name, object_set, family, i, int(g["grasp_class"][i]),
                int(approach_kind(g["X_OH"][i], up_O)[0]), float(g["epsilon"][i]),
                bool(g["palm_contact"][i]), SOURCES[int(g["source"][i])], view,
                X_WO[view].copy(), g["X_OH"][i].copy(), g["q"][i].copy(),
                fingerprint(g["X_OH"][i], g["q"][i])))
    if skipped:
        _log.warning("%s: %d objects with grasps but no usable view left out: %s", split,
                     len(skipped), ", ".join(skipped))
    return out


def _in_turn(queues: list[list], rng: np.random.Generator, shuffle: bool) -> list:
    """The queues' items taken in turn, the queues' order shuffled (and with ``shuffle`` each
    queue's own order too)."""
    order = [queues[i] for i in rng.permutation(len(queues))]
    if shuffle:
        order = [[q[j] for j in rng.permutation(len(q))] for q in order]
    out = []
    for depth in range(max((len(q) for q in order), default=0)):
        out += [q[depth] for q in order if depth < len(q)]
    return out


def stratified_draw(catalogue: list[AuditGrasp], n: int,
                    rng: np.random.Generator) -> list[AuditGrasp]:
    """``n`` grasps (all of them when there are fewer) stratified by (class, approach) and
    spread over objects within each stratum (module docstring); deterministic for a seed."""
    if n < 1:
        raise GraspDataError(f"draw at least one grasp, got {n}")
    strata: dict[tuple[int, int], dict[str, list[AuditGrasp]]] = {}
    for g in sorted(catalogue, key=lambda g: (g.stratum, g.object, g.grasp)):
        strata.setdefault(g.stratum, {}).setdefault(g.object, []).append(g)
    per_stratum = [_in_turn([objects[k] for k in sorted(objects)], rng, shuffle=True)
                   for _, objects in sorted(strata.items())]
    return _in_turn(per_stratum, rng, shuffle=False)[:n]
