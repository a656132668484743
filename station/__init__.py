"""The cell in Drake: model paths and generators, object sets, the port contract; the scenario
(``station.scenario``), the simulated twin (``station.builder.MakeStation``), its runner, hand
primitives and arm helpers (``station.runner``, ``station.hand_primitives``,
``station.arm_motion``, ``station.sequences``), perception (``station.perception``) and the
RealSense capture (``station.realsense``); later the hardware interface.

Importing this package does not import pydrake; submodules that need it import it themselves
(so ``Scenario``, ``MakeStation`` etc. are imported from their submodules).
"""

from station.drivers_config import BarrettHandDriver, PandaDriver
from station.errors import StationError
from station.paths import (
    DIRECTIVES_DIR,
    REPO_ROOT,
    SDF_DIR,
    SDF_PACKAGE,
    add_project_packages,
    load_directives,
    package_uri,
)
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
    "DIRECTIVES_DIR",
    "HAND_JOINTS",
    "HAND_MOTORS",
    "PANDA_JOINTS",
    "REPO_ROOT",
    "SDF_DIR",
    "SDF_PACKAGE",
    "SIM_PREFIX",
    "STATION_PORTS",
    "BarrettHandDriver",
    "HandMode",
    "HandState",
    "PandaDriver",
    "PortSpec",
    "StationError",
    "add_project_packages",
    "hand_command",
    "load_directives",
    "package_uri",
    "parse_hand_state",
    "station_port_names",
]
