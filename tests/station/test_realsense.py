"""RealSense capture with no camera: a software device's frames of a known scene (a plane at 0.8 m
with a square plate 0.2 m in front of it) are recorded with ``rs.recorder`` and played back through
the capture system's ``rs.pipeline`` path."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pyrealsense2")

from pydrake.math import RigidTransform, RollPitchYaw  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, ImageRgba8U  # noqa: E402

from station.errors import StationError  # noqa: E402
from station.hardware.realsense import (  # noqa: E402
    RealSenseCamera,
    RealSenseConfig,
    RealSenseConfigError,
    RealSenseDeviceNotFoundError,
    RealSenseFilters,
    RealSenseStream,
    RealSenseTimeoutError,
    StreamIntrinsics,
    assess_depth,
    select_serial,
)
from station.ports import CAMERA_PORTS, SIM_PREFIX  # noqa: E402
from station.standins.realsense_recording import SyntheticStreams, write_recording  # noqa: E402

W, H = 640, 480
PLANE_Z, PLATE_Z, PLATE_HALF = 0.8, 0.6, 0.06  # [m] in the depth camera's frame
BASELINE = 0.025  # [m] depth camera origin in the colour camera, along +x
DEPTH_UNITS = 0.0005  # [m/count], not the D435 default, to prove the device's scale is used
COLOR = StreamIntrinsics(W, H, 615.0, 615.0, 320.0, 240.0)
DEPTH = StreamIntrinsics(W, H, 390.0, 390.0, 318.0, 242.0)
RED, GREY = (200, 30, 30), (120, 120, 120)
TIMEOUT_MS = 200
N_FRAMES = 5  # in the scene recording


def _X_CD(R=np.eye(3)) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3], X[0, 3] = R, BASELINE
    return X


def _rays(intr: StreamIntrinsics) -> np.ndarray:
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(float)
    return np.stack([(u - intr.ppx) / intr.fx, (v - intr.ppy) / intr.fy, np.ones_like(u)], -1)


def _scene(holes: float = 0.0, seed: int = 0):
    """(rgb seen by the colour camera, depth [m] seen by the depth camera) of the scene."""
    rays = _rays(DEPTH)
    on_plate = (np.abs(rays[..., 0] * PLATE_Z) <= PLATE_HALF) & (
        np.abs(rays[..., 1] * PLATE_Z) <= PLATE_HALF)
    depth = np.where(on_plate, PLATE_Z, PLANE_Z)
    if holes:
        depth[np.random.default_rng(seed).random(depth.shape) < holes] = 0.0
    p_D = _rays(COLOR) * PLATE_Z - np.array([BASELINE, 0.0, 0.0])  # colour rays at the plate
    plate_C = (np.abs(p_D[..., 0]) <= PLATE_HALF) & (np.abs(p_D[..., 1]) <= PLATE_HALF)
    rgb = np.where(plate_C[..., None], np.array(RED, np.uint8), np.array(GREY, np.uint8))
    return rgb.astype(np.uint8), depth


def _streams(X_CD=None) -> SyntheticStreams:
    return SyntheticStreams(color=COLOR, depth=DEPTH, X_CD=_X_CD() if X_CD is None else X_CD,
                            depth_units_m=DEPTH_UNITS, serial="012345678901")


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    root = tmp_path_factory.mktemp("realsense")
    scene = _scene()
    paths = {"scene": root / "scene.db3", "holes": root / "holes.db3", "zero": root / "zero.db3"}
    assert write_recording(paths["scene"], [scene] * N_FRAMES, _streams()) == N_FRAMES
    write_recording(paths["holes"], [_scene(0.1, seed) for seed in range(3)], _streams())
    write_recording(paths["zero"], [(scene[0], np.zeros((H, W)))] * 4, _streams())
    return paths


def _config(path, **kwargs) -> RealSenseConfig:
    return RealSenseConfig(recording=str(path), timeout_ms=TIMEOUT_MS, **kwargs)


def _grab_all(stream) -> list:
    """Every frameset up to the end of the recording (rs.pipeline playback can skip one under
    CPU load, so tests do not rely on consecutive frame numbers)."""
    frames = []
    with pytest.raises(RealSenseTimeoutError, match=f"{TIMEOUT_MS} ms"):
        while len(frames) < 100:
            frames.append(stream.grab())
    return frames


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_playback_gives_metric_depth_aligned_to_colour(recordings):
    with RealSenseStream(_config(recordings["scene"])) as stream:
        info, frame = stream.info, stream.grab()
    assert info.depth_scale_m == pytest.approx(DEPTH_UNITS, rel=1e-6)
    assert info.serial == "012345678901"
    assert (info.color.fx, info.color.ppx, info.color.ppy) == (615.0, 320.0, 240.0)
    assert (info.depth.fx, info.depth.ppx, info.depth.ppy) == (390.0, 318.0, 242.0)
    np.testing.assert_allclose(info.X_CD, _X_CD(), atol=1e-7)
    assert frame.valid and frame.status == "ok" and frame.frame_number >= 0
    assert frame.depth_m.dtype == np.float32 and frame.depth_m.shape == (H, W)
    depth, red = frame.depth_m, np.all(frame.rgb == RED, axis=-1)
    plate = (depth > 0) & (depth < 0.7)
    plane = (depth > 0.7) & np.isfinite(depth)
    assert np.abs(depth[plane] - PLANE_Z).max() <= 1.5 * DEPTH_UNITS
    assert np.abs(depth[plate] - PLATE_Z).max() <= 1.5 * DEPTH_UNITS
    assert plane.mean() > 0.85 and frame.valid_fraction > 0.97
    # the plate in aligned depth lands on the plate in colour, shifted by the baseline
    assert _iou(plate, red) > 0.95
    u_expected = COLOR.ppx + COLOR.fx * BASELINE / PLATE_Z  # plate centre at x_C = baseline
    assert np.nonzero(plate)[1].mean() == pytest.approx(u_expected, abs=1.0)


def test_unaligned_depth_keeps_depth_geometry(recordings):
    with RealSenseStream(_config(recordings["scene"], align_to_color=False)) as stream:
        frame = stream.grab()
    plate = (frame.depth_m > 0) & (frame.depth_m < 0.7)
    assert _iou(plate, np.all(frame.rgb == RED, axis=-1)) < 0.7
    assert np.nonzero(plate)[1].mean() == pytest.approx(DEPTH.ppx, abs=1.0)


def test_drake_system_exports_the_simulated_camera_ports(recordings):
    X_WC = RigidTransform(RollPitchYaw(0.0, np.pi / 4, np.pi / 2), [0.55, -0.6, 0.6])
    camera = RealSenseCamera(_config(recordings["scene"]), X_WC=X_WC)
    names = {camera.get_output_port(i).get_name() for i in range(camera.num_output_ports())}
    contract = {p.name.format(camera="camera0") for p in CAMERA_PORTS
                if not p.name.startswith(SIM_PREFIX)}
    assert contract == names and set(camera.ports()) == names
    simulator = Simulator(camera)
    context = camera.GetMyContextFromRoot(simulator.get_mutable_context())
    simulator.AdvanceTo(0.01)  # the update at t = 0 pulls the first frame
    first = camera.frame(context).frame_number

    def port(name):
        return camera.GetOutputPort(f"camera0.{name}")

    rgba = port("rgb_image").Eval(context)
    depth = port("depth_image_32f").Eval(context)
    assert isinstance(rgba, ImageRgba8U) and isinstance(depth, ImageDepth32F)
    assert (rgba.width(), rgba.height()) == (W, H) and (depth.width(), depth.height()) == (W, H)
    assert np.all(rgba.data[:, :, 3] == 255) and tuple(rgba.data[240, 10, :3]) == GREY
    assert depth.data[240, 10, 0] == pytest.approx(PLANE_Z, abs=1.5 * DEPTH_UNITS)
    assert port("X_WC").Eval(context).IsExactlyEqualTo(X_WC)
    info = port("camera_info").Eval(context)
    assert isinstance(info, CameraInfo)
    assert (info.width(), info.height(), info.focal_x(), info.center_x()) == (W, H, 615.0, 320.0)
    assert port("depth_camera_info").Eval(context).focal_x() == 615.0  # depth aligned to colour
    assert port("frame_valid").Eval(context)[0] == 1.0
    simulator.AdvanceTo(0.05)
    assert camera.frame(context).frame_number > first
    with pytest.raises(RealSenseTimeoutError):  # the recording has N_FRAMES framesets
        simulator.AdvanceTo(0.5)
    camera.close()


def test_grab_past_the_end_times_out_with_a_typed_error(recordings):
    with RealSenseStream(_config(recordings["scene"])) as stream:
        numbers = [frame.frame_number for frame in _grab_all(stream)]
    assert numbers == sorted(set(numbers)) and set(numbers) <= set(range(N_FRAMES))
    assert len(numbers) >= N_FRAMES - 1


def test_all_zero_depth_is_flagged_not_passed_as_valid(recordings):
    camera = RealSenseCamera(_config(recordings["zero"]))
    frame = camera.grab()
    assert not frame.valid and "all zero" in frame.status and frame.valid_fraction == 0.0
    simulator = Simulator(camera)
    simulator.AdvanceTo(0.01)
    assert camera.GetOutputPort("camera0.frame_valid").Eval(simulator.get_context())[0] == 0.0
    camera.close()


def test_nan_and_sparse_depth_are_invalid():
    depth = np.full((4, 4), 0.8, np.float32)
    assert assess_depth(depth, 0.5) == (True, "ok", 1.0)
    depth[0, 0] = np.nan
    valid, status, _ = assess_depth(depth, 0.5)
    assert not valid and "NaN" in status
    sparse = np.zeros((10, 10), np.float32)
    sparse[0, :3] = 0.8
    assert not assess_depth(sparse, 0.05)[0]
    assert not assess_depth(np.full((2, 2), np.inf), 0.0)[0]


def test_post_filters_fill_holes_and_keep_the_plane(recordings):
    def last_frame(filters):  # unaligned, so that alignment's own occlusion gaps do not count
        config = _config(recordings["holes"], filters=filters, align_to_color=False)
        with RealSenseStream(config) as stream:
            return _grab_all(stream)[-1].depth_m

    raw = last_frame(RealSenseFilters())
    filtered = last_frame(RealSenseFilters(spatial=True, temporal=True, hole_filling=True))
    assert (raw == 0).mean() > 0.09 and (filtered == 0).mean() < 0.001
    plane = filtered[filtered > 0.7]
    assert np.abs(plane - PLANE_Z).max() <= 2 * DEPTH_UNITS


def test_legacy_bag_goes_through_the_same_path(tmp_path):
    """pyrealsense2 2.59 writes only .db3, so no valid .bag can be made here: a corrupt one must
    reach rs.pipeline (the code path that plays .bag) and fail with a typed error."""
    with pytest.raises(RealSenseConfigError, match="only '.db3'"):
        write_recording(tmp_path / "x.bag", [_scene()], _streams())
    corrupt = tmp_path / "corrupt.bag"
    corrupt.write_bytes(b"#ROSBAG V2.0\n" + bytes(64))
    with pytest.raises(RealSenseConfigError, match="corrupt.bag"):
        RealSenseStream(_config(corrupt)).open()


def test_extrinsic_rotation_round_trips(tmp_path):
    R = RollPitchYaw(0.01, -0.02, 0.03).ToRotationMatrix().matrix()
    path = tmp_path / "rotated.db3"
    write_recording(path, [_scene()], _streams(_X_CD(R)))
    with RealSenseStream(_config(path)) as stream:
        np.testing.assert_allclose(stream.info.X_CD, _X_CD(R), atol=1e-6)


def test_missing_device_lists_connected_serials():
    with pytest.raises(RealSenseDeviceNotFoundError, match="123456789012.*connected serials: none"):
        RealSenseStream(RealSenseConfig(serial="123456789012")).open()
    with pytest.raises(RealSenseDeviceNotFoundError, match="no RealSense device connected"):
        RealSenseCamera(RealSenseConfig())
    assert issubclass(RealSenseDeviceNotFoundError, StationError)
    assert select_serial(None, ["111"]) == "111" and select_serial("222", ["111", "222"]) == "222"
    with pytest.raises(RealSenseDeviceNotFoundError, match="111, 222"):
        select_serial("333", ["111", "222"])
    with pytest.raises(RealSenseDeviceNotFoundError, match="set RealSenseConfig.serial.*111, 222"):
        select_serial(None, ["111", "222"])


def test_bad_config_is_a_typed_error(tmp_path, recordings):
    with pytest.raises(RealSenseConfigError, match="suffix"):
        RealSenseStream(RealSenseConfig(recording=str(tmp_path / "x.mp4")))
    with pytest.raises(RealSenseConfigError, match="does not exist"):
        RealSenseStream(RealSenseConfig(recording=str(tmp_path / "missing.db3")))
    with pytest.raises(RealSenseConfigError, match="width"):
        RealSenseStream(RealSenseConfig(width=0))
    with pytest.raises(RealSenseConfigError, match="cannot stream"):  # not in the recording
        RealSenseStream(_config(recordings["scene"], width=1280, height=720)).open()


def test_importing_station_does_not_import_pyrealsense2():
    code = ("import sys, station, station.hardware.realsense, "
            "station.standins.realsense_recording; "
            "assert 'pyrealsense2' not in sys.modules, 'imported'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
