"""Contacts between posed hands and an object.

For every link of every grasp: the exact signed distance of the link's closest surface sample is
the link's distance; the samples within ``patch_tolerance`` of it form its contact patch, and
the object point closest to the patch centroid (exact query) with the object's outward normal
there is the contact. The centroid keeps face-on-face contacts at the patch centre instead of at
whichever sample the grid happens to rank first. A link makes a contact when that distance is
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
    """contact_distance [m]: a link whose patch is within this signed distance of the object is
    in contact (negative distances, penetrating, count too); patch_tolerance [m]: samples this
    much farther than a link's closest one still belong to its contact patch."""

    contact_distance: float = 0.002
    patch_tolerance: float = 0.0005


@dataclass(frozen=True)
class LinkProximity:
    """Per grasp and link (B x L): signed distance [m] (exact, at the link's closest sample),
    that hand sample [m] (B x L x 3), the contact point on the object (closest to the patch
    centroid) and the object's outward normal there, the link's x axis in O (pyramid
    orientation), and the contact flag."""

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
    hand_point = np.empty((B, L, 3))
    centroid = np.empty((B, L, 3))
    rows = np.arange(B)
    for li in range(L):
        cols = np.flatnonzero(hand.point_link == li)
        dl = d[:, cols]
        hand_point[:, li] = points[rows, cols[np.argmin(dl, axis=1)]]
        patch = dl <= dl.min(axis=1, keepdims=True) + config.patch_tolerance
        centroid[:, li] = (np.einsum("bp,bpi->bi", patch, points[:, cols])
                           / patch.sum(axis=1, keepdims=True))
    distance = sdf.exact(hand_point.reshape(-1, 3)).distance.reshape(B, L)
    at_patch = sdf.exact(centroid.reshape(-1, 3))
    return LinkProximity(distance, hand_point, at_patch.closest.reshape(B, L, 3),
                         at_patch.normal.reshape(B, L, 3), link_poses[:, :, :3, 0].copy(),
                         distance <= config.contact_distance)


def grasp_contacts(prox: LinkProximity, i: int) -> GraspContacts:
    """The contacts of grasp ``i`` from a :class:`LinkProximity`."""
    m = prox.in_contact[i]
    return GraspContacts(prox.object_point[i, m], prox.normal[i, m], np.flatnonzero(m),
                         prox.distance[i, m], prox.link_x_axis[i, m])
