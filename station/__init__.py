"""The cell's Drake diagram, in rooms (``station/README.md``):

- at the top, what the twin and the cell share: the port contract (``station.ports``), the seams
  (``station.protocols``), the typed scenario and the drivers' configs (``station.scenario``,
  ``station.drivers_config``), the scenario's object and camera pose (``station.scene_object``,
  ``station.camera_pose``), command streaming at 1 kHz (``station.streaming``), the hand
  primitives and the errors;
- ``station.twin``: the simulated twin (``station.twin.builder.MakeStation`` with its simulated
  Panda, BH8-282 and D435 cameras; ``station.twin.runner.StationSimulation``);
- ``station.hardware``: the real cell's drivers (``station.hardware.connect.connect_hardware``:
  the Panda over LCM, the Barrett over CAN or serial, the RealSense);
- ``station.standins``: the drivers' stand-ins for tests and dry runs.

The twin and the hardware never import each other and the top imports neither
(``tests/test_layers.py``). Layers (``docs/architecture.md``): the station imports only the
cell's facts and models (``cell``, ``objects``); perception, planner, motion, models,
calibration and the trial build on it.

Importing this package does not import pydrake; submodules that need it import it themselves
(so ``Scenario``, ``MakeStation`` etc. are imported from their submodules).
"""

from station.drivers_config import BarrettHandDriver, PandaDriver
from station.errors import StationError
from station.ports import (
    CAMERA_PORTS,
    HAND_JOINTS,
    HAND_MOTORS,
    PANDA_JOINTS,
    SIM_PREFIX,
    STATION_PORTS,
    HandMode,
    HandState,
    PortSpec,
    hand_command,
    parse_hand_state,
    station_port_names,
)

__all__ = [
    "CAMERA_PORTS",
    "HAND_JOINTS",
    "HAND_MOTORS",
    "PANDA_JOINTS",
    "SIM_PREFIX",
    "STATION_PORTS",
    "BarrettHandDriver",
    "HandMode",
    "HandState",
    "PandaDriver",
    "PortSpec",
    "StationError",
    "hand_command",
    "parse_hand_state",
    "station_port_names",
]
