"""On-disk layout of the training data, written so that an object is either complete or absent.

Per split ``<out>/<split>/``:

- ``objects/<name>/`` one folder per object, written under a temporary name and renamed when
  complete: ``views.npz`` (per view V: ``crop`` V x S x S x 4 float16 (RGB [0, 1], depth [m]),
  ``crop_mask`` V x S x S, ``mask`` V x H x W bit-packed (``np.unpackbits``), ``X_WC``, ``X_WO``
  (true pose), ``X_WOhat`` (estimated frame; NaN where the view failed), ``ok``, ``status``,
  ``points`` (all views' segmented points [m], float32) with ``points_offset`` (V + 1)),
  ``completed.npz`` (completed meshes in Ô: ``vertices``/``faces`` with ``vertex_offset``/
  ``face_offset``), ``true_mesh.npz`` (the object's mesh in O), ``grasps.npz`` (``X_OH``, ``q``,
  ``q_pregrasp``, ``epsilon``, ``interpenetration_cm3``, ``grasp_class``, ``palm_contact``,
  ``source``), ``grasps.json`` (the same grasps in the project's grasp-file format, with their
  contacts) and ``object.json`` (summary: class vector, counts, timings, seed);
- ``index.json``: one row per view and one per grasp of every complete object, rebuilt from the
  object folders (so it always matches them).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import trimesh

from cell.taxonomy import GRASP_CLASSES
from grasp_data.grasps import SOURCES, ObjectGrasps
from grasp_data.views import View
from planner.grasp_io import save_grasps

OBJECT_FILES = ("views.npz", "completed.npz", "true_mesh.npz", "grasps.npz", "grasps.json",
                "object.json")


def objects_dir(out: Path, split: str) -> Path:
    return Path(out) / split / "objects"


def complete_objects(out: Path, split: str) -> list[str]:
    """Names of the objects whose folder is complete (temporary folders are not)."""
    root = objects_dir(out, split)
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir()
                  if p.is_dir() and not p.name.startswith(".")
                  and all((p / f).is_file() for f in OBJECT_FILES))


def remove_partial(out: Path, split: str) -> int:
    """Delete temporary folders left by a killed run; returns how many."""
    root = objects_dir(out, split)
    partial = [p for p in root.glob(".*.tmp*") if p.is_dir()] if root.is_dir() else []
    for p in partial:
        shutil.rmtree(p)
    return len(partial)


def write_object(out: Path, split: str, name: str, views: list[View], grasps: ObjectGrasps,
                 true_mesh, link_names: tuple[str, ...], mu: float, summary: dict) -> Path:
    """Write one object's folder atomically (temporary folder, then rename)."""
    root = objects_dir(out, split)
    root.mkdir(parents=True, exist_ok=True)
    tmp = root / f".{name}.tmp{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    _write_views(tmp / "views.npz", views)
    _write_meshes(tmp / "completed.npz", [v.completed for v in views])
    np.savez_compressed(tmp / "true_mesh.npz", vertices=np.asarray(true_mesh.vertices),
                        faces=np.asarray(true_mesh.faces))
    np.savez_compressed(tmp / "grasps.npz", X_OH=grasps.X_OH, q=grasps.q,
                        q_pregrasp=grasps.q_pregrasp, epsilon=grasps.epsilon,
                        interpenetration_cm3=grasps.interpenetration_cm3,
                        grasp_class=grasps.grasp_class, palm_contact=grasps.palm_contact,
                        source=grasps.source)
    save_grasps(tmp / "grasps.json", grasps.grasp_set(name, link_names, mu))
    (tmp / "object.json").write_text(json.dumps(summary, indent=1) + "\n")
    final = root / name
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return final


