"""The ChArUco board spec, its generated texture and its model agree."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import cv2
import numpy as np
import pytest

from calibration import DEFAULT_BOARD, BoardSpecError, CharucoBoardSpec, make_board
from cell.paths import SDF_DIR


def test_texture_is_detected_as_the_specified_board():
    texture = cv2.imread(str(SDF_DIR / "charuco_board" / "charuco_board_texture.png"),
                         cv2.IMREAD_GRAYSCALE)
    padded = cv2.copyMakeBorder(texture, 60, 60, 60, 60, cv2.BORDER_CONSTANT, value=255)
    detector = cv2.aruco.CharucoDetector(make_board(DEFAULT_BOARD))
    corners, ids, _, _ = detector.detectBoard(padded)
    n_inner = (DEFAULT_BOARD.squares_x - 1) * (DEFAULT_BOARD.squares_y - 1)
    assert ids is not None and len(ids) == n_inner
    # Corner (0) sits one square from the origin along x and y: 5 px per mm in the texture.
    px_per_m = texture.shape[1] / DEFAULT_BOARD.size[0]
    first = corners[np.flatnonzero(ids.ravel() == 0)[0]].ravel() - 60
    np.testing.assert_allclose(first, [DEFAULT_BOARD.square_length * px_per_m] * 2, atol=1.0)


def test_texture_aspect_matches_board_size():
    texture = cv2.imread(str(SDF_DIR / "charuco_board" / "charuco_board_texture.png"))
    width, height = DEFAULT_BOARD.size
    assert texture.shape[1] / texture.shape[0] == pytest.approx(width / height, rel=1e-3)


def test_board_model_encloses_the_pattern():
    root = ET.parse(SDF_DIR / "charuco_board" / "charuco_board.sdf").getroot()
    size = [float(v) for v in root.find(".//collision/geometry/box/size").text.split()]
    width, height = DEFAULT_BOARD.size
    assert size[0] > width and size[1] > height
    obj = (SDF_DIR / "charuco_board" / "charuco_board.obj").read_text().splitlines()
    vertices = np.array([[float(v) for v in ln.split()[1:]] for ln in obj if ln.startswith("v ")])
    np.testing.assert_allclose(vertices[:, :2].max(axis=0), [width, height])


@pytest.mark.parametrize("kwargs, message", [
    ({"squares_x": 1}, "at least 2x2"),
    ({"marker_length": 0.05}, "smaller than square_length"),
    ({"dictionary": "DICT_NOPE"}, "valid names include"),
])
def test_bad_specs_are_rejected_with_a_reason(kwargs, message):
    with pytest.raises(BoardSpecError, match=message):
        CharucoBoardSpec(**kwargs)


def test_board_renders_and_is_detected_from_the_default_camera():
    """The textured board model, seen by a 640x480 camera at the D435's colour frame."""
    from pydrake.geometry import (
        ClippingRange,
        ColorRenderCamera,
        MakeRenderEngineVtk,
        RenderCameraCore,
        RenderEngineVtkParams,
    )
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.sensors import CameraInfo

    from cell.paths import load_directives

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    load_directives(Parser(plant), ("panda_bh282_table.dmd.yaml", "camera_board.dmd.yaml"))
    plant.Finalize()
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    X_WC = plant.GetFrameByName("d435_color_optical_frame").CalcPoseInWorld(plant_context)
    core = RenderCameraCore("vtk", CameraInfo(640, 480, 615.0, 615.0, 319.5, 239.5),
                            ClippingRange(0.05, 5.0), RigidTransform())
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    image = query.RenderColorImage(ColorRenderCamera(core, False), scene_graph.world_frame_id(),
                                   X_WC).data
    gray = cv2.cvtColor(np.ascontiguousarray(image[:, :, :3]), cv2.COLOR_RGB2GRAY)
    _, ids, _, _ = cv2.aruco.CharucoDetector(make_board(DEFAULT_BOARD)).detectBoard(gray)
    assert ids is not None and len(ids) >= 12
