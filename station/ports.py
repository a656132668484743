"""The station's port names and vector layouts: one list that the simulated twin and the hardware
interface both export (``docs/architecture.md``, "The port contract"). Joint and motor
names are the cell's (``cell.panda``, ``cell.barrett``), re-exported here.

No pydrake import here: apps and the hardware side can read the contract without Drake.

Units: joint positions [rad], velocities [rad/s], torques [N m], images as Drake's ``ImageRgba8U``
(colour), ``ImageDepth32F`` (depth [m], ``inf`` beyond ``z_far``), ``ImageLabel16I`` (labels),
poses as ``RigidTransform``. Ports whose name starts with ``sim.`` exist only in simulation; no code
path that runs on hardware may read them.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from cell.barrett import HAND_JOINTS, HAND_MOTORS
from cell.panda import PANDA_JOINTS

__all__ = [
    "CAMERA_PORTS",
    "HAND_COMMAND_SIZE",
    "HAND_JOINTS",
    "HAND_MOTORS",
    "HAND_STATE_SIZE",
    "PANDA_JOINTS",
    "SIM_PREFIX",
    "STATION_PORTS",
    "HandMode",
    "HandState",
    "PortSpec",
    "hand_command",
    "parse_hand_state",
    "station_port_names",
]

SIM_PREFIX = "sim."
"""Prefix of the ports that exist only in simulation."""


class HandMode(enum.IntEnum):
    """Per-motor command mode in ``hand.command`` (stored as a float)."""

    STOP = 0
    """Hold the current position (the motor stops where it is)."""
    MOVE = 1
    """Move to the target: spread angle, or the finger's proximal angle [rad]."""
    CLOSE = 2
    """Close until stall (fingers; TorqueSwitch breakaway applies). Spread: hold."""
    OPEN = 3
    """Open fully (fingers to 0 rad). Spread: hold."""


HAND_COMMAND_SIZE = 8
"""``hand.command`` = ``[target_spread, target_f1, target_f2, target_f3, mode_spread, mode_f1,
mode_f2, mode_f3]``; targets [rad] are used by MOVE only; modes are :class:`HandMode` values.
A changed command restarts the motors (clears stall and done flags)."""

HAND_STATE_SIZE = 19
"""``hand.state`` = ``[q (8, order HAND_JOINTS) [rad], stalled (4, HAND_MOTORS), breakaway (3,
fingers 1..3), done (4, HAND_MOTORS)]``; flags are 0.0 or 1.0. ``stalled``: the motor stopped
against a load before its goal; ``breakaway``: the finger's TorqueSwitch has released (proximal
link blocked, distal link closing alone); ``done``: the motor's motion has ended (goal reached,
stalled, or STOP)."""


def hand_command(modes, targets=(0.0, 0.0, 0.0, 0.0)) -> list[float]:
    """The ``hand.command`` vector. ``modes``: one :class:`HandMode` for all motors or four."""
    if isinstance(modes, HandMode | int):
        modes = (modes,) * 4
    modes, targets = list(modes), [float(t) for t in targets]
    if len(modes) != 4 or len(targets) != 4:
        raise ValueError(f"need 4 modes and 4 targets (motors {HAND_MOTORS}), got "
                         f"{len(modes)} and {len(targets)}")
    return targets + [float(HandMode(m)) for m in modes]


@dataclass(frozen=True)
class HandState:
    """``hand.state`` split into its fields."""

    q: tuple[float, ...]
    stalled: tuple[bool, ...]
    breakaway: tuple[bool, ...]
    done: tuple[bool, ...]

    @property
    def grasp_q(self) -> tuple[float, ...]:
        """``[spread, prox1, prox2, prox3, dist1, dist2, dist3]`` [rad] (the grasp order)."""
        return (self.q[0],) + tuple(self.q[2:])


