"""``StationSimulation``: the station diagram driven through its input ports by two command
sources, with helpers to read its output ports. Hand primitives and arm helpers use only this
(``panda.position`` / ``hand.command`` in; ``panda.*`` / ``hand.state`` out), so they behave the
same on the hardware interface; ``sim.*`` readers are for tests and judges only.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from cell.panda import PANDA_MODEL
from station.ports import HAND_COMMAND_SIZE, HandMode, HandState, hand_command, parse_hand_state
from station.scenario import Scenario
from station.twin.builder import MakeStation, station_plant
from station.twin.lifetime import release_diagram

__all__ = ["StationSimulation"]


class _VectorCommandSource(LeafSystem):
    """Outputs ``function(t)``; the function is replaced between simulator advances."""

    def __init__(self, size: int, initial: np.ndarray):
        super().__init__()
        self.function: Callable[[float], np.ndarray] = lambda t: initial
        self.DeclareVectorOutputPort("y", size, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.function(context.get_time()))


class StationSimulation:
    """Build ``MakeStation(scenario)``, feed its inputs from command sources, simulate.

    :meth:`close` (or a ``with`` block) frees the diagram when the simulation is done
    (``station.twin.lifetime``: without it every station built stays in memory); a closed
    simulation cannot be used again."""

    def __init__(self, scenario: Scenario | None = None, meshcat=None):
        scenario = scenario or Scenario()
        builder = DiagramBuilder()
        self.station = builder.AddNamedSystem("station", MakeStation(scenario, meshcat=meshcat))
        self.plant = station_plant(self.station)
        panda = self.plant.GetModelInstanceByName(PANDA_MODEL)
        q0 = self.plant.GetDefaultPositions(panda)
        self._arm = builder.AddNamedSystem("panda_command", _VectorCommandSource(7, q0))
        stop = np.array(hand_command(HandMode.STOP))
        self._hand = builder.AddNamedSystem("hand_command",
                                            _VectorCommandSource(HAND_COMMAND_SIZE, stop))
        builder.Connect(self._arm.get_output_port(), self.station.GetInputPort("panda.position"))
        builder.Connect(self._hand.get_output_port(), self.station.GetInputPort("hand.command"))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)
        self.context = self.simulator.get_mutable_context()
        self._station_context = self.station.GetMyContextFromRoot(self.context)
        self.hand_command = stop
        self.simulator.Initialize()

    def close(self) -> None:
        """Free the simulator, its contexts and the diagram (``station.twin.lifetime``). Call it
        when nothing of this simulation is used again: its ports, systems and contexts are
        invalid afterwards. A second call does nothing."""
        if self.diagram is None:
            return
        diagram = self.diagram
        self.simulator = self.context = self._station_context = None
        self.station = self.plant = self._arm = self._hand = self.diagram = None
        release_diagram(diagram)  # freed when ``diagram`` goes out of scope here (measured)

    def __enter__(self) -> StationSimulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # Time and commands -------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.context.get_time()

    def set_arm_positions(self, q) -> None:
        """Teleport the arm to ``q`` [rad] (simulation set-up only) and command it to hold."""
        q = np.asarray(q, dtype=float).copy()
        panda = self.plant.GetModelInstanceByName(PANDA_MODEL)
        plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.plant.SetPositions(plant_context, panda, q)
        self.plant.SetVelocities(plant_context, panda, np.zeros(7))
        self.command_arm(lambda t: q)
        interpolator = self.station.GetSubsystemByName("panda.command_interpolator")
        interpolator.set_initial_position(
            interpolator.GetMyMutableContextFromRoot(self.context), q)

    def command_arm(self, function: Callable[[float], np.ndarray]) -> None:
        """``panda.position`` = ``function(t)`` (absolute simulation time [s]) from now on."""
        self._arm.function = function

    def command_hand(self, command) -> None:
        """``hand.command`` = ``command`` (see ``station.ports.hand_command``) from now on."""
        value = np.asarray(command, dtype=float).copy()
        self.hand_command = value
        self._hand.function = lambda t: value

    def advance(self, duration: float) -> None:
        self.simulator.AdvanceTo(self.time + duration)

    def advance_until(self, done: Callable[[], bool], timeout: float,
                      check_period: float = 0.01) -> bool:
        """Advance in ``check_period`` steps until ``done()`` or ``timeout`` [s]; returns done."""
        end = self.time + timeout
        while self.time < end - 1e-9:
            self.simulator.AdvanceTo(min(self.time + check_period, end))
            if done():
                return True
        return False

    # Reading ports -----------------------------------------------------------------------
    def read(self, port_name: str):
        return self.station.GetOutputPort(port_name).Eval(self._station_context)

    def panda_q(self) -> np.ndarray:
        return np.array(self.read("panda.position_measured"))

    def hand_state(self) -> HandState:
        return parse_hand_state(self.read("hand.state"))

    def object_pose(self):
        """``sim.object_pose`` (ground truth; tests and judges only)."""
        return self.read("sim.object_pose")

    def frame_pose(self, frame_name: str):
        """X_WF of a plant frame (a body's frame has the body's name) by name (ground truth;
        tests and judges only)."""
        plant_context = self.plant.GetMyContextFromRoot(self.context)
        return self.plant.GetFrameByName(frame_name).CalcPoseInWorld(plant_context)

    def bodies_in_contact_with(self, body_name: str) -> set[str]:
        """``"<model instance>::<body>"`` of every body touching ``body_name`` now, from
        ``sim.contact_results`` (point pairs and hydroelastic surfaces; tests and judges
        only)."""
        body = self.plant.GetBodyByName(body_name).index()
        results = self.read("sim.contact_results")
        pairs = [(results.point_pair_contact_info(i).bodyA_index(),
                  results.point_pair_contact_info(i).bodyB_index())
                 for i in range(results.num_point_pair_contacts())]
        if results.num_hydroelastic_contacts():
            scene_graph = self.station.GetSubsystemByName("scene_graph")
            inspector = scene_graph.get_query_output_port().Eval(
                scene_graph.GetMyContextFromRoot(self.context)).inspector()

            def body_of(geometry):
                return self.plant.GetBodyFromFrameId(inspector.GetFrameId(geometry)).index()

            for i in range(results.num_hydroelastic_contacts()):
                surface = results.hydroelastic_contact_info(i).contact_surface()
                pairs.append((body_of(surface.id_M()), body_of(surface.id_N())))
        touching = set()
        for a, b in pairs:
            if body in (a, b):
                other = self.plant.get_body(b if a == body else a)
                instance = self.plant.GetModelInstanceName(other.model_instance())
                touching.add(f"{instance}::{other.name()}")
        return touching
