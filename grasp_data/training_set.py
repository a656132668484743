"""A split of the training data (``apps/make_grasp_data.py``) as Multi-FinGAN's
``TrainingSet``: every usable view's network image and frame, every object's grasps, class
vector and SDF volume (of its true mesh, cached in the object's folder as ``sdf_volume.npz``).

Objects without grasps and views whose perception failed are left out (and counted)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import torch
import trimesh

from grasp_data.errors import GraspDataError
from grasp_data.store import complete_objects, load_meshes, load_object_grasps, objects_dir
from models.multifingan.data import TrainingSet, prepare_image, resting_table_plane, view_context
from models.multifingan.volumes import SdfVolumes

__all__ = ["load_training_set"]

_log = logging.getLogger(__name__)

VOLUME_FILE = "sdf_volume.npz"


def _volume(folder: Path, mesh: trimesh.Trimesh, resolution: int, padding: float) -> dict:
    cache = folder / VOLUME_FILE
    if cache.is_file():
        with np.load(cache) as data:
            if int(data["resolution"]) == resolution and float(data["padding"]) == padding:
                return {k: data[k] for k in ("values", "lo", "side")}
    from planner.sdf_grid import ObjectSdf
    vol = SdfVolumes.from_sdfs([ObjectSdf.from_mesh(mesh)], resolution, padding)
    out = {"values": vol.values[0, 0].numpy(), "lo": vol.lo[0].numpy(),
           "side": vol.side[0].numpy()}
    tmp = folder / (".tmp_" + VOLUME_FILE)
    np.savez(tmp, resolution=resolution, padding=padding, **out)
    tmp.replace(cache)
    return out


def _t(a, dtype=torch.float64) -> torch.Tensor:
    return torch.as_tensor(np.asarray(a), dtype=dtype)


def load_training_set(root: str | Path, split: str, objects: int | None = None,
                      depth_scale: float = 0.05, resolution: int = 48,
                      padding: float = 0.08) -> TrainingSet:
    """The split's objects (the first ``objects`` by name, or all) as a TrainingSet."""
    root = Path(root)
    names = complete_objects(root, split)
    if not names:
        raise GraspDataError(f"no complete objects in {objects_dir(root, split)}; make them "
                             f"with apps/make_grasp_data.py --split {split} --out {root}")
    if objects is not None:
        names = names[:objects]
    kept, images, view_object, X_OV, centres, extents, tables = [], [], [], [], [], [], []
    X_OH, q, classes, start, class_vectors, volumes, meshes, sets = [], [], [], [0], [], [], \
        [], []
    skipped_objects = skipped_views = 0
    for name in names:
        folder = objects_dir(root, split) / name
        grasps = load_object_grasps(folder)
        if len(grasps["epsilon"]) == 0:
            skipped_objects += 1
            continue
        summary = json.loads((folder / "object.json").read_text())
        with np.load(folder / "views.npz") as v:
            ok, crop, crop_mask = v["ok"], v["crop"], v["crop_mask"]
            X_WC, X_WO, X_WOhat = v["X_WC"], v["X_WO"], v["X_WOhat"]
        completed = load_meshes(folder / "completed.npz")
        usable = [i for i in range(len(ok)) if ok[i] and completed[i] is not None]
        skipped_views += len(ok) - len(usable)
        if not usable:
            skipped_objects += 1
            continue
        k = len(kept)
        kept.append(name)
        with np.load(folder / "true_mesh.npz") as m:
            mesh = trimesh.Trimesh(m["vertices"], m["faces"], process=False)
        for i in usable:
            images.append(prepare_image(crop[i].astype(np.float32), crop_mask[i], depth_scale)
                          .astype(np.float16))
            X_WV, centre_C, extent = view_context(X_WC[i], X_WOhat[i],
                                                  completed[i].extents)
            X_OV.append(np.linalg.inv(X_WO[i]) @ X_WV)
            centres.append(centre_C)
            extents.append(extent)
            tables.append(resting_table_plane(X_WO[i], mesh.vertices))
            view_object.append(k)
        X_OH.append(grasps["X_OH"])
        q.append(grasps["q"])
        classes.append(grasps["grasp_class"])
        start.append(start[-1] + len(grasps["epsilon"]))
        class_vectors.append(summary["class_vector"])
        meshes.append(mesh)
        volumes.append(_volume(folder, mesh, resolution, padding))
        sets.append(summary.get("set", ""))
    if not kept:
        raise GraspDataError(f"{split}: no object has both grasps and a usable view")
    _log.info("%s: %d objects, %d views, %d grasps (%d objects and %d views left out)", split,
              len(kept), len(images), start[-1], skipped_objects, skipped_views)
    return TrainingSet(
        names=kept, images=torch.from_numpy(np.stack(images)),
        view_object=_t(view_object, torch.long), X_OV=_t(np.stack(X_OV)),
        centre_C=_t(np.stack(centres)), extent=_t(np.stack(extents)),
        grasp_X_OH=_t(np.concatenate(X_OH)), grasp_q=_t(np.concatenate(q)),
        grasp_class=_t(np.concatenate(classes), torch.long), grasp_start=_t(start, torch.long),
        class_vector=_t(class_vectors, torch.float32),
        volumes=SdfVolumes(torch.from_numpy(np.stack([v["values"] for v in volumes]))[:, None],
                           _t(np.stack([v["lo"] for v in volumes])),
                           _t(np.stack([v["side"] for v in volumes]))),
        meshes=meshes, families=sets, table_O=_t(np.stack(tables)))