def _write_views(path: Path, views: list[View]) -> None:
    ok = np.array([v.ok for v in views])
    template = next((v for v in views if v.ok), None)
    S = template.crop.shape[0] if template is not None else 0
    H, W = template.mask.shape if template is not None else (0, 0)
    crop = np.zeros((len(views), S, S, 4), dtype=np.float16)
    crop_mask = np.zeros((len(views), S, S), dtype=bool)
    mask = np.zeros((len(views), H, W), dtype=bool)
    nan = np.full((4, 4), np.nan)
    points, offsets = [], [0]
    for i, v in enumerate(views):
        if v.ok:
            crop[i] = np.nan_to_num(v.crop, nan=0.0, posinf=0.0, neginf=0.0)
            crop_mask[i], mask[i] = v.crop_mask, v.mask
            points.append(v.points_W)
        offsets.append(offsets[-1] + (len(v.points_W) if v.ok else 0))
    np.savez_compressed(
        path, crop=crop, crop_mask=crop_mask, mask=np.packbits(mask, axis=-1),
        mask_shape=np.array([H, W]), X_WC=_stack([v.X_WC for v in views]),
        X_WO=_stack([v.X_WO for v in views]),
        X_WOhat=_stack([v.X_WOhat if v.ok else nan for v in views]), ok=ok,
        status=np.array([v.status for v in views]),
        points=np.concatenate(points).astype(np.float32) if points else np.zeros((0, 3),
                                                                                np.float32),
        points_offset=np.array(offsets))


def _stack(poses: list) -> np.ndarray:
    """V x 4 x 4 (0 x 4 x 4 for an object without views: it had no grasps)."""
    return np.stack(poses) if poses else np.zeros((0, 4, 4))


def _write_meshes(path: Path, meshes: list) -> None:
    verts, faces, vo, fo = [np.zeros((0, 3))], [np.zeros((0, 3), dtype=np.int64)], [0], [0]
    for m in meshes:
        v = np.zeros((0, 3)) if m is None else np.asarray(m.vertices)
        f = np.zeros((0, 3), dtype=np.int64) if m is None else np.asarray(m.faces)
        verts.append(v)
        faces.append(f)
        vo.append(vo[-1] + len(v))
        fo.append(fo[-1] + len(f))
    np.savez_compressed(path, vertices=np.concatenate(verts).astype(np.float32),
                        faces=np.concatenate(faces).astype(np.int32),
                        vertex_offset=np.array(vo), face_offset=np.array(fo))


def load_meshes(path: Path) -> list:
    """The meshes ``_write_meshes`` stored (trimesh, None where a view had none)."""
    with np.load(path) as data:
        v, f = data["vertices"], data["faces"]
        vo, fo = data["vertex_offset"], data["face_offset"]
    return [trimesh.Trimesh(v[vo[i]:vo[i + 1]], f[fo[i]:fo[i + 1]], process=False)
            if vo[i + 1] > vo[i] else None for i in range(len(vo) - 1)]


def load_object_grasps(folder: Path) -> dict[str, np.ndarray]:
    with np.load(Path(folder) / "grasps.npz") as data:
        return {k: data[k] for k in data.files}


def build_index(out: Path, split: str) -> Path:
    """``index.json`` of the split from its complete object folders."""
    rows = []
    for name in complete_objects(out, split):
        folder = objects_dir(out, split) / name
        with np.load(folder / "views.npz") as v:
            for i, (ok, status) in enumerate(zip(v["ok"], v["status"], strict=True)):
                rows.append({"kind": "view", "object": name, "view": i, "ok": bool(ok),
                             "status": str(status), "file": f"objects/{name}/views.npz"})
        g = load_object_grasps(folder)
        for i in range(len(g["epsilon"])):
            c = int(g["grasp_class"][i])
            rows.append({"kind": "grasp", "object": name, "grasp": i, "class": c,
                         "class_name": GRASP_CLASSES[c], "epsilon": float(g["epsilon"][i]),
                         "interpenetration_cm3": float(g["interpenetration_cm3"][i]),
                         "source": SOURCES[int(g["source"][i])],
                         "file": f"objects/{name}/grasps.json"})
    path = Path(out) / split / "index.json"
    path.write_text(json.dumps({"split": split, "rows": rows}, indent=0) + "\n")
    return path
