"""``MakeStation(scenario)``: the simulated twin of the cell as one Drake diagram.

The diagram exports exactly the ports of :func:`station.ports.station_port_names` (inputs
``panda.position``, ``hand.command``; outputs as documented there). Internal systems are named, so
tests may reach the plant with ``station.GetSubsystemByName("plant")``.
"""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import ModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder, InputPort, LeafSystem
from pydrake.visualization import ApplyVisualizationConfig

from cell.names import BOARD_MODEL, BOARD_SDF
from cell.paths import add_project_packages, package_uri
from station.drivers_config import BarrettHandDriver, PandaDriver
from station.errors import StationError
from station.ports import station_port_names
from station.scenario import Scenario, ScenarioError
from station.scene_object import add_object, check_object_placement
from station.twin.cameras import add_camera
from station.twin.contact import apply_contact_properties
from station.twin.hand_sim import BarrettHandSim
from station.twin.panda_sim import set_panda_gains, wire_panda_driver

__all__ = ["HardwareNotADiagramError", "MakeStation", "station_plant"]

_log = logging.getLogger(__name__)


class HardwareNotADiagramError(StationError, NotImplementedError):
    """``MakeStation(..., hardware=True)``: the cell is connected as a runner
    (``station.hardware.connect.connect_hardware``); its Panda diagram runs in a process of its
    own."""


class _BodyPoseSelector(LeafSystem):
    """Picks one body's ``RigidTransform`` out of the plant's ``body_poses`` output."""

    def __init__(self, body_index):
        super().__init__()
        self._index = int(body_index)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("X_WO", lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc)

    def _calc(self, context, output) -> None:
        output.set_value(self._poses.Eval(context)[self._index])


def _drivers(scenario: Scenario):
    panda = [(k, d) for k, d in scenario.model_drivers.items() if isinstance(d, PandaDriver)]
    hand = [(k, d) for k, d in scenario.model_drivers.items()
            if isinstance(d, BarrettHandDriver)]
    return panda[0], hand[0]


def _instance(plant, name: str, role: str):
    if not plant.HasModelInstanceNamed(name):
        names = [plant.GetModelInstanceName(type(plant.world_body().model_instance())(i))
                 for i in range(plant.num_model_instances())]
        raise ScenarioError(f"model_drivers key {name!r} ({role}) is no model instance; "
                            f"valid: {names}")
    return plant.GetModelInstanceByName(name)


def _populate_plant(scenario: Scenario, builder):
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    parser = Parser(plant)
    add_project_packages(parser)
    ProcessModelDirectives(ModelDirectives(directives=scenario.directives), parser)
    if scenario.board.add:
        (board,) = parser.AddModels(url=package_uri(BOARD_SDF))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BOARD_MODEL, board),
                         scenario.board.X_WB.GetDeterministicValue())
    object_body = None
    object_instance = None
    if scenario.object is not None:
        object_instance, object_body = add_object(parser, scenario.object)
    return plant, scene_graph, object_instance, object_body


