"""Contacts between posed hands and an object, point, line or face.

Every link (the palm included) is queried coarse to fine (:mod:`planner.proximity`). A link is
in contact when the exact signed distance of its closest surface sample is within
``contact_distance``. Its contact patch is the set of its samples within ``patch_tolerance`` of
that closest one. Each patch is classified by its extent in the tangent plane of the object at
the patch centroid:

- a **point** (both extents below ``point_extent``): one contact, at the object point closest to
  the patch centroid;
- a **line** (only the minor extent below it, e.g. a finger edge or a pad across a thin rod):
  its two end samples;
- a **face** (e.g. a pad or the palm flat on a box face): 3 or 4 corners of the patch's convex
  hull: the ends of its longest chord and the hull vertex farthest from that chord on each side
  (a side closer than half ``point_extent`` adds none).

Each contact sits at the object point closest to its sample (exact query), pushes along the
inward normal there, and orients its friction pyramid by the link's x axis (so it turns with
the grasp). A face contact therefore resists torsion about its normal and tilting, as GraspIt!'s
multi-point contact regions do, instead of acting as one point.

Thresholds: ``contact_distance`` 2 mm is close-hand's stop distance (0.5 mm) plus the signed-
distance grid's interpolation error (about half a 2.5 mm cell) with margin, so every finger that
close-hand stopped on the object counts as touching it, and nothing 2 mm away is mistaken for
contact at the hand's scale (links 2 cm thick). ``patch_tolerance`` 0.5 mm equals the stop
distance, and is about how far the twin's compliant pads sink into an object under a grasp
force: with the hydroelastic pressure E d / h (pad modulus E = 5 MPa, half-thickness h = 1 cm), a
finger pressing 10 N on a 37 mm-radius ball sinks d = sqrt(F h / (pi E R)) = 0.4 mm, a patch of
radius sqrt(2 R d) = 5.5 mm; a flat face touches over all of it. ``point_extent`` 2 mm is half the
surface sample spacing, below which a patch cannot be told from a point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.hand import PlannerHand
from planner.proximity import sample_distances, transform_points
from planner.quality import tangent_basis
from planner.sdf_grid import ObjectSdf

PATCH_KINDS = ("point", "line", "face")


@dataclass(frozen=True)
class ContactDetectionConfig:
    """contact_distance [m]: a link whose closest sample is within this signed distance of the
    object is in contact (negative distances, penetrating, count too); patch_tolerance [m]:
    samples this much farther than a link's closest one still belong to its contact patch;
    point_extent [m]: a patch narrower than this along an axis has no extent along it;
    extreme_points: False gives one contact per link (at the patch centroid) as a point-contact
    model. See the module docstring for why these values."""

    contact_distance: float = 0.002
    patch_tolerance: float = 0.0005
    point_extent: float = 0.002
    extreme_points: bool = True


@dataclass(frozen=True)
class LinkProximity:
    """Per grasp and link (B x L): signed distance [m] (exact at the link's closest sample for
    links within reach of contact, else a lower bound from the sample clusters, larger than the
    contact distance), that hand sample [m] (B x L x 3, NaN where only bounded), the contact
    flag, the patch kind (index into PATCH_KINDS, -1 without contact) and the link's x axis in
    O (pyramid orientation); and the contacts of all grasps, flat: grasp index, link index,
    point on the object [m], outward normal there, signed distance [m] of its hand sample."""

    distance: np.ndarray
    hand_point: np.ndarray
    in_contact: np.ndarray
    patch_kind: np.ndarray
    link_x_axis: np.ndarray
    contact_grasp: np.ndarray
    contact_link: np.ndarray
    contact_point: np.ndarray
    contact_normal: np.ndarray
    contact_distance: np.ndarray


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
                   config: ContactDetectionConfig = ContactDetectionConfig()) -> LinkProximity:
    B, L = link_poses.shape[:2]
    # Grid distances may differ from exact ones by about half a cell: query generously.
    reach = config.contact_distance + config.patch_tolerance + sdf.spacing
    sd = sample_distances(hand, sdf, link_poses, reach)
    distance = sd.minimum.copy()
    hand_point = np.full((B, L, 3), np.nan)
    kind = np.full((B, L), -1)
    x_axis = link_poses[:, :, :3, 0].copy()
    # Pass 1: each near link's closest sample, its exact distance (one query for all links).
    near_links = []
    for li, samples in enumerate(sd.links):
        near = np.flatnonzero(sd.near[samples.rows, li])
        if len(near):
            rows, d = samples.rows[near], samples.distance[near]
            points = transform_points(link_poses[rows, li], hand.link_points(li))
            hand_point[rows, li] = points[np.arange(len(rows)), np.argmin(d, axis=1)]
            near_links.append((li, rows, d, points))
    touching = np.zeros((B, L), dtype=bool)
    if near_links:
        r_all = np.concatenate([rows for _, rows, _, _ in near_links])
        l_all = np.concatenate([np.full(len(rows), li) for li, rows, _, _ in near_links])
        distance[r_all, l_all] = sdf.exact(hand_point[r_all, l_all]).distance
        touching[r_all, l_all] = distance[r_all, l_all] <= config.contact_distance
    # Pass 2: the patches of touching links and their contact samples.
    patches = []
    for li, rows, d, points in near_links:
        t = touching[rows, li]
        if np.any(t):
            rows, d, points = rows[t], d[t], points[t]
            patch = d <= d.min(axis=1, keepdims=True) + config.patch_tolerance
            w = patch.astype(float)
            centroid = np.einsum("np,npi->ni", w, points) / w.sum(axis=1)[:, None]
            patches.append((li, rows, points, patch, centroid))
    normals = (sdf.exact(np.vstack([p[4] for p in patches])).normal if patches and
               config.extreme_points else None)
    flat: list[tuple[np.ndarray, ...]] = []
    start = 0
    for li, rows, points, patch, centroid in patches:
        normal = None if normals is None else normals[start:start + len(rows)]
        start += len(rows)
        k, grasp, sample = _patch_contacts(points, patch, centroid, normal, x_axis[rows, li],
                                           config)
        kind[rows, li] = k
        flat.append((rows[grasp], np.full(len(grasp), li), sample))
    if flat:
        grasp = np.concatenate([f[0] for f in flat])
        link = np.concatenate([f[1] for f in flat])
        samples = np.vstack([f[2] for f in flat])
        order = np.lexsort((link, grasp))  # grasp by grasp, links in order
        grasp, link, samples = grasp[order], link[order], samples[order]
        at = sdf.exact(samples)
        point, normal, dist = at.closest, at.normal, at.distance
    else:
        grasp = link = np.zeros(0, dtype=int)
        point = normal = np.zeros((0, 3))
        dist = np.zeros(0)
    return LinkProximity(distance, hand_point, kind >= 0, kind, x_axis, grasp, link, point,
                         normal, dist)


_DIRECTIONS = np.stack([np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)],
                       axis=1)


def _patch_contacts(points: np.ndarray, patch: np.ndarray, centroid: np.ndarray,
                    normal: np.ndarray | None, x_axis: np.ndarray, config: ContactDetectionConfig):
    """Patch kind per link (n) and its contact samples: (kind n, grasp row m, sample m x 3).

    In the tangent plane at the patch centroid: the patch samples extreme along 16 directions
    (vertices of its convex hull), their farthest pair a-b (the patch's length), and on each
    side of the line a-b the candidate farthest from it (its width). A short a-b is a point, a
    narrow patch a line (a, b), else a face (a, b and the one or two side points)."""
    n = len(points)
    if not config.extreme_points or normal is None:
        return np.zeros(n, dtype=int), np.arange(n), centroid
    # Only the patch's samples matter: gather them (padded to the largest patch).
    width = int(patch.sum(axis=1).max())
    keep = np.argsort(~patch, axis=1, kind="stable")[:, :width]
    rows_n = np.arange(n)[:, None]
    points, patch = points[rows_n, keep], patch[rows_n, keep]
    t1, t2 = tangent_basis(normal, x_axis)
    rel = points - centroid[:, None, :]
    s = np.stack([np.einsum("npi,ni->np", rel, t1), np.einsum("npi,ni->np", rel, t2)], axis=2)
    along = np.where(patch[:, :, None], s @ _DIRECTIONS.T, -np.inf)  # n x P x 16
    cand = np.argmax(along, axis=1)  # n x 16 sample indices on the hull
    rows = np.arange(n)[:, None]
    c2 = s[rows, cand]  # n x 16 x 2
    pair = np.linalg.norm(c2[:, :, None] - c2[:, None], axis=3)
    flat = np.argmax(pair.reshape(n, -1), axis=1)
    ia, ib = flat // 16, flat % 16
    a, b = c2[np.arange(n), ia], c2[np.arange(n), ib]
    length = pair.reshape(n, -1)[np.arange(n), flat]
    u = (b - a) / np.maximum(length, 1e-12)[:, None]
    side = (c2 - a[:, None]) @ np.array([[0.0, 1.0], [-1.0, 0.0]])  # perpendicular, rotated u
    offset = np.einsum("nki,ni->nk", side, u)
    ic, id_ = np.argmax(offset, axis=1), np.argmin(offset, axis=1)
    left, right = offset[np.arange(n), ic], -offset[np.arange(n), id_]
    kind = np.where(length < config.point_extent, 0,
                    np.where(left + right < config.point_extent, 1, 2))
    out_rows, picks = [], []
    for r in range(n):
        if kind[r] == 0:
            out_rows.append(r)
            picks.append(centroid[r])
            continue
        chosen = [ia[r], ib[r]]
        if kind[r] == 2:
            chosen += [k for k, o in ((ic[r], left[r]), (id_[r], right[r]))
                       if o >= 0.5 * config.point_extent]
        for c in dict.fromkeys(int(cand[r, k]) for k in chosen):
            out_rows.append(r)
            picks.append(points[r, c])
    return kind, np.array(out_rows, dtype=int), np.array(picks)


def grasp_contacts(prox: LinkProximity, i: int) -> GraspContacts:
    """The contacts of grasp ``i`` from a :class:`LinkProximity`."""
    lo, hi = np.searchsorted(prox.contact_grasp, [i, i + 1])
    link = prox.contact_link[lo:hi]
    return GraspContacts(prox.contact_point[lo:hi], prox.contact_normal[lo:hi], link,
                         prox.contact_distance[lo:hi], prox.link_x_axis[i, link])


def all_grasp_contacts(prox: LinkProximity) -> list[GraspContacts]:
    """The contacts of every grasp, in order."""
    return [grasp_contacts(prox, i) for i in range(len(prox.distance))]
