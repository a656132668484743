"""The twin's object comes to rest before anything looks at it (station.twin.settle): a shape
placed in a pose it cannot keep tips over and is reported at rest only once it lies still; a
stable one is at rest after the minimum time; a short limit reports an object still moving."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh
from pydrake.math import RigidTransform, RotationMatrix

from station.errors import StationError
from station.scenario import ObjectConfig, load_scenario
from station.twin.runner import StationSimulation
from station.twin.settle import SettleConfig, settle_object


@pytest.fixture(scope="module")
def tilted_box(tmp_path_factory):
    """A 4 x 6 x 12 cm box as a mesh whose frame holds it tilted 35 deg about x, and the
    scenario placing that frame upright with the lowest corner on the table: it falls over."""
    from objects.user import UserMeshConfig, user_object
    from station.scenario import Transform

    root = tmp_path_factory.mktemp("objects")
    mesh = trimesh.creation.box((0.04, 0.06, 0.12))
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.radians(35), [1, 0, 0]))
    path = root / "tilted_box.obj"
    mesh.export(path)
    record = user_object(path, root / "user", UserMeshConfig())
    z = 0.0005 - float(mesh.bounds[0][2])
    obj = ObjectConfig(set="user", name=record.name, root=str(root / "user"),
                       X_WO=Transform(RigidTransform(RotationMatrix(), [0.6, 0.0, z])))
    return dataclasses.replace(load_scenario("no_camera"), object=obj).validate()


def _pose(sim):
    return RigidTransform(sim.object_pose())


def test_an_object_that_tips_over_is_at_rest_only_once_it_lies_still(tilted_box):
    with StationSimulation(tilted_box) as sim:
        result = settle_object(sim)
        assert result.at_rest, result.describe()
        assert result.turned_deg > 15.0 and result.time > SettleConfig().min_time
        settled = _pose(sim)
        # On a face (half-heights 2, 3 or 6 cm), not sunk into the table: the object rests on
        # the table's rigid hydroelastic top (point contact let it sink 9 mm and spin).
        z = settled.translation()[2]
        assert min(abs(z - h) for h in (0.02, 0.03, 0.06)) < 0.002, z
        sim.advance(0.5)
        later = _pose(sim)
    assert np.linalg.norm(later.translation() - settled.translation()) < 1e-3
    angle = RotationMatrix(settled.rotation().inverse() @ later.rotation()).ToAngleAxis().angle()
    assert np.degrees(angle) < 0.5


def test_a_stable_object_is_at_rest_after_the_minimum_time():
    config = SettleConfig()
    with StationSimulation(load_scenario("no_camera")) as sim:
        start = sim.time
        result = settle_object(sim, config)
        assert sim.time - start == pytest.approx(result.time)
    assert result.at_rest and result.turned_deg < 1.0
    assert result.time <= config.min_time + config.window + config.step + 1e-9


def test_a_short_limit_reports_an_object_still_moving(tilted_box):
    with StationSimulation(tilted_box) as sim:
        result = settle_object(sim, SettleConfig(min_time=0.1, max_time=0.3))
    assert not result.at_rest and result.time == pytest.approx(0.3)
    assert "still moving" in result.describe()


def test_bad_settings_are_refused():
    with pytest.raises(StationError, match="SettleConfig"):
        SettleConfig(step=0.5, window=0.2)
