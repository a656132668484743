"""The cell's Drake diagram: the typed scenario (``station.scenario``), the station builder
(``station.twin.builder.MakeStation``) with its simulated drivers (Panda joint impedance, BH8-282
TorqueSwitch, D435 cameras), the port contract (``station.ports``), the runner of the simulated
twin (``station.twin.runner``, a ``StationRunner``), command streaming at 1 kHz
(``station.streaming``), the hand primitives and the RealSense capture
(``station.hardware.realsense``).

Layers (``docs/architecture.md``): the station imports only the cell's facts and models
(``cell``, ``objects``); perception, planner, models, calibration and the trial build on it.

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