def parse_hand_state(vector) -> HandState:
    values = [float(x) for x in vector]
    if len(values) != HAND_STATE_SIZE:
        raise ValueError(f"hand.state has {HAND_STATE_SIZE} entries, got {len(values)}")
    flags = [v > 0.5 for v in values[8:]]
    return HandState(tuple(values[:8]), tuple(flags[:4]), tuple(flags[4:7]), tuple(flags[7:]))


@dataclass(frozen=True)
class PortSpec:
    """One exported port: ``name``, direction (``"in"``/``"out"``), kind (``"vector"`` with
    ``size``, or the abstract value type's name) and its meaning."""

    name: str
    direction: str
    kind: str
    size: int
    doc: str


STATION_PORTS: tuple[PortSpec, ...] = (
    PortSpec("panda.position", "in", "vector", 7,
             "Panda joint position command [rad] (Franka joint position interface)."),
    PortSpec("hand.command", "in", "vector", HAND_COMMAND_SIZE,
             "BH8-282 per-motor targets and modes (see HAND_COMMAND_SIZE)."),
    PortSpec("panda.position_measured", "out", "vector", 7, "Measured joint positions [rad]."),
    PortSpec("panda.velocity_estimated", "out", "vector", 7,
             "Estimated joint velocities [rad/s]."),
    PortSpec("panda.state_estimated", "out", "vector", 14, "[position, velocity]."),
    PortSpec("panda.torque_measured", "out", "vector", 7,
             "Measured joint torques tau_J [N m] (the actuators' output)."),
    PortSpec("panda.torque_external", "out", "vector", 7,
             "External joint torques [N m] (applied to the arm by contacts)."),
    PortSpec("hand.state", "out", "vector", HAND_STATE_SIZE,
             "BH8-282 joint positions and per-motor flags (see HAND_STATE_SIZE)."),
    PortSpec("sim.object_pose", "out", "RigidTransform", 0,
             "Ground-truth pose X_WO of the scenario's object (sim only)."),
    PortSpec("sim.contact_results", "out", "ContactResults", 0,
             "The plant's contact results (sim only)."),
)
"""The ports every station exports (``sim.object_pose`` only when the scenario has an object)."""

CAMERA_PORTS: tuple[PortSpec, ...] = (
    PortSpec("{camera}.rgb_image", "out", "ImageRgba8U", 0, "Colour image."),
    PortSpec("{camera}.depth_image_32f", "out", "ImageDepth32F", 0,
             "Depth [m] aligned to the colour image (0: no data)."),
    PortSpec("{camera}.X_WC", "out", "RigidTransform", 0, "Pose of the colour camera in world."),
    PortSpec("{camera}.camera_info", "out", "CameraInfo", 0,
             "Intrinsics of the colour image (and so of the aligned depth), as Value[object]."),
    PortSpec("{camera}.depth_camera_info", "out", "CameraInfo", 0,
             "Intrinsics of the depth image output, as Value[object]."),
    PortSpec("{camera}.frame_valid", "out", "vector", 1,
             "1.0 when the latest frame is usable (always in simulation), else 0.0."),
    PortSpec("sim.{camera}.label_image", "out", "ImageLabel16I", 0,
             "Per-pixel render labels (the plant's body index; sim only)."),
)
"""Per camera ``{camera}`` (a key of ``Scenario.cameras``); the label image only when the
camera's ``label`` is true, the depth image only when its ``depth`` is true."""


def station_port_names(camera_names=(), has_object: bool = True, camera_flags=None) -> list[str]:
    """Every port name a station exports, inputs first, in the order of the lists above.

    ``camera_flags``: optional ``{camera: (depth, label)}``; cameras default to both.
    """
    names = [p.name for p in STATION_PORTS if has_object or p.name != "sim.object_pose"]
    for camera in camera_names:
        depth, label = (camera_flags or {}).get(camera, (True, True))
        for spec in CAMERA_PORTS:
            if ("depth" in spec.name and not depth) or ("label" in spec.name and not label):
                continue
            names.append(spec.name.format(camera=camera))
    return names
