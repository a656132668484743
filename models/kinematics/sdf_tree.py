"""Build a :class:`HandModelSpec` from an SDF file: resolve every pose to the model frame at the
zero configuration, then express joints, frames and collisions relative to their links."""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from models.errors import HandModelError
from models.kinematics.sdf_model import (
    DRAKE_NS,
    MODEL_FRAME,
    CollisionSpec,
    FrameSpec,
    HandModelSpec,
    JointSpec,
    MimicSpec,
    _floats,
    inverse,
    load_model_root,
    parse_collision,
    parse_pose,
)

_LOG = logging.getLogger(__name__)


class _FrameGraph:
    """Named frames with (relative_to, X_relative) edges; resolves X_M<name> recursively."""

    def __init__(self, path: Path) -> None:
        self._path = path
        self._edges: dict[str, tuple[str, np.ndarray]] = {}
        self._resolved: dict[str, np.ndarray] = {MODEL_FRAME: np.eye(4)}

    def add(self, name: str, relative_to: str, X: np.ndarray, where: str) -> None:
        if name in self._edges or name == MODEL_FRAME:
            raise HandModelError(f"{self._path}: {where}: name {name!r} is used twice")
        self._edges[name] = (relative_to, X)

    def pose(self, name: str, where: str, _stack: tuple[str, ...] = ()) -> np.ndarray:
        if name in self._resolved:
            return self._resolved[name]
        if name not in self._edges:
            raise HandModelError(f"{self._path}: {where}: relative_to/attached_to {name!r} names "
                                 f"no frame; frames: {[MODEL_FRAME, *self._edges]}")
        if name in _stack:
            raise HandModelError(f"{self._path}: {where}: pose cycle {' -> '.join(_stack)}")
        rel, X = self._edges[name]
        self._resolved[name] = self.pose(rel, where, (*_stack, name)) @ X
        return self._resolved[name]


def _axis(joint: ET.Element, X_MJ: np.ndarray, graph: _FrameGraph, where: str) -> np.ndarray:
    xyz = joint.find("axis/xyz")
    if xyz is None:
        raise HandModelError(f"{where}: revolute joint needs <axis><xyz>")
    axis = np.array(_floats(xyz, 3, where))
    expressed_in = xyz.get("expressed_in")
    if expressed_in:
        R_JX = X_MJ[:3, :3].T @ graph.pose(expressed_in, where)[:3, :3]
        axis = R_JX @ axis
    norm = np.linalg.norm(axis)
    if norm == 0.0:
        raise HandModelError(f"{where}: joint axis is zero")
    return axis / norm


def _limit(joint: ET.Element, tag: str, default: float, where: str) -> float:
    elem = joint.find(f"axis/limit/{tag}")
    return default if elem is None else _floats(elem, 1, where)[0]


def _mimic(joint: ET.Element, where: str) -> MimicSpec | None:
    elem = joint.find(f"{{{DRAKE_NS}}}mimic")
    if elem is None:
        return None
    try:
        return MimicSpec(elem.attrib["joint"], float(elem.get("multiplier", "1")),
                         float(elem.get("offset", "0")))
    except (KeyError, ValueError) as exc:
        raise HandModelError(f"{where}: bad <drake:mimic> {elem.attrib}") from exc


def _joint_spec(joint: ET.Element, graph: _FrameGraph, path: Path) -> JointSpec:
    name, kind = joint.get("name", ""), joint.get("type", "")
    where = f"{path}: <joint name={name!r}>"
    parent, child = joint.findtext("parent", "").strip(), joint.findtext("child", "").strip()
    if parent == "world" or not parent or not child:
        raise HandModelError(f"{where}: needs <parent> and <child> links (not 'world')")
    X_MJ = graph.pose(name, where)
    X_MP, X_MC = graph.pose(parent, where), graph.pose(child, where)
    if kind == "fixed":
        axis, lower, upper = np.array([0.0, 0.0, 1.0]), 0.0, 0.0
    else:
        axis = _axis(joint, X_MJ, graph, where)
        if kind == "continuous":
            lower, upper = -np.inf, np.inf
        else:
            lower, upper = (_limit(joint, "lower", -np.inf, where),
                            _limit(joint, "upper", np.inf, where))
    return JointSpec(name, kind, parent, child, axis, inverse(X_MP) @ X_MJ, inverse(X_MJ) @ X_MC,
                     float(lower), float(upper), _mimic(joint, where))


