"""Generator of the Franka Emika Panda arm model (`sdf/panda/panda_arm.sdf`).

Kinematics: Franka's Craig (modified) DH table, so each link frame ``panda_link<i>`` is the DH
frame ``i`` and joint ``i`` rotates about its child's +z. At q = 0 the SDF pose of link ``i`` in
link ``i-1`` is ``RotX(alpha) * TransX(a) * TransZ(d)``.

Collision geometry: one or two capsules per link that enclose the real link (radius and end
points given in the link frame), as in the capsule ("safety volume") model that Franka's
franka_description uses; every link, the flange included, carries at least one capsule.

Inertia: link masses from Gaz et al., "Dynamic identification of the Franka Emika Panda robot
with retrieval of feasible parameters using penalty-based optimization", RA-L 2019. Centres of
mass and rotational inertias are those of uniform solid capsules of that mass (this project's
approximation, not identified values; the simulated drivers gravity-compensate with this same
model, so the twin is self-consistent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cell.authoring import sdf_xml as sx
from cell.panda import (
    PANDA_DQ_MAX,
    PANDA_FLANGE_FRAME,
    PANDA_JOINTS,
    PANDA_MODEL,
    PANDA_Q_MAX,
    PANDA_Q_MIN,
    PANDA_TAU_MAX,
)


@dataclass(frozen=True)
class DHRow:
    """Craig DH row for the transform from frame i-1 to frame i: a [m], d [m], alpha [rad]."""

    a: float
    d: float
    alpha: float


# Franka Control Interface documentation, "Robot and interface specifications".
PANDA_DH: tuple[DHRow, ...] = (
    DHRow(0.0, 0.333, 0.0),
    DHRow(0.0, 0.0, -math.pi / 2),
    DHRow(0.0, 0.316, math.pi / 2),
    DHRow(0.0825, 0.0, math.pi / 2),
    DHRow(-0.0825, 0.384, -math.pi / 2),
    DHRow(0.0, 0.0, math.pi / 2),
    DHRow(0.088, 0.0, math.pi / 2),
)
PANDA_FLANGE_DH = DHRow(0.0, 0.107, 0.0)

# Gaz et al. 2019 (links 1..7); link 0 (fixed base) and link 8 (flange) are this project's
# estimates: the base is welded to the world, the flange is a thin aluminium disc.
PANDA_LINK_MASS = (0.63, 4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522,
                   0.05)

# Capsules per link, in the link frame: (radius [m], end point A [m], end point B [m]).
Capsule = tuple[float, tuple[float, float, float], tuple[float, float, float]]
PANDA_CAPSULES: dict[int, tuple[Capsule, ...]] = {
    0: ((0.06, (-0.06, 0.0, 0.063), (-0.09, 0.0, 0.063)),),
    1: ((0.06, (0.0, 0.0, -0.27), (0.0, 0.0, -0.05)),),
    2: ((0.06, (0.0, 0.0, -0.06), (0.0, 0.0, 0.06)),),
    3: ((0.06, (0.0, 0.0, -0.22), (0.0, 0.0, -0.07)),),
    4: ((0.06, (0.0, 0.0, -0.06), (0.0, 0.0, 0.06)),),
    5: ((0.06, (0.0, 0.0, -0.31), (0.0, 0.0, -0.21)),
        (0.025, (0.0, 0.08, -0.20), (0.0, 0.08, -0.06))),
    6: ((0.05, (0.0, 0.0, -0.07), (0.0, 0.0, 0.01)),),
    7: ((0.04, (0.0, 0.0, -0.06), (0.0, 0.0, 0.08)),),
    8: ((0.031, (0.0, 0.0, -0.01), (0.0, 0.0, 0.0)),),
}

# Pairs whose capsules overlap at ordinary configurations although the real links cannot touch
# (they are separated by a short wrist link); excluded from collision like Drake's own Panda.
PANDA_FILTERED_PAIRS = ((5, 7), (6, 8))

_ARM_RGBA = (0.95, 0.95, 0.95, 1.0)


def dh_pose(row: DHRow) -> tuple[float, float, float, float, float, float]:
    """SDF pose (x y z roll pitch yaw) of frame i in frame i-1 at q = 0."""
    return (row.a, -row.d * math.sin(row.alpha), row.d * math.cos(row.alpha), row.alpha, 0.0, 0.0)


def _capsule_frame(cap: Capsule) -> tuple[tuple[float, ...], float, np.ndarray]:
    """Centre pose (x y z roll pitch yaw), cylinder length and rotation (link <- capsule)."""
    _, a, b = cap
    pa, pb = np.asarray(a), np.asarray(b)
    axis = pb - pa
    length = float(np.linalg.norm(axis))
    centre = (pa + pb) / 2
    if length < 1e-12:
        return (*centre, 0.0, 0.0, 0.0), 0.0, np.eye(3)
    z = axis / length
    pitch = math.atan2(math.hypot(z[0], z[1]), z[2])
    yaw = math.atan2(z[1], z[0]) if pitch > 1e-12 else 0.0
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    rot = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array(
        [[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return (*centre, 0.0, pitch, yaw), length, rot


def capsule_volume(radius: float, length: float) -> float:
    return math.pi * radius**2 * (length + 4.0 * radius / 3.0)


def _capsule_principal(mass: float, r: float, h: float) -> tuple[float, float]:
    """(I_perp, I_axial) [kg m^2] of a uniform solid capsule about its centre."""
    v_cyl, v_hemi = math.pi * r * r * h, 2.0 * math.pi * r**3 / 3.0
    rho = mass / (v_cyl + 2 * v_hemi)
    m_c, m_h = rho * v_cyl, rho * v_hemi
    i_axial = m_c * r * r / 2 + 2 * (2 * m_h * r * r / 5)
    hemi_perp = m_h * (83 * r * r / 320) + m_h * (h / 2 + 3 * r / 8) ** 2
    i_perp = m_c * (3 * r * r + h * h) / 12 + 2 * hemi_perp
    return i_perp, i_axial


def capsules_inertia(mass: float, capsules: tuple[Capsule, ...]) -> sx.Inertia:
    """Uniform-density inertia of a union of capsules (overlaps counted twice; approximation)."""
    frames = [_capsule_frame(c) for c in capsules]
    vols = np.array([capsule_volume(c[0], f[1]) for c, f in zip(capsules, frames, strict=True)])
    masses = mass * vols / vols.sum()
    centres = np.array([f[0][:3] for f in frames])
    com = (masses[:, None] * centres).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for cap, (_, h, rot), m, c in zip(capsules, frames, masses, centres, strict=True):
        i_perp, i_axial = _capsule_principal(float(m), cap[0], h)
        inertia += rot @ np.diag([i_perp, i_perp, i_axial]) @ rot.T
        d = c - com
        inertia += m * (d @ d * np.eye(3) - np.outer(d, d))
    return sx.Inertia(mass, tuple(com), inertia[0, 0], inertia[1, 1], inertia[2, 2],
                      inertia[0, 1], inertia[0, 2], inertia[1, 2])


def _link_xml(i: int) -> str:
    caps = PANDA_CAPSULES[i]
    body = []
    for k, cap in enumerate(caps):
        p, length, _ = _capsule_frame(cap)
        geom = sx.capsule(cap[0], length)
        body.append(sx.collision(f"panda_link{i}_collision_{k}", geom, p))
        body.append(sx.visual(f"panda_link{i}_visual_{k}", geom, _ARM_RGBA, p))
    if i == 0:
        p_link, parent = None, None
    else:
        row = PANDA_DH[i - 1] if i <= 7 else PANDA_FLANGE_DH
        p_link, parent = dh_pose(row), f"panda_link{i - 1}"
    return sx.link(f"panda_link{i}", capsules_inertia(PANDA_LINK_MASS[i], caps), body, p_link,
                   parent)


def panda_sdf() -> str:
    """The complete Panda SDF document as text."""
    body = [_link_xml(i) for i in range(9)]
    for j in range(7):
        limits = sx.JointLimits(PANDA_Q_MIN[j], PANDA_Q_MAX[j], PANDA_DQ_MAX[j], PANDA_TAU_MAX[j],
                                damping=0.0)
        body.append(sx.revolute_joint(PANDA_JOINTS[j], f"panda_link{j}",
                                      f"panda_link{j + 1}", (0, 0, 1), limits))
    body.append(sx.fixed_joint("panda_joint8", "panda_link7", PANDA_FLANGE_FRAME))
    for a, b in PANDA_FILTERED_PAIRS:
        members = (f"panda_link{a}", f"panda_link{b}")
        body.append(sx.filter_group_xml(f"panda_pair_{a}_{b}", members))
    return sx.model_document(
        PANDA_MODEL, body, header_comment="Generated by apps/make_models.py from "
        "cell/authoring/panda.py; do not edit by hand.")
