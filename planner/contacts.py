"""Contacts between posed hands and an object.

For every link of every grasp: the link's surface sample closest to the object (grid distance),
refined by an exact query on the object mesh, gives the link's closest object point, signed
distance and the object's outward normal there. A link makes a contact when that distance is
within ``contact_distance``; the contact sits at the object's closest point, pushes along the
inward normal, and its friction pyramid is oriented by the link's x axis (so it turns with the
grasp).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf


@dataclass(frozen=True)
class ContactConfig:
    """contact_distance [m]: a link whose closest sample is within this signed distance of the
    object is in contact (negative distances, penetrating, count too)."""

    contact_distance: float = 0.002


@dataclass(frozen=True)
class LinkProximity:
    """Per grasp and link (B x L): signed distance [m] (exact, at the link's closest sample),
    that hand sample and its closest object point [m] (B x L x 3), the object's outward normal
    there, the link's x axis in O (pyramid orientation), and the contact flag."""

    distance: np.ndarray
    hand_point: np.ndarray
    object_point: np.ndarray
    normal: np.ndarray
    link_x_axis: np.ndarray
    in_contact: np.ndarray


@dataclass(frozen=True)
class GraspContacts:
    """The contacts of one grasp, in O: points on the object [m], outward normals, link index
    (into ``PlannerHand.link_names``), signed distance [m], pyramid reference axis."""

    points: np.ndarray
    normals: np.ndarray
    link: np.ndarray
    distance: np.ndarray
    tangent_ref: np.ndarray


def link_proximity(hand: PlannerHand, sdf: ObjectSdf, link_poses: np.ndarray,
                   config: ContactConfig = ContactConfig()) -> LinkProximity:
    B, L = link_poses.shape[:2]
    points = hand.surface_points(link_poses)  # B x P x 3
    d = sdf.distance(points.reshape(-1, 3)).reshape(B, -1)
    best = np.empty((B, L), dtype=np.int64)
    for li in range(L):
        cols = np.flatnonzero(hand.point_link == li)
        best[:, li] = cols[np.argmin(d[:, cols], axis=1)]
    hand_point = np.take_along_axis(points, best.reshape(B, L, 1).repeat(3, axis=2), axis=1)
    exact = sdf.exact(hand_point.reshape(-1, 3))
    distance = exact.distance.reshape(B, L)
    return LinkProximity(distance, hand_point, exact.closest.reshape(B, L, 3),
                         exact.normal.reshape(B, L, 3), link_poses[:, :, :3, 0].copy(),
                         distance <= config.contact_distance)


def grasp_contacts(prox: LinkProximity, i: int) -> GraspContacts:
    """The contacts of grasp ``i`` from a :class:`LinkProximity`."""
    m = prox.in_contact[i]
    return GraspContacts(prox.object_point[i, m], prox.normal[i, m], np.flatnonzero(m),
                         prox.distance[i, m], prox.link_x_axis[i, m])
