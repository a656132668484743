"""Scenario loading, validation errors, port list and the hardware switch."""

from __future__ import annotations

import pytest

from objects import UnknownObjectError
from station.ports import station_port_names
from station.scenario import Scenario, ScenarioError, load_scenario, scenario_names
from station.scene_object import ObjectPlacementError
from station.twin.builder import HardwareNotADiagramError, MakeStation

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


def test_hardware_is_a_runner_not_a_diagram():
    with pytest.raises(HardwareNotADiagramError, match="connect_hardware"):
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


# -- the user's own files, merged in order (load_scenarios) ----------------------------------

def test_calibration_fragment_over_default_moves_only_the_camera(tmp_path):
    from pydrake.math import RigidTransform, RollPitchYaw

    from calibration.output import camera_scenario_fragment
    from station.scenario import load_scenarios, transform_matrix

    default = load_scenario("default")
    X_WC = RigidTransform(RollPitchYaw(-2.0, 0.1, 1.5), [1.1, 0.2, 0.7])
    fragment = tmp_path / "camera_pose.scenario.yaml"
    fragment.write_text(camera_scenario_fragment(default.cameras["camera0"], X_WC))
    merged = load_scenarios(["default", str(fragment)])
    camera = merged.cameras["camera0"]
    assert transform_matrix(camera.X_PB) == pytest.approx(X_WC.GetAsMatrix4(), abs=1e-6)
    assert (camera.width, camera.height, camera.focal.x) == (640, 480, 615.0)
    assert merged.object.name == default.object.name
    assert merged.plant_config.discrete_contact_approximation == "sap"
    # A name alone is the named scenario.
    assert load_scenarios("point_contact").plant_config.contact_model == "point"


def test_a_fragment_changes_only_what_it_names(tmp_path):
    from station.scenario import load_scenarios

    first = tmp_path / "a.yaml"
    first.write_text("object: {name: box_5x5x5}\n")
    second = tmp_path / "b.yaml"
    second.write_text("contact: {mu_grasp: 0.9}\n")
    merged = load_scenarios(["no_camera", str(first), str(second)])
    assert merged.cameras == {}
    assert merged.object.name == "box_5x5x5"
    assert merged.contact.mu_grasp == pytest.approx(0.9)


def test_a_misspelt_top_level_key_is_named_as_such(tmp_path):
    from station.scenario import load_scenarios

    path = tmp_path / "typo.yaml"
    path.write_text("plant_confg: {time_step: 0.002}\n")  # a fragment, not a named scenario
    with pytest.raises(ScenarioError, match=r"unknown top-level key 'plant_confg' \(did you "
                                            "mean plant_config"):
        load_scenarios(["default", str(path)])
    path.write_text("contact: {mu_grasp: 0.9}\nobjekt: {name: box_5x5x5}\n")
    with pytest.raises(ScenarioError, match="unknown top-level key 'objekt'"):
        load_scenarios(["default", str(path)])


def test_a_users_file_of_named_scenarios(tmp_path):
    from station.scenario import load_scenarios

    path = tmp_path / "lab.scenarios.yaml"
    path.write_text("mine: {contact: {mu_grasp: 0.7}}\nother: {cameras: {}}\n")
    assert load_scenarios(f"{path}:mine").contact.mu_grasp == pytest.approx(0.7)
    assert load_scenarios(f"{path}:other").cameras == {}
    with pytest.raises(ScenarioError, match="NAME"):
        load_scenarios(str(path))
    with pytest.raises(ScenarioError, match="has no scenario 'nope'"):
        load_scenarios(f"{path}:nope")
    single = tmp_path / "one.yaml"
    single.write_text("only: {contact: {mu_grasp: 0.6}}\n")
    assert load_scenarios(str(single)).contact.mu_grasp == pytest.approx(0.6)


@pytest.mark.parametrize(("specs", "message"), [
    (["no_such_scenario"], "valid: .*default"),
    (["default", "missing/camera.yaml"], "does not exist"),
    (["default", "point_contact"], "comes first"),
    ([], "no scenario given"),
])
def test_bad_scenario_specs_say_what_to_do(specs, message):
    from station.scenario import load_scenarios

    with pytest.raises(ScenarioError, match=message):
        load_scenarios(specs)


def test_a_fragment_with_an_unknown_key_names_file_and_key(tmp_path):
    from station.scenario import load_scenarios

    bad = tmp_path / "bad.yaml"
    bad.write_text("contact: {mu_grip: 0.9}\n")
    with pytest.raises(ScenarioError, match="bad.yaml.*mu_grip"):
        load_scenarios(["default", str(bad)])
    notmap = tmp_path / "list.yaml"
    notmap.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="top level"):
        load_scenarios(["default", str(notmap)])
