"""Constant tables (numpy, float64) of the kinematics layer, computed from a parsed SDF."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.errors import HandModelError
from models.kinematics.config import HandKinematicsConfig
from models.kinematics.sdf_model import HandModelSpec, JointSpec, inverse
from models.kinematics.surface import sample_collision

NUM_Q = 7


@dataclass(frozen=True)
class JointTables:
    """Per SDF joint (tree order): parent/child link indices, X_PJ, X_JC, the axis' cross matrix
    K, and the affine map from q: joint value = coupling @ q + offset."""

    names: tuple[str, ...]
    parent: tuple[int, ...]
    child: tuple[int, ...]
    X_PJ: np.ndarray
    X_JC: np.ndarray
    K: np.ndarray
    coupling: np.ndarray
    offset: np.ndarray


@dataclass(frozen=True)
class SurfaceTables:
    """Surface samples of all links in the link frames, grouped by link (``slices``)."""

    points: np.ndarray
    normals: np.ndarray
    area: np.ndarray
    link_index: np.ndarray
    palm_mask: np.ndarray
    pad_mask: np.ndarray
    slices: tuple[tuple[int, int, int], ...]


def _cross(axis: np.ndarray) -> np.ndarray:
    x, y, z = axis
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _q_row(joint: JointSpec, spec: HandModelSpec, q_joints: tuple[str, ...],
           depth: int = 0) -> tuple[np.ndarray, float]:
    """(coupling row, offset) expressing ``joint``'s value as an affine function of q."""
    row = np.zeros(NUM_Q)
    if joint.name in q_joints:
        row[q_joints.index(joint.name)] = 1.0
        return row, 0.0
    if joint.kind == "fixed":
        return row, 0.0
    if joint.mimic is None or depth > len(spec.joints):
        raise HandModelError(f"{spec.path}: joint {joint.name!r} is not in q_joints {q_joints} "
                             "and does not drake:mimic one (or mimics form a loop)")
    lead_row, lead_off = _q_row(spec.joint(joint.mimic.leader), spec, q_joints, depth + 1)
    return joint.mimic.multiplier * lead_row, joint.mimic.multiplier * lead_off + joint.mimic.offset


def joint_tables(spec: HandModelSpec, config: HandKinematicsConfig) -> JointTables:
    q_joints = tuple(config.q_joints)
    if len(q_joints) != NUM_Q:
        raise HandModelError(f"config.q_joints needs {NUM_Q} joint names, got {q_joints}")
    for name in q_joints:
        if spec.joint(name).kind == "fixed":
            raise HandModelError(f"{spec.path}: q joint {name!r} is fixed")
    rows = [_q_row(j, spec, q_joints) for j in spec.joints]
    return JointTables(
        names=tuple(j.name for j in spec.joints),
        parent=tuple(spec.links.index(j.parent) for j in spec.joints),
        child=tuple(spec.links.index(j.child) for j in spec.joints),
        X_PJ=np.stack([j.X_PJ for j in spec.joints]),
        X_JC=np.stack([j.X_JC for j in spec.joints]),
        K=np.stack([_cross(j.axis) if j.kind != "fixed" else np.zeros((3, 3))
                    for j in spec.joints]),
        coupling=np.stack([r for r, _ in rows]),
        offset=np.array([o for _, o in rows]))


def q_limits(spec: HandModelSpec, tables: JointTables,
             q_joints: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Lower/upper limits [rad] of q: each q joint's own limits intersected with the limits that
    joints mimicking it (and not in q) imply through their multiplier and offset."""
    lower = np.array([spec.joint(n).lower for n in q_joints])
    upper = np.array([spec.joint(n).upper for n in q_joints])
    for name, row, off in zip(tables.names, tables.coupling, tables.offset, strict=True):
        joint = spec.joint(name)
        if name in q_joints or joint.kind == "fixed" or np.count_nonzero(row) != 1:
            continue
        i = int(np.flatnonzero(row)[0])
        lo, hi = sorted(((joint.lower - off) / row[i], (joint.upper - off) / row[i]))
        lower[i], upper[i] = max(lower[i], lo), min(upper[i], hi)
    if np.any(lower > upper):
        raise HandModelError(f"{spec.path}: joint limits of q are empty: {lower} > {upper}")
    return lower, upper


def distal_coupling(spec: HandModelSpec, q_joints: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """(multiplier, offset) per finger of the distal joints' drake:mimic of their proximal joint."""
    mult, off = np.zeros(3), np.zeros(3)
    for k in range(3):
        distal, proximal = spec.joint(q_joints[4 + k]), q_joints[1 + k]
        if distal.mimic is None or distal.mimic.leader != proximal:
            raise HandModelError(f"{spec.path}: distal joint {distal.name!r} needs "
                                 f'<drake:mimic joint="{proximal}" .../>, got {distal.mimic}')
        mult[k], off[k] = distal.mimic.multiplier, distal.mimic.offset
    return mult, off


def hand_frame_offset(spec: HandModelSpec, config: HandKinematicsConfig) -> np.ndarray:
    """X_HB: the root link's pose in the hand frame H."""
    frame = spec.frame(config.hand_frame)
    if frame.link != spec.root:
        raise HandModelError(f"{spec.path}: hand frame {frame.name!r} must be attached to the root "
                             f"link {spec.root!r}, not {frame.link!r}")
    return inverse(frame.X_LF)


def _face_mask(normals: np.ndarray, direction: tuple[float, ...], tol: float) -> np.ndarray:
    d = np.asarray(direction, dtype=float)
    return normals @ (d / np.linalg.norm(d)) >= 1.0 - tol


def surface_tables(spec: HandModelSpec, config: HandKinematicsConfig,
                   X_HB: np.ndarray) -> SurfaceTables:
    if config.point_spacing <= 0:
        raise HandModelError(f"point_spacing must be > 0 m, got {config.point_spacing}")
    for name in (config.palm_link, *config.pad_links):
        if name not in spec.links:
            raise HandModelError(f"unknown link {name!r}; links: {list(spec.links)}")
    parts: list[tuple[np.ndarray, ...]] = []
    slices, start = [], 0
    for index, link in enumerate(spec.links):
        samples = [sample_collision(c, config.point_spacing) for c in spec.collisions[link]]
        if not samples:
            continue
        pts = np.concatenate([s.points for s in samples])
        nrm = np.concatenate([s.normals for s in samples])
        palm = np.zeros(len(pts), bool)
        if link == config.palm_link:
            palm = _face_mask(nrm @ X_HB[:3, :3].T, config.palm_face_normal,
                              config.normal_tolerance)
        pad = np.zeros(len(pts), bool)
        if link in config.pad_links:
            pad = _face_mask(nrm, config.pad_normal, config.normal_tolerance)
        parts.append((pts, nrm, np.concatenate([s.area for s in samples]),
                      np.full(len(pts), index), palm, pad))
        slices.append((index, start, start + len(pts)))
        start += len(pts)
    if not parts:
        raise HandModelError(f"{spec.path}: no link has collision geometry to sample")
    cols = [np.concatenate(c) for c in zip(*parts, strict=True)]
    return SurfaceTables(*cols, slices=tuple(slices))
