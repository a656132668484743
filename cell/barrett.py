"""Facts of the Barrett BH8-282 hand, defined once: model, frame and joint names, motor names,
joint ranges, the distal coupling and the joint velocity / effort limits. The SDF generator
(``cell.authoring.barrett``), the hand driver, the kinematics layer's checks and the motion
planner import them from here. No pydrake import here.
"""

from __future__ import annotations

import math

__all__ = [
    "CAN_BITRATE",
    "CAN_CMD",
    "CAN_COUNTS_PER_TURN",
    "CAN_FINGER_RATIO",
    "CAN_GROUP_HAND",
    "CAN_HOST_ID",
    "CAN_MODE",
    "CAN_PROPERTY",
    "CAN_PUCK_IDS",
    "CAN_SPREAD_RATIO",
    "DISTAL_COUPLING",
    "DISTAL_EFFORT_MAX",
    "DISTAL_MAX",
    "DISTAL_VELOCITY_MAX",
    "GRASP_JOINTS",
    "HAND_BASE_LINK",
    "HAND_FRAME",
    "HAND_JOINTS",
    "HAND_MODEL",
    "HAND_MOTORS",
    "PAD_FRICTION",
    "PROXIMAL_EFFORT_MAX",
    "PROXIMAL_MAX",
    "PROXIMAL_VELOCITY_MAX",
    "SPREAD_EFFORT_MAX",
    "SPREAD_MAX",
    "SPREAD_VELOCITY_MAX",
    "SERIAL_BAUD",
    "SERIAL_FINGER_COUNTS",
    "SERIAL_MOTOR_PREFIX",
    "SERIAL_PROMPT",
    "SERIAL_SPREAD_COUNTS",
    "opened_posture",
]

HAND_MODEL = "bh282"
"""Model instance name of the hand in the cell's directives and the generated SDF."""

HAND_BASE_LINK = "bh_base_link"
"""The palm body."""

HAND_FRAME = "bh_palm"
"""The hand frame H of every grasp: palm centre at the height of the proximal joint axes, +z
the approach direction out of the palm."""

HAND_JOINTS: tuple[str, ...] = (
    "bh_j11_joint", "bh_j21_joint",                 # spread F1, F2 (one motor)
    "bh_j12_joint", "bh_j22_joint", "bh_j32_joint",  # proximal F1..F3
    "bh_j13_joint", "bh_j23_joint", "bh_j33_joint",  # distal F1..F3
)
"""Order of the 8 hand joint positions (``hand.state``, the planner's hand vector).
``q[[0, 2, 3, 4, 5, 6, 7]]`` is the grasp vector ``[spread, prox1, prox2, prox3, dist1, dist2,
dist3]``."""

GRASP_JOINTS: tuple[str, ...] = tuple(HAND_JOINTS[i] for i in (0, 2, 3, 4, 5, 6, 7))
"""The joints of the 7-vector grasp posture ``[spread, prox1..3, dist1..3]`` (spread F2 follows
spread F1)."""

HAND_MOTORS: tuple[str, ...] = ("spread", "finger1", "finger2", "finger3")
"""The four motors (pucks 14, 11, 12, 13)."""

SPREAD_MAX = math.pi
"""[rad] spread range 0..180 deg."""
PROXIMAL_MAX = 2.44
"""[rad] proximal range 0..140 deg."""
DISTAL_MAX = 0.84
"""[rad] distal range 0..48 deg."""
DISTAL_COUPLING = DISTAL_MAX / PROXIMAL_MAX
"""Distal / proximal angle of a finger moved before the TorqueSwitch's breakaway (~0.344, the
ratio of the ranges, as in the public ROS descriptions)."""


def opened_posture(q_grasp, opening: float) -> list[float]:
    """The grasp vector ``[spread, prox1..3, dist1..3]`` [rad] of a hand whose fingers' motors
    stand ``opening`` [rad] short of ``q_grasp``'s proximal angles (not below 0): the spread
    kept, each proximal joint opened, each distal joint where the TorqueSwitch puts it for that
    proximal angle (``DISTAL_COUPLING``). This is the posture the motors command: a pre-shape."""
    q = [float(v) for v in q_grasp]
    proximal = [max(v - float(opening), 0.0) for v in q[1:4]]
    return [q[0], *proximal, *(DISTAL_COUPLING * v for v in proximal)]

