"""Parse a hand's SDFormat file into a kinematic tree (plain numpy, float64).

Supported subset (anything else raises :class:`HandModelError` naming the element):
one ``<model>`` without ``<include>``/nested models; ``<link>``, ``<joint>`` of type revolute,
continuous or fixed (``<axis><xyz expressed_in=...>``, ``<limit>``, ``<drake:mimic>``) and
``<frame>``; ``<pose>`` with ``relative_to`` naming any link, joint, frame or ``__model__`` (chains
are resolved recursively), ``degrees`` and ``rotation_format`` euler_rpy / quat_xyzw; collision
geometry ``<box>``, ``<cylinder>``, ``<sphere>``. SDFormat 1.7+ defaults apply: a link pose is
relative to the model frame, a joint pose to its child link, a frame pose to its ``attached_to``
frame, a collision pose to its link. RPY angles follow SDFormat: R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.errors import HandModelError

DRAKE_NS = "http://drake.mit.edu"
MODEL_FRAME = "__model__"
_SHAPES = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",)}
_JOINT_TYPES = ("revolute", "continuous", "fixed")
_MODEL_CHILDREN = ("link", "joint", "frame", "pose", "static", "self_collide", "allow_auto_disable",
                   "enable_wind", "plugin", f"{{{DRAKE_NS}}}collision_filter_group")


@dataclass(frozen=True)
class CollisionSpec:
    """One collision geometry: ``params`` is box (x, y, z) size, cylinder (radius, length) or
    sphere (radius,) [m]; ``X_LG`` its pose in the link frame (4×4)."""

    name: str
    shape: str
    params: tuple[float, ...]
    X_LG: np.ndarray


@dataclass(frozen=True)
class MimicSpec:
    """``q_follower = multiplier * q_leader + offset`` (Drake's ``drake:mimic``)."""

    leader: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class JointSpec:
    """A joint: X_PC(q) = X_PJ · Rot(axis, q) · X_JC; axis is a unit vector in the joint frame J;
    limits [rad] (±inf when absent)."""

    name: str
    kind: str
    parent: str
    child: str
    axis: np.ndarray
    X_PJ: np.ndarray
    X_JC: np.ndarray
    lower: float
    upper: float
    mimic: MimicSpec | None


@dataclass(frozen=True)
class FrameSpec:
    """An explicit ``<frame>``, rigidly attached to ``link`` with pose ``X_LF``."""

    name: str
    link: str
    X_LF: np.ndarray


@dataclass(frozen=True)
class HandModelSpec:
    """The parsed kinematic tree. ``links`` in document order; ``joints`` parents-first."""

    path: Path
    links: tuple[str, ...]
    root: str
    joints: tuple[JointSpec, ...]
    frames: dict[str, FrameSpec]
    collisions: dict[str, tuple[CollisionSpec, ...]]

    def joint(self, name: str) -> JointSpec:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise HandModelError(f"unknown joint {name!r} in {self.path}; joints: "
                             f"{[j.name for j in self.joints]}")

    def frame(self, name: str) -> FrameSpec:
        if name not in self.frames:
            raise HandModelError(f"unknown frame {name!r} in {self.path}; frames: "
                                 f"{sorted(self.frames)}")
        return self.frames[name]


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """SDFormat/Drake RPY: R = Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _quat_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _floats(elem: ET.Element, count: int | None, where: str) -> list[float]:
    try:
        values = [float(v) for v in (elem.text or "").split()]
    except ValueError as exc:
        raise HandModelError(f"{where}: <{elem.tag}> is not numeric: {elem.text!r}") from exc
    if count is not None and len(values) != count:
        raise HandModelError(f"{where}: <{elem.tag}> needs {count} numbers, got {values}")
    return values


def parse_pose(elem: ET.Element | None, where: str) -> tuple[str | None, np.ndarray]:
    """(relative_to or None, 4×4 pose) of a ``<pose>`` element; identity when absent/empty."""
    X = np.eye(4)
    if elem is None:
        return None, X
    fmt = elem.get("rotation_format", "euler_rpy")
    if fmt not in ("euler_rpy", "quat_xyzw"):
        raise HandModelError(f"{where}: <pose rotation_format={fmt!r}> unsupported; "
                             "use euler_rpy or quat_xyzw")
    values = _floats(elem, None, where) or [0.0] * 6
    if fmt == "euler_rpy":
        if len(values) != 6:
            raise HandModelError(f"{where}: <pose> needs 6 numbers (x y z roll pitch yaw)")
        angles = values[3:]
        if elem.get("degrees", "false").lower() in ("true", "1"):
            angles = [math.radians(a) for a in angles]
        X[:3, :3] = rpy_to_matrix(*angles)
    else:
        if len(values) != 7:
            raise HandModelError(f"{where}: <pose> needs 7 numbers (x y z qx qy qz qw)")
        X[:3, :3] = _quat_to_matrix(*values[3:])
    X[:3, 3] = values[:3]
    return elem.get("relative_to") or None, X


def inverse(X: np.ndarray) -> np.ndarray:
    Xi = np.eye(4)
    Xi[:3, :3] = X[:3, :3].T
    Xi[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return Xi


def load_model_root(path: Path) -> ET.Element:
    """The single ``<model>`` element of an SDF file (errors name the path)."""
    if not path.is_file():
        raise HandModelError(f"hand model file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise HandModelError(f"{path} is not valid XML: {exc}") from exc
    models = root.findall("model")
    if root.tag != "sdf" or len(models) != 1 or root.find("include") is not None:
        raise HandModelError(f"{path}: expected <sdf> with exactly one <model> and no <include>")
    model = models[0]
    for child in model:
        if child.tag not in _MODEL_CHILDREN:
            raise HandModelError(f"{path}: <model> child <{child.tag}> is not supported by the "
                                 f"kinematics layer; supported: {list(_MODEL_CHILDREN)}")
    return model


def parse_collision(elem: ET.Element, link: str, where: str) -> tuple[str | None, CollisionSpec]:
    """A ``<collision>``: (its pose's relative_to, spec with X_LG relative to that frame)."""
    name = elem.get("name", "")
    rel, X = parse_pose(elem.find("pose"), f"{where} <collision name={name!r}>")
    geometry = elem.find("geometry")
    shapes = [] if geometry is None else list(geometry)
    if len(shapes) != 1 or shapes[0].tag not in _SHAPES:
        tags = [s.tag for s in shapes]
        raise HandModelError(f"{where} <collision name={name!r}>: geometry {tags} unsupported; "
                             f"supported: {list(_SHAPES)}")
    shape = shapes[0]
    params: list[float] = []
    for field in _SHAPES[shape.tag]:
        child = shape.find(field)
        if child is None:
            raise HandModelError(f"{where} <collision name={name!r}>: <{shape.tag}> "
                                 f"lacks <{field}>")
        params += _floats(child, 3 if field == "size" else 1, f"{where} <{shape.tag}>")
    return rel, CollisionSpec(name, shape.tag, tuple(params), X)
