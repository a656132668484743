"""Scenario loading, validation errors, port list and the hardware switch."""

from __future__ import annotations

import pytest

from objects import UnknownObjectError
from station.builder import HardwareNotBuiltError, MakeStation
from station.ports import station_port_names
from station.scenario import Scenario, ScenarioError, load_scenario, scenario_names
from station.scene_object import ObjectPlacementError

NO_CAMERA = "cameras: {}\n"


def _inline(body: str) -> Scenario:
    text = "s:\n" + "".join(f"  {line}\n" for line in body.strip().splitlines())
    return load_scenario("s", data=text)


def test_default_scenario_needs_no_overrides():
    scenario = load_scenario()
    assert isinstance(scenario, Scenario)
    assert isinstance(load_scenario("default"), Scenario)
    camera = scenario.cameras["camera0"]
    assert (camera.width, camera.height) == (640, 480)
    assert camera.focal.x == pytest.approx(615.0) and camera.focal.y == pytest.approx(615.0)
    assert camera.depth and camera.label
    assert scenario.plant_config.discrete_contact_approximation == "sap"


def test_named_scenarios_exist_and_load():
    names = scenario_names()
    assert {"default", "point_contact", "no_camera", "random_box"} <= set(names)
    assert load_scenario("point_contact").plant_config.contact_model == "point"
    assert load_scenario("no_camera").cameras == {}


def test_unknown_key_names_it():
    with pytest.raises(ScenarioError, match="not_a_field"):
        _inline("not_a_field: 3")
    with pytest.raises(ScenarioError, match="colour"):
        _inline("object: {name: box_5x5x5, colour: red}")


def test_unknown_scenario_lists_valid_names():
    with pytest.raises(ScenarioError, match="point_contact"):
        load_scenario("no_such_scenario")


def test_unknown_object_lists_valid_names():
    scenario = _inline(NO_CAMERA + "object: {name: teapot}")
    with pytest.raises(UnknownObjectError, match="cylinder_r3_h15"):
        MakeStation(scenario)


def test_object_in_collision_is_a_clear_error():
    scenario = _inline(NO_CAMERA + "object: {name: box_5x5x5, X_WO: {translation: [0.55, 0.05, "
                       "0.0]}}")
    with pytest.raises(ObjectPlacementError, match="in collision with: table"):
        MakeStation(scenario)


def test_inconsistent_fields_are_errors():
    with pytest.raises(ScenarioError, match="sap"):
        _inline("plant_config: {discrete_contact_approximation: tamsi}")
    with pytest.raises(ScenarioError, match="exactly one BarrettHandDriver"):
        _inline("model_drivers: {panda: !PandaDriver {}}")


def test_hardware_is_not_built_yet():
    with pytest.raises(HardwareNotBuiltError, match="not built yet"):
        MakeStation(Scenario(), hardware=True)


def test_port_names_equal_the_documented_list():
    scenario = Scenario()
    station = MakeStation(scenario)
    inputs = [station.get_input_port(i).get_name() for i in range(station.num_input_ports())]
    outputs = [station.get_output_port(i).get_name() for i in range(station.num_output_ports())]
    assert inputs + outputs == station_port_names(["camera0"])
    assert inputs == ["panda.position", "hand.command"]
    for name in outputs:
        assert name.startswith(("panda.", "hand.", "camera0.", "sim."))
    assert {"sim.object_pose", "sim.contact_results", "sim.camera0.label_image"} <= set(outputs)
