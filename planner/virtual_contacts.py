"""GraspIt!-style virtual contacts on the Barrett hand, for the simulated-annealing energy.

GraspIt! places fixed "virtual contacts" on the palm and on every finger link's inner surface and
scores a pre-grasp by how close and how well aligned they are with the object. Here the 16
contacts are placed on the hand's collision geometry read from its SDF (one source of geometry):

- palm (``bh_base_link``): 4 points on the top face of the base cylinder (the palm plane, z = 0
  of the hand frame H), at (+-0.45 r, +-0.27 r) in the face plane with r the cylinder radius
  (+-20 mm, +-12 mm for the BH8-282): clear of the knuckle links at every spread (their boxes
  start 35 mm from the knuckle axes in the current SDF); outward normal +z (approach direction);
- each finger's proximal and distal link (``bh_finger_{k}2_link``, ``bh_finger_{k}3_link``):
  2 points on the pad face (+y side of the link's collision box, the side facing the palm when
  the finger closes) at 30 % and 80 % of the box length along the link's +x axis, centred
  across the pad; outward normal +y of the link.

Contacts are stored in their link frames and posed in batch with the link poses X_OL.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.barrett import HAND_BASE_LINK
from planner.errors import GraspInputError
from planner.hand import PlannerHand


@dataclass(frozen=True)
class VirtualContactConfig:
    """palm_points: (x, y) positions on the palm face as fractions [-] of the base cylinder's
    radius; pad_fractions: positions [-] along each proximal / distal collision box's length
    (0 = box start, 1 = box end along +x); palm_link: link carrying the palm face."""

    palm_points: tuple[tuple[float, float], ...] = ((0.45, 0.27), (0.45, -0.27), (-0.45, 0.27),
                                                    (-0.45, -0.27))
    pad_fractions: tuple[float, ...] = (0.3, 0.8)
    palm_link: str = HAND_BASE_LINK


@dataclass(frozen=True)
class VirtualContacts:
    """V contacts: link index (into ``PlannerHand.link_names``), point and outward unit normal in
    that link's frame [m], and a name each (``palm0``, ``f1_prox0``, ...)."""

    link: np.ndarray
    points_local: np.ndarray
    normals_local: np.ndarray
    names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.link)

    def pose(self, link_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, outward normals and link x axes (B x V x 3 each, in O) of the contacts on B
        posed hands (link_poses: B x L x 4 x 4 in O)."""
        X = link_poses[:, self.link]  # B x V x 4 x 4
        R = X[..., :3, :3]
        points = np.einsum("bvij,vj->bvi", R, self.points_local) + X[..., :3, 3]
        normals = np.einsum("bvij,vj->bvi", R, self.normals_local)
        return points, normals, R[..., :, 0].copy()


def barrett_virtual_contacts(hand: PlannerHand,
                             config: VirtualContactConfig = VirtualContactConfig()
                             ) -> VirtualContacts:
    """The virtual contacts described in the module docstring, from the hand's SDF geometry."""
    links, points, normals, names = [], [], [], []
    palm = hand.link_names.index(config.palm_link)
    top, radius = _palm_face(hand, config.palm_link)
    for i, (fx, fy) in enumerate(config.palm_points):
        links.append(palm)
        points.append(top + np.array([fx * radius, fy * radius, 0.0]))
        normals.append(np.array([0.0, 0.0, 1.0]))
        names.append(f"palm{i}")
    for k, chain in enumerate(hand.fingers, start=1):
        for part, li in (("prox", chain.proximal), ("dist", chain.distal)):
            start, length, pad_y = _pad_face(hand, hand.link_names[li])
            for i, frac in enumerate(config.pad_fractions):
                links.append(li)
                points.append(np.array([start + frac * length, pad_y, 0.0]))
                normals.append(np.array([0.0, 1.0, 0.0]))
                names.append(f"f{k}_{part}{i}")
    return VirtualContacts(np.array(links), np.array(points), np.array(normals), tuple(names))


def _single_collision(hand: PlannerHand, link: str, shape: str):
    geoms = [c for c in hand.spec.collisions.get(link, ()) if c.shape == shape]
    if len(geoms) != 1:
        raise GraspInputError(f"Virtual contacts need exactly one {shape} collision on {link}, "
                              f"found {len(geoms)}; links: {list(hand.link_names)}.")
    c = geoms[0]
    if not np.allclose(c.X_LG[:3, :3], np.eye(3), atol=1e-9):
        raise GraspInputError(f"The {shape} collision of {link} is rotated in its link frame; "
                              "virtual contacts expect it axis-aligned.")
    return c


def _palm_face(hand: PlannerHand, link: str) -> tuple[np.ndarray, float]:
    """Centre of the top (+z) face of the palm cylinder in its link frame [m], and its radius."""
    c = _single_collision(hand, link, "cylinder")
    radius, length = c.params
    return c.X_LG[:3, 3] + np.array([0.0, 0.0, length / 2]), float(radius)


def _pad_face(hand: PlannerHand, link: str) -> tuple[float, float, float]:
    """Start x, length along x and the +y face's y [m] of a finger link's collision box."""
    c = _single_collision(hand, link, "box")
    size, centre = np.asarray(c.params), c.X_LG[:3, 3]
    return float(centre[0] - size[0] / 2), float(size[0]), float(centre[1] + size[1] / 2)