def _order_joints(joints: list[JointSpec], links: tuple[str, ...], path: Path) -> tuple[
        str, tuple[JointSpec, ...]]:
    by_child: dict[str, JointSpec] = {}
    for joint in joints:
        for link in (joint.parent, joint.child):
            if link not in links:
                raise HandModelError(f"{path}: joint {joint.name!r} names unknown link {link!r}; "
                                     f"links: {list(links)}")
        if joint.child in by_child:
            raise HandModelError(f"{path}: link {joint.child!r} is the child of two joints")
        by_child[joint.child] = joint
    roots = [link for link in links if link not in by_child]
    if len(roots) != 1:
        raise HandModelError(f"{path}: the hand must be one tree with one root link, "
                             f"roots: {roots}")
    ordered: list[JointSpec] = []
    placed = {roots[0]}
    while len(ordered) < len(joints):
        ready = [j for j in joints if j.parent in placed and j.child not in placed]
        if not ready:
            raise HandModelError(f"{path}: joints form a loop or a disconnected part")
        ordered += ready
        placed |= {j.child for j in ready}
    return roots[0], tuple(ordered)


def _attached_link(name: str, attach: dict[str, str], links: tuple[str, ...],
                   joints: dict[str, str], where: str) -> str:
    seen: list[str] = []
    while name not in links:
        if name in seen or name not in attach and name not in joints:
            raise HandModelError(f"{where}: cannot attach frame to {name!r}")
        seen.append(name)
        name = joints[name] if name in joints else attach[name]
    return name


def _register(model: ET.Element, graph: _FrameGraph, path: Path) -> dict[str, str]:
    """Add every link, joint and frame to the graph; returns frame -> attached_to."""
    attach: dict[str, str] = {}
    for elem in model:
        name = elem.get("name", "")
        where = f"<{elem.tag} name={name!r}>"
        if elem.tag not in ("link", "joint", "frame"):
            continue
        rel, X = parse_pose(elem.find("pose"), f"{path}: {where}")
        if elem.tag == "link":
            default = MODEL_FRAME
        elif elem.tag == "joint":
            default = elem.findtext("child", MODEL_FRAME).strip()
            if elem.get("type") not in ("revolute", "continuous", "fixed"):
                raise HandModelError(f"{path}: {where}: joint type {elem.get('type')!r} "
                                     "unsupported; supported: revolute, continuous, fixed")
        else:
            attach[name] = elem.get("attached_to") or MODEL_FRAME
            default = attach[name]
        graph.add(name, rel or default, X, where)
    return attach


def load_hand_model(path: Path) -> HandModelSpec:
    """Parse ``path`` (SDFormat) into a :class:`HandModelSpec`; see module docs for the subset."""
    path = Path(path)
    model = load_model_root(path)
    graph = _FrameGraph(path)
    attach = _register(model, graph, path)
    links = tuple(e.get("name", "") for e in model.findall("link"))
    if not links:
        raise HandModelError(f"{path}: model has no <link>")
    joint_elems = model.findall("joint")
    root, joints = _order_joints([_joint_spec(j, graph, path) for j in joint_elems], links, path)
    joint_child = {j.name: j.child for j in joints}
    canonical = model.get("canonical_link") or links[0]
    frames: dict[str, FrameSpec] = {}
    attach = {k: canonical if v == MODEL_FRAME else v for k, v in attach.items()}
    for name in attach:
        link = _attached_link(attach[name], attach, links, joint_child,
                              f"{path}: <frame name={name!r}>")
        X_LF = inverse(graph.pose(link, name)) @ graph.pose(name, name)
        frames[name] = FrameSpec(name, link, X_LF)
    collisions: dict[str, tuple[CollisionSpec, ...]] = {}
    for elem in model.findall("link"):
        link = elem.get("name", "")
        specs = []
        for col in elem.findall("collision"):
            rel, spec = parse_collision(col, link, f"{path}: <link name={link!r}>")
            X_LR = inverse(graph.pose(link, link)) @ graph.pose(rel or link, link)
            specs.append(CollisionSpec(spec.name, spec.shape, spec.params, X_LR @ spec.X_LG))
        collisions[link] = tuple(specs)
    _LOG.debug("parsed %s: %d links, %d joints, %d frames", path, len(links), len(joints),
               len(frames))
    return HandModelSpec(path, links, root, joints, frames, collisions)
