"""Fixtures for the kinematics tests: the hand SDF, modified copies, a Drake reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

SDF_PATH = Path(__file__).resolve().parents[2] / "sdf" / "barrett" / "bh282.sdf"
FINGERS = (1, 2, 3)


def write_modified_sdf(tmp_path: Path, replacements: list[tuple[str, str]],
                       name: str = "hand.sdf") -> Path:
    """A copy of the hand SDF with each (old, new) text replaced exactly once."""
    text = SDF_PATH.read_text()
    for old, new in replacements:
        assert text.count(old) == 1, f"expected exactly one {old!r} in the SDF"
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def random_grasps(n: int, seed: int, limits: tuple[np.ndarray, np.ndarray]) -> tuple[
        np.ndarray, np.ndarray, np.ndarray]:
    """(q n×7 within limits, translations n×3 [m], axis-angles n×3) drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(limits[0], limits[1], size=(n, 7))
    translation = rng.uniform(-0.5, 0.5, size=(n, 3))
    rotvec = Rotation.random(n, random_state=seed).as_rotvec()
    return q, translation, rotvec


def as_torch(*arrays: np.ndarray, dtype: torch.dtype = torch.float64) -> list[torch.Tensor]:
    return [torch.tensor(a, dtype=dtype) for a in arrays]


class DrakeHand:
    """Drake's MultibodyPlant of an SDF file, posed by (q, X_OH) with world = object frame O."""

    def __init__(self, path: Path) -> None:
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        Parser(self.plant).AddModels(str(path))
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.base = self.plant.GetBodyByName("bh_base_link")
        self.X_BH = self.plant.GetFrameByName("bh_palm").GetFixedPoseInBodyFrame()

    def set(self, q: np.ndarray, translation: np.ndarray, rotvec: np.ndarray) -> None:
        """Set q (spread also on bh_j21, distals as given) and the palm pose X_OH."""
        from pydrake.math import RigidTransform, RotationMatrix

        X_OH = RigidTransform(RotationMatrix(Rotation.from_rotvec(rotvec).as_matrix()),
                              translation)
        self.plant.SetFreeBodyPose(self.context, self.base, X_OH @ self.X_BH.inverse())
        joint = self.plant.GetJointByName
        joint("bh_j11_joint").set_angle(self.context, q[0])
        joint("bh_j21_joint").set_angle(self.context, q[0])
        for k in FINGERS:
            joint(f"bh_j{k}2_joint").set_angle(self.context, q[k])
            joint(f"bh_j{k}3_joint").set_angle(self.context, q[3 + k])

    def link_pose(self, name: str) -> np.ndarray:
        body = self.plant.GetBodyByName(name)
        return self.plant.EvalBodyPoseInWorld(self.context, body).GetAsMatrix4()

    def frame_pose(self, name: str) -> np.ndarray:
        return self.plant.GetFrameByName(name).CalcPoseInWorld(self.context).GetAsMatrix4()

    def collision_shapes(self, link: str) -> list[tuple[object, np.ndarray]]:
        """(shape, X_LG 4×4) of each collision geometry of ``link``."""
        inspector = self.scene_graph.model_inspector()
        body = self.plant.GetBodyByName(link)
        return [(inspector.GetShape(g), inspector.GetPoseInFrame(g).GetAsMatrix4())
                for g in self.plant.GetCollisionGeometriesForBody(body)]


@pytest.fixture(scope="session")
def sdf_path() -> Path:
    return SDF_PATH


@pytest.fixture(scope="session")
def hand():
    from models.kinematics import BarrettKinematics

    return BarrettKinematics.from_sdf(SDF_PATH)


@pytest.fixture(scope="session")
def drake_hand() -> DrakeHand:
    return DrakeHand(SDF_PATH)


@pytest.fixture(scope="session")
def drake_factory():
    """``DrakeHand`` (the class): build a Drake reference of any SDF path."""
    return DrakeHand


@pytest.fixture
def modified_sdf(tmp_path: Path):
    """``f(replacements, name="hand.sdf") -> Path``: a modified copy of the hand SDF."""
    return lambda replacements, name="hand.sdf": write_modified_sdf(tmp_path, replacements, name)


@pytest.fixture(scope="session")
def grasps():
    """``f(n, seed, (lower, upper)) -> (q, translation, rotvec)`` numpy arrays, float64."""
    return random_grasps