PAD_FRICTION = 0.5
"""Coulomb friction [-] of the hand's links and pads on the grasped objects: the one value the
simulated twin's contacts, the grasp evaluation (epsilon), the ranking and the annealer use
unless a scenario says otherwise. Chosen between GraspIt!'s static coefficients for plastic-wood
(0.4) and rubber-plastic (1.0): the BH8-282's pads are thin hard rubber on household plastic,
wood and metal, so the soft-rubber figure is optimistic and the plastic figure pessimistic."""

# Estimates: full range in about 1 s; 2 kg held at the fingertip of a 0.12 m finger gives
# ~2.4 N m at the proximal joint.
SPREAD_VELOCITY_MAX = 3.14
"""[rad/s]."""
PROXIMAL_VELOCITY_MAX = 2.44
"""[rad/s]."""
DISTAL_VELOCITY_MAX = 0.84
"""[rad/s]."""
SPREAD_EFFORT_MAX = 1.0
"""[N m]."""
PROXIMAL_EFFORT_MAX = 2.4
"""[N m]."""
DISTAL_EFFORT_MAX = 1.0
"""[N m]."""


# -- the BH8-280/282's CAN protocol ("pucks", one per motor; Barrett BH8-series documentation) --
CAN_BITRATE = 1_000_000
"""[bit/s]."""
CAN_HOST_ID = 0
CAN_PUCK_IDS: dict[str, int] = {"spread": 14, "finger1": 11, "finger2": 12, "finger3": 13}
"""Puck id of each of ``HAND_MOTORS``. A frame's id is ``(from << 5) | to``."""
CAN_GROUP_HAND = 0x405
"""Frame id of a message to every puck of the hand (group bit 0x400, group 5)."""
CAN_PROPERTY: dict[str, int] = {"MODE": 8, "CMD": 29, "MV": 45, "P": 48, "DP": 50, "E": 52,
                                "OT": 54, "CT": 56, "CTS": 68}
"""Property ids: set = ``[0x80 | id, 0, int32 little-endian]``, get = ``[id]``; a puck answers
a get with the set form."""
CAN_CMD: dict[str, int] = {"HI": 13, "CLOSE": 18, "MOVE": 19, "OPEN": 20, "TERM": 21}
"""Values of the CMD property (HI: initialise, homing the motor; TERM: release)."""
CAN_MODE: dict[str, int] = {"IDLE": 0, "TORQUE": 2, "PID": 3, "VEL": 4, "TRAP": 5}
"""Values of the MODE property: IDLE when a motion has ended or a motor stalled."""
CAN_COUNTS_PER_TURN = 4096
"""CTS: encoder counts per motor turn."""
CAN_FINGER_RATIO = 125.0
"""Motor turns per turn of a finger's proximal (inner) joint."""
CAN_SPREAD_RATIO = 17.5
"""Motor turns per turn of the spread."""


# -- the older BH8-262's serial protocol (ASCII over RS-232; Barrett BH8-series documentation) --
SERIAL_BAUD = 9600
"""[bit/s] the hand's default rate."""
SERIAL_PROMPT = "=> "
"""Ends every answer: the hand is ready for the next command (after a motion: it has ended)."""
SERIAL_MOTOR_PREFIX: dict[str, str] = {"spread": "S", "finger1": "1", "finger2": "2",
                                       "finger3": "3"}
"""Command prefix of each of ``HAND_MOTORS``; ``G`` addresses the three fingers, none all four.
A command is ``[prefix]CMD [args]\r``; the hand echoes it, answers, then prompts."""
SERIAL_FINGER_COUNTS = 17_800
"""Encoder counts of a finger's proximal joint at ``PROXIMAL_MAX`` (0 counts: open)."""
SERIAL_SPREAD_COUNTS = 3_150
"""Encoder counts of the spread at ``SPREAD_MAX``."""
