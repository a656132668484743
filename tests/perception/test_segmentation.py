"""Object segmentation (perception) on the twin's renders, scored against the label
image (ground truth used only here): point precision and recall >= 95 % per object."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from cell.paths import REPO_ROOT
from objects import (
    PRIMITIVES,
    CollisionConfig,
    EgadConfig,
    ObjectSetConfig,
    find_object,
    load_manifest,
    materialize_objects,
    primitive_mesh,
)
from perception import (
    ClusterConfig,
    CropConfig,
    PerceptionConfigError,
    PerceptionError,
    RansacConfig,
    SegmentationConfig,
    SegmentationInputError,
    euclidean_clusters,
    fit_table_plane,
    segment_object,
    valid_depth,
)
from perception.config import DEFAULT_X_WB, board_footprint
from perception.twin import (
    label_precision_recall,
    object_vertices,
    render_twin_frame,
    resting_pose_yaml,
)
from station.scenario import load_scenario, transform_matrix
from station.scene_object import ObjectPlacementError

_log = logging.getLogger(__name__)

MIN_PRECISION = MIN_RECALL = 0.95
CONFIG = SegmentationConfig()
EGAD_COUNT = 4
YCB_NAMES = ("006_mustard_bottle", "025_mug")
YCB_ROOT = REPO_ROOT / "data" / "objects"


def _scenario(object_yaml: str):
    return load_scenario(data=f"object: {object_yaml}")


def _render_at_random_pose(set_name, name, vertices, seed, lying=False, root=None):
    """Render the object at a seeded resting pose (redrawn while it would touch the board)."""
    rng = np.random.default_rng(seed)
    root_yaml = f", root: {root}" if root is not None else ""
    for _ in range(20):
        pose = resting_pose_yaml(vertices, rng, lying=lying)
        try:
            return render_twin_frame(
                _scenario(f"{{set: {set_name}, name: {name}{root_yaml}, X_WO: {pose}}}"))
        except ObjectPlacementError:
            continue
    raise AssertionError(f"no free pose for {name} in 20 draws")


def _score(frame, result):
    valid = valid_depth(frame.depth, CONFIG.depth_range)
    return label_precision_recall(result.pixel_mask, frame.label, frame.object_label, valid)


def _check_object(frame, label: str):
    result = segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, CONFIG)
    assert result.success, (label, result.status)
    precision, recall = _score(frame, result)
    _log.info("%s: precision %.4f recall %.4f (%d points, %.0f ms)", label, precision, recall,
              len(result.points_W), 1e3 * result.timings["total"])
    assert precision >= MIN_PRECISION and recall >= MIN_RECALL, (label, precision, recall)
    assert result.pixel_mask.sum() == len(result.points_W)
    return result


@pytest.fixture(scope="module")
def egad_root(tmp_path_factory):
    source = tmp_path_factory.mktemp("egad_source")
    made = materialize_objects(ObjectSetConfig(
        root=source, sets=("egad",), limit=EGAD_COUNT, workers=1,
        egad=EgadConfig(count=EGAD_COUNT), collision=CollisionConfig(method="convex_hull")))
    assert made.success, made.failures
    return source


@pytest.fixture(scope="module")
def default_frame():
    return render_twin_frame(_scenario("{name: box_6x6x12, X_WO: {translation: [0.6, 0.05, "
                                       "0.0605]}}"))


@pytest.mark.parametrize("index", range(len(PRIMITIVES)), ids=[p.name for p in PRIMITIVES])
def test_primitive_at_random_pose(index):
    spec = PRIMITIVES[index]
    lying = spec.shape != "sphere" and index % 2 == 1
    frame = _render_at_random_pose("primitives", spec.name, primitive_mesh(spec).vertices,
                                   seed=100 + index, lying=lying)
    _check_object(frame, spec.name)


@pytest.mark.parametrize("index", range(EGAD_COUNT))
def test_egad_object_at_random_pose(egad_root, index):
    (record,) = [r for r in load_manifest(egad_root) if r.name.endswith(f"_{index:04d}")]
    frame = _render_at_random_pose("egad", record.name, object_vertices(record),
                                   seed=200 + index, root=egad_root)
    _check_object(frame, record.name)


@pytest.mark.parametrize("name", YCB_NAMES)
def test_ycb_object_at_random_pose(name, tmp_path):
    if not (YCB_ROOT / "manifest.csv").is_file():
        pytest.skip("data/objects missing (build with apps/make_objects.py)")
    record = find_object(name, YCB_ROOT, set_name="ycb")
    frame = _render_at_random_pose("ycb", name, object_vertices(record), seed=300,
                                   root=YCB_ROOT)
    _check_object(frame, name)


def test_no_object_on_the_table_is_a_no_object_result():
    frame = render_twin_frame(load_scenario(data="object: null"))
    result = segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, CONFIG)
    assert not result.success and result.status == "no_object"
    assert result.points_W.shape == (0, 3) and result.plane is not None
    assert abs(result.plane.offset) < 2e-3 and result.plane.normal[2] > 0.9999


def test_several_objects_largest_picked_others_reported():
    """Two renders of the same cell with one object each, composited by the per-pixel nearest
    depth: for opaque surfaces this is exactly the render of both objects together."""
    big = render_twin_frame(_scenario("{name: box_4x8x16, X_WO: {translation: [0.62, 0.10, "
                                      "0.0805], rotation: !Rpy {deg: [0, 0, 30]}}}"))
    small = render_twin_frame(_scenario("{name: sphere_r4, X_WO: {translation: [0.58, -0.08, "
                                        "0.0405]}}"))
    nearer = small.depth < big.depth
    depth = np.where(nearer, small.depth, big.depth)
    rgb = np.where(nearer[:, :, None], small.rgb, big.rgb)
    truth_big = (big.label == big.object_label) & ~nearer
    truth_small = (small.label == small.object_label) & nearer
    result = segment_object(depth, big.K, big.X_WC, rgb, CONFIG)
    assert result.success
    valid = valid_depth(depth, CONFIG.depth_range)
    precision, recall = label_precision_recall(result.pixel_mask, truth_big.astype(int), 1, valid)
    assert precision >= MIN_PRECISION and recall >= MIN_RECALL, (precision, recall)
    (other,) = result.other_clusters
    assert np.linalg.norm(other.centroid_W[:2] - [0.58, -0.08]) < 0.02
    assert abs(other.size - truth_small.sum()) <= 0.05 * truth_small.sum()
    assert result.object_cluster.size > other.size


def test_robot_in_view_is_removed_by_its_link_boxes():
    scenario = _scenario("{name: box_6x6x12, X_WO: {translation: [0.6, 0.05, 0.0605]}}")
    frame = render_twin_frame(scenario, hand_clearance=0.06)
    plain = segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, CONFIG)
    clusters = [plain.object_cluster, *plain.other_clusters]
    assert any(c.lower[2] > 0.12 for c in clusters), "the hand should be seen without boxes"
    config = dataclasses.replace(CONFIG, exclusion_boxes=frame.robot_boxes)
    result = segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, config)
    precision, recall = _score(frame, result)
    assert precision >= MIN_PRECISION and recall >= MIN_RECALL, (precision, recall)
    assert result.other_clusters == []


def test_crop_is_a_256_rgbd_window_centred_on_the_object(default_frame):
    frame = default_frame
    result = segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, CONFIG)
    crop, box = result.crop_rgbd, result.crop_box
    assert crop.shape == (256, 256, 4) and crop.dtype == np.float32 and box.scale == 1.0
    v, u = np.nonzero(result.crop_mask)
    assert abs((u.min() + u.max() + 1) / 2 - 128) <= 1
    assert abs((v.min() + v.max() + 1) / 2 - 128) <= 1
    full_v, full_u = np.nonzero(result.pixel_mask)
    inside = crop[full_v - box.v0, full_u - box.u0]
    np.testing.assert_allclose(inside[:, 3], frame.depth[full_v, full_u])
    np.testing.assert_allclose(inside[:, :3], frame.rgb[full_v, full_u, :3] / 255.0, atol=1e-6)
    small = dataclasses.replace(CONFIG, crop=CropConfig(size=32))
    shrunk = segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, small)
    assert shrunk.crop_rgbd.shape == (32, 32, 4) and shrunk.crop_box.scale < 1.0
    depth_only = segment_object(frame.depth, frame.K, frame.X_WC, None, CONFIG)
    assert depth_only.success and depth_only.crop_rgbd[..., :3].max() == 0


def test_invalid_depth_is_ignored_and_all_invalid_is_a_status(default_frame):
    frame = default_frame
    for value in (np.nan, 0.0, np.inf, -1.0):
        result = segment_object(np.full_like(frame.depth, value), frame.K, frame.X_WC)
        assert not result.success and result.status == "invalid_depth", value
    holes = frame.depth.copy()
    holes[np.random.default_rng(0).random(holes.shape) < 0.3] = np.nan
    holes[:, :40] = 0.0
    result = segment_object(holes, frame.K, frame.X_WC, frame.rgb, CONFIG)
    valid = valid_depth(holes, CONFIG.depth_range)
    precision, recall = label_precision_recall(result.pixel_mask, frame.label,
                                               frame.object_label, valid)
    assert precision >= MIN_PRECISION and recall >= MIN_RECALL
    wall = np.full_like(frame.depth, 0.8)  # fronto-parallel: a 45 deg slope in world
    assert segment_object(wall, frame.K, frame.X_WC).status == "no_table"


def test_malformed_inputs_raise_typed_errors(default_frame):
    frame = default_frame
    bad = [
        (frame.depth[0], frame.K, frame.X_WC, None),
        (frame.depth, frame.K[:2], frame.X_WC, None),
        (frame.depth, frame.K, frame.X_WC[:3], None),
        (frame.depth, frame.K, np.diag([2.0, 1.0, 1.0, 1.0]), None),
        (frame.depth, frame.K, frame.X_WC, frame.rgb[:100]),
        (np.zeros(frame.depth.shape, np.uint16), frame.K, frame.X_WC, None),
    ]
    for depth, K, X_WC, rgb in bad:
        with pytest.raises(SegmentationInputError):
            segment_object(depth, K, X_WC, rgb)
    assert issubclass(SegmentationInputError, PerceptionError)  # the package's root error
    with pytest.raises(PerceptionConfigError, match="voxel"):
        ClusterConfig(radius=0.01, voxel=0.02)
    with pytest.raises(PerceptionConfigError, match="threshold"):
        RansacConfig(threshold=0.0)


def test_segmentation_is_seeded_and_deterministic(default_frame):
    frame = default_frame
    runs = [segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb,
                           dataclasses.replace(CONFIG, seed=seed)) for seed in (0, 0, 1)]
    np.testing.assert_array_equal(runs[0].pixel_mask, runs[1].pixel_mask)
    np.testing.assert_array_equal(runs[0].plane.normal, runs[1].plane.normal)
    # Another seed refits on another random subset of the table's noisy points: the normal of a
    # least-squares plane through N = 20000 points with the depth noise's RMS s ~ 3 mm over a
    # table extent L ~ 0.5 m has a standard error ~ s sqrt(12) / (L sqrt(N)) ~ 1.5e-4, so two
    # subsets differ by ~ 2e-4; 6e-4 is three times that.
    np.testing.assert_allclose(runs[0].plane.normal, runs[2].plane.normal, atol=6e-4)
    assert abs(runs[0].plane.offset - runs[2].plane.offset) < 1e-4


def test_ransac_recovers_a_level_plane_among_outliers(rng):
    xy = rng.uniform(-0.3, 0.3, size=(6000, 2))
    tilt = np.array([0.01, -0.02])
    table = np.column_stack([xy, 0.05 + xy @ tilt + rng.normal(0, 5e-4, len(xy))])
    wall = np.column_stack([rng.uniform(-0.3, 0.3, 4000), np.full(4000, 0.2),
                            rng.uniform(0.0, 0.5, 4000)])
    fit = fit_table_plane(np.vstack([table, wall]), RansacConfig(), rng)
    expected = np.array([-tilt[0], -tilt[1], 1.0]) / np.linalg.norm([*tilt, 1.0])
    np.testing.assert_allclose(fit.plane.normal, expected, atol=2e-3)
    assert abs(fit.plane.height(np.array([[0.0, 0.0, 0.05]]))[0]) < 5e-4


def test_euclidean_clusters_split_at_gaps_larger_than_the_radius(rng):
    blob = rng.uniform(0.0, 0.03, size=(400, 3))
    config = ClusterConfig(radius=0.01, voxel=0.003, min_points=50)
    apart = euclidean_clusters(np.vstack([blob, blob + [0.05, 0, 0], blob[:20] + 1.0]), config)
    assert [len(c) for c in apart] == [400, 400]
    touching = euclidean_clusters(np.vstack([blob, blob + [0.035, 0, 0]]), config)
    assert [len(c) for c in touching] == [800]


def test_default_board_region_matches_the_scenario_board():
    X_WB = transform_matrix(load_scenario().board.X_WB)
    np.testing.assert_allclose(X_WB, np.array(DEFAULT_X_WB), atol=1e-12)
    region = board_footprint(X_WB)
    assert region.x[0] < 0.19 and region.x[1] > 0.49 and region.y[0] < -0.21 and region.y[1] > 0.01


def test_no_object_says_where_the_points_went(default_frame):
    """The box stands at x = 0.6 m; a workspace that ends at x = 0.5 m finds only the table,
    and the result names the box, the points left in it and the cluster outside it."""
    from dataclasses import replace

    from perception.config import AxisAlignedBox

    narrow = replace(CONFIG, workspace=AxisAlignedBox(x=(0.20, 0.50), y=(-0.40, 0.40),
                                                      z=(-0.05, 0.40)))
    result = segment_object(default_frame.depth, default_frame.K, default_frame.X_WC,
                            default_frame.rgb, narrow)
    assert not result.success and result.status == "no_object"
    assert "workspace box (x 0.20..0.50, y -0.40..0.40, z -0.05..0.40 m)" in result.detail
    centre = result.detail.split("outside it has ")[1]
    x, y, z = (float(v) for v in centre.split("(")[1].split(")")[0].split(","))
    assert abs(x - 0.6) < 0.04 and abs(y - 0.05) < 0.04 and 0.02 < z < 0.12, result.detail
    assert segment_object(default_frame.depth, default_frame.K, default_frame.X_WC,
                          default_frame.rgb, CONFIG).detail == ""
