"""The simulated D435 sees the object and the board; its exact depth (noise off) is the true
distance. The depth noise itself: tests/station/test_depth_noise.py."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_erosion

from station.scenario import load_scenario
from station.twin.runner import StationSimulation

DEPTH_TOLERANCE = 0.005  # [m]


def _ray_cylinder(origin, direction, radius, half_height) -> np.ndarray:
    """Smallest positive ray parameter hitting a z-axis cylinder at the origin (inf: miss)."""
    ox, oy, oz = origin.T
    dx, dy, dz = direction.T
    hits = np.full(len(origin), np.inf)
    a, b = dx**2 + dy**2, 2 * (ox * dx + oy * dy)
    c = ox**2 + oy**2 - radius**2
    disc = b**2 - 4 * a * c
    ok = disc >= 0
    t_side = np.where(ok, (-b - np.sqrt(np.where(ok, disc, 0))) / (2 * a), np.inf)
    side_ok = ok & (np.abs(oz + t_side * dz) <= half_height) & (t_side > 0)
    hits = np.where(side_ok, t_side, hits)
    for cap in (half_height, -half_height):
        t_cap = (cap - oz) / dz
        inside = (ox + t_cap * dx) ** 2 + (oy + t_cap * dy) ** 2 <= radius**2
        hits = np.where(inside & (t_cap > 0) & (t_cap < hits), t_cap, hits)
    return hits


def test_camera_sees_object_and_board_with_true_depth():
    scenario = load_scenario("default")
    scenario.depth_noise.enabled = False
    sim = StationSimulation(scenario)
    sim.advance(0.15)
    label = np.asarray(sim.read("sim.camera0.label_image").data[:, :, 0])
    depth = np.asarray(sim.read("camera0.depth_image_32f").data[:, :, 0])
    plant = sim.plant
    object_id = int(plant.GetBodyByName(scenario.object.name).index())
    board_id = int(plant.GetBodyByName("charuco_board").index())
    assert (label == object_id).sum() >= 500
    assert (label == board_id).sum() >= 500

    camera = scenario.cameras["camera0"]
    intrinsics = camera.MakeCameras()[1].core().intrinsics()
    assert intrinsics.focal_x() == 615.0 and intrinsics.width() == 640
    mask = binary_erosion(label == object_id, iterations=2)
    v, u = np.nonzero(mask)
    rays_C = np.stack([(u - intrinsics.center_x()) / intrinsics.focal_x(),
                       (v - intrinsics.center_y()) / intrinsics.focal_y(),
                       np.ones(len(u))], axis=1)
    X_OC = sim.object_pose().inverse() @ sim.read("camera0.X_WC")
    origin = np.tile(X_OC.translation(), (len(u), 1))
    direction = rays_C @ X_OC.rotation().matrix().T
    t = _ray_cylinder(origin, direction, 0.03, 0.075)  # cylinder_r3_h15
    assert np.isfinite(t).mean() > 0.99
    hit = np.isfinite(t)
    assert np.abs(depth[v[hit], u[hit]] - t[hit]).max() < DEPTH_TOLERANCE
