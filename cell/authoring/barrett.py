"""Generator of the Barrett BH8-282 hand model (`sdf/barrett/bh282.sdf`).

Geometry follows Barrett's published BH8-series kinematics (modified DH per finger k with
r = (-1, 1, 0) and j = (1, 1, -1) for fingers 1, 2, 3):

    spread   : TransX(r*Aw) TransZ(Dw) RotZ(r*spread - j*pi/2)
    proximal : RotX(pi/2) TransX(A1) RotZ(prox)
    distal   : TransX(A2) RotZ(dist + Phi3)
    tip      : RotX(-pi/2) TransX(A3) TransZ(D3)

So each link frame is the DH frame of its joint at joint value 0: ``bh_finger_k1_link`` (knuckle)
sits on the spread axis with +x along the finger; ``bh_finger_k2_link`` (proximal) and
``bh_finger_k3_link`` (distal) have +z along their joint axis and +x along the link; +y is the
inner (pad) side, so a positive joint angle closes the finger towards the palm's +z. Fingers 1
and 2 point along the palm's -y at spread 0 (opposing finger 3 along +y); spread turns finger 1
by -spread and finger 2 by +spread about the palm normal (joint axes -z and +z).

The hand frame ``bh_palm`` is the palm centre at the height Dw of the proximal joint axes, +z the
approach direction. Collision geometry is a cylinder for the palm and boxes for the links (box
faces reach the fingertip point, so a fingertip touch is a contact). All hand-internal collisions
are filtered. Couplings are ``drake:mimic`` elements (Drake turns them into coupler constraints,
enforced by the SAP solver): spread F2 = spread F1, distal = 0.344 * proximal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cell.authoring import sdf_xml as sx
from cell.barrett import (
    DISTAL_COUPLING,
    DISTAL_EFFORT_MAX,
    DISTAL_MAX,
    DISTAL_VELOCITY_MAX,
    HAND_BASE_LINK,
    HAND_FRAME,
    HAND_MODEL,
    PROXIMAL_EFFORT_MAX,
    PROXIMAL_MAX,
    PROXIMAL_VELOCITY_MAX,
    SPREAD_EFFORT_MAX,
    SPREAD_MAX,
    SPREAD_VELOCITY_MAX,
)


@dataclass(frozen=True)
class BH282Dimensions:
    """Lengths [m] and angles [rad] of the hand; sources in sdf/barrett/README.md."""

    aw: float = 0.025          # palm centre to spread axis (fingers 1, 2)
    a1: float = 0.050          # spread axis to proximal joint
    a2: float = 0.070          # proximal link: proximal joint to distal joint
    a3: float = 0.050          # distal link: distal joint to fingertip
    dw: float = 0.084          # wrist mounting face to the plane of the proximal joint axes
    d3: float = 0.0095         # fingertip offset towards the pad side
    phi3: float = math.radians(42.0)  # distal link's built-in bend at joint value 0
    palm_radius: float = 0.045
    finger_width: float = 0.020
    proximal_thickness: float = 0.020
    distal_back: float = 0.009  # distal box extends this far to the back (non-pad) side
    knuckle_length: float = 0.015


@dataclass(frozen=True)
class BH282Masses:
    """Link masses [kg]; total 0.98 kg as on the BH8-282 spec sheet, split by this project."""

    palm: float = 0.64
    knuckle: float = 0.03
    proximal: float = 0.06
    distal: float = 0.07 / 3.0


SPREAD_LIMITS = sx.JointLimits(0.0, SPREAD_MAX, SPREAD_VELOCITY_MAX, SPREAD_EFFORT_MAX,
                               damping=0.05)
PROXIMAL_LIMITS = sx.JointLimits(0.0, PROXIMAL_MAX, PROXIMAL_VELOCITY_MAX, PROXIMAL_EFFORT_MAX,
                                 damping=0.05)
DISTAL_LIMITS = sx.JointLimits(0.0, DISTAL_MAX, DISTAL_VELOCITY_MAX, DISTAL_EFFORT_MAX,
                               damping=0.05)

FINGER_R = (-1, 1, 0)
FINGER_J = (1, 1, -1)
_HAND_RGBA = (0.25, 0.25, 0.27, 1.0)
_PAD_RGBA = (0.12, 0.12, 0.12, 1.0)


def _box_link(name: str, mass: float, size: tuple[float, float, float],
              centre: tuple[float, float, float], p: tuple[float, ...], parent: str,
              rgba: tuple[float, ...]) -> str:
    geom = sx.box(size)
    pc = (*centre, 0.0, 0.0, 0.0)
    body = [sx.collision(f"{name}_collision", geom, pc),
            sx.visual(f"{name}_visual", geom, rgba, pc)]
    return sx.link(name, sx.box_inertia(mass, size, centre), body, p, parent)


def _finger_xml(k: int, dims: BH282Dimensions, masses: BH282Masses,
                distal_coupled: bool = True) -> list[str]:
    r, j = FINGER_R[k - 1], FINGER_J[k - 1]
    base, knuckle = HAND_BASE_LINK, f"bh_finger_{k}1_link"
    proximal, distal = f"bh_finger_{k}2_link", f"bh_finger_{k}3_link"
    kl, w, t = dims.knuckle_length, dims.finger_width, dims.proximal_thickness
    parts = [
        _box_link(knuckle, masses.knuckle, (kl, t, w), (dims.a1 - kl / 2, 0.0, 0.0),
                  (r * dims.aw, 0.0, dims.dw, 0.0, 0.0, -j * math.pi / 2), base, _HAND_RGBA),
        _box_link(proximal, masses.proximal, (dims.a2, t, w), (dims.a2 / 2, 0.0, 0.0),
                  (dims.a1, 0.0, 0.0, math.pi / 2, 0.0, 0.0), knuckle, _HAND_RGBA),
    ]
    thick = dims.d3 + dims.distal_back
    centre = (dims.a3 / 2, (dims.d3 - dims.distal_back) / 2, 0.0)
    parts.append(_box_link(distal, masses.distal, (dims.a3, thick, w), centre,
                           (dims.a2, 0.0, 0.0, 0.0, 0.0, dims.phi3), proximal, _PAD_RGBA))
    parts.append(sx.frame(f"bh_finger_{k}_tip", distal, (dims.a3, dims.d3, 0.0, 0.0, 0.0, 0.0)))
    if r == 0:
        parts.append(sx.fixed_joint(f"bh_j{k}1_joint", base, knuckle))
    else:
        mimic = ("bh_j11_joint", 1.0, 0.0) if k == 2 else None
        parts.append(sx.revolute_joint(f"bh_j{k}1_joint", base, knuckle, (0, 0, r),
                                       SPREAD_LIMITS, mimic))
    parts.append(sx.revolute_joint(f"bh_j{k}2_joint", knuckle, proximal, (0, 0, 1),
                                   PROXIMAL_LIMITS))
    distal_mimic = (f"bh_j{k}2_joint", DISTAL_COUPLING, 0.0) if distal_coupled else None
    parts.append(sx.revolute_joint(f"bh_j{k}3_joint", proximal, distal, (0, 0, 1), DISTAL_LIMITS,
                                   distal_mimic))
    return parts


def hand_link_names() -> tuple[str, ...]:
    return (HAND_BASE_LINK,) + tuple(
        f"bh_finger_{k}{s}_link" for k in (1, 2, 3) for s in (1, 2, 3))


def bh282_sdf(dims: BH282Dimensions = BH282Dimensions(),
              masses: BH282Masses = BH282Masses(), distal_coupled: bool = True) -> str:
    """The complete BH8-282 SDF document as text.

    ``distal_coupled=False`` writes the TorqueSwitch variant (``bh282_torqueswitch.sdf``): the
    distal joints are independent (no ``drake:mimic``), so that the simulated hand driver can
    couple them to their proximal joints itself and let them keep closing after breakaway. The
    spread coupling F2 = F1 is kept.
    """
    palm_len = dims.dw
    geom = sx.cylinder(dims.palm_radius, palm_len)
    pc = (0.0, 0.0, palm_len / 2, 0.0, 0.0, 0.0)
    palm_body = [sx.collision("bh_base_link_collision", geom, pc),
                 sx.visual("bh_base_link_visual", geom, _HAND_RGBA, pc)]
    body = [sx.link(HAND_BASE_LINK,
                    sx.cylinder_inertia(masses.palm, dims.palm_radius, palm_len, pc[:3]),
                    palm_body)]
    body.append(sx.frame(HAND_FRAME, HAND_BASE_LINK, (0.0, 0.0, dims.dw, 0.0, 0.0, 0.0)))
    for k in (1, 2, 3):
        body.extend(_finger_xml(k, dims, masses, distal_coupled))
    body.append(sx.filter_group_xml("bh_hand_internal", hand_link_names()))
    variant = "" if distal_coupled else (
        " TorqueSwitch variant: distal joints not coupled (the hand driver couples them).")
    return sx.model_document(
        HAND_MODEL, body, header_comment="Generated by apps/make_models.py from "
        "cell/authoring/barrett.py; do not edit by hand." + variant)


def total_mass(masses: BH282Masses = BH282Masses()) -> float:
    return float(masses.palm + 3 * (masses.knuckle + masses.proximal + masses.distal))