def MakeStation(scenario: Scenario | None = None, meshcat=None, hardware: bool = False):  # noqa: N802
    """Build the station diagram for ``scenario`` (default: ``Scenario()``).

    ``meshcat``: a ``pydrake.geometry.Meshcat`` to visualize in (``scenario.visualization``).
    ``hardware=True`` raises :class:`HardwareNotADiagramError`: the cell is connected with
    ``station.hardware.connect.connect_hardware`` (see its docstring for why: the Panda's diagram
    runs in a real-time process of its own, ``station.hardware.panda_lcm_diagram``).
    Raises ScenarioError, UnknownObjectError, ObjectPlacementError.
    """
    if hardware:
        raise HardwareNotADiagramError(
            "MakeStation(hardware=True): the cell is not returned as a diagram to run in this "
            "process (it would pause the arm's 1 kHz stream while this process computes); "
            "connect it with station.hardware.connect.connect_hardware(scenario), a "
            "StationRunner over the Panda's diagram in its own real-time process, the BH8-282 "
            "over CAN and the RealSense, as apps/run_grasp_trial.py --hardware does "
            "(docs/hardware.md)")
    scenario = (scenario or Scenario()).validate()
    builder = DiagramBuilder()
    plant, scene_graph, object_instance, object_body = _populate_plant(scenario, builder)
    (panda_name, panda_cfg), (hand_name, hand_cfg) = _drivers(scenario)
    panda = _instance(plant, panda_name, "PandaDriver")
    hand = _instance(plant, hand_name, "BarrettHandDriver")
    apply_contact_properties(plant, scene_graph, scenario.contact, hand, object_instance)
    set_panda_gains(plant, panda, panda_cfg)
    _set_hand_gains(plant, hand, hand_cfg)
    plant.Finalize()

    ports = wire_panda_driver(builder, plant, panda, panda_cfg)
    ports.update(_wire_hand(builder, plant, hand, hand_cfg))
    ports["sim.contact_results"] = plant.get_contact_results_output_port()
    if object_body is not None:
        selector = builder.AddNamedSystem("sim.object_pose", _BodyPoseSelector(object_body.index()))
        builder.Connect(plant.get_body_poses_output_port(), selector.get_input_port())
        ports["sim.object_pose"] = selector.get_output_port()
    for camera in scenario.cameras.values():
        ports.update(add_camera(builder, plant, scene_graph, camera, scenario.depth_noise,
                                scenario.random_seed))
    if meshcat is not None:
        ApplyVisualizationConfig(scenario.visualization, builder, plant=plant,
                                 scene_graph=scene_graph, meshcat=meshcat,
                                 lcm=DrakeLcm("memq://null"))
    names = station_port_names(
        list(scenario.cameras), object_body is not None,
        {k: (c.depth, c.label) for k, c in scenario.cameras.items()})
    for name in names:
        port = ports[name]
        if isinstance(port, InputPort):
            builder.ExportInput(port, name)
        else:
            builder.ExportOutput(port, name)
    diagram = builder.Build()
    diagram.set_name("station")
    if object_body is not None:
        check_object_placement(plant, scene_graph, diagram, object_body)
    return diagram


def _set_hand_gains(plant, instance, config: BarrettHandDriver) -> None:
    from pydrake.multibody.tree import PdControllerGains

    from station.twin.hand_sim import REFERENCE_OF_JOINT
    if len(config.kp) != 3 or len(config.kd) != 3:
        raise ScenarioError("BarrettHandDriver.kp/kd need 3 values (spread, proximal, distal), "
                            f"got {config.kp}, {config.kd}")
    group = {0: 0, 1: 1, 2: 1, 3: 1, 4: 2, 5: 2, 6: 2}
    for name, reference in REFERENCE_OF_JOINT.items():
        if not plant.HasJointActuatorNamed(name, instance):
            continue  # e.g. a variant without an actuated F2 spread joint
        actuator = plant.get_mutable_joint_actuator(
            plant.GetJointActuatorByName(name, instance).index())
        g = group[reference]
        actuator.set_controller_gains(PdControllerGains(p=config.kp[g], d=config.kd[g]))


def _wire_hand(builder, plant, instance, config: BarrettHandDriver) -> dict:
    from pydrake.systems.primitives import ConstantVectorSource
    driver = builder.AddNamedSystem("hand.driver", BarrettHandSim(plant, instance, config))
    builder.Connect(plant.get_state_output_port(), driver.GetInputPort("plant_state"))
    builder.Connect(driver.GetOutputPort("desired_state"),
                    plant.get_desired_state_input_port(instance))
    n = plant.num_actuated_dofs(instance)
    zero = builder.AddNamedSystem("hand.zero_feedforward", ConstantVectorSource(np.zeros(n)))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(instance))
    return {"hand.command": driver.GetInputPort("command"),
            "hand.state": driver.GetOutputPort("state")}


def station_plant(station):
    """The station's ``MultibodyPlant``."""
    return station.GetSubsystemByName("plant")
