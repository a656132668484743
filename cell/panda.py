"""Facts of the Franka Emika Panda arm, defined once: model and joint names, Franka's joint
limits and the ready pose. The SDF generator (``cell.authoring.panda``), the station's drivers,
the motion planner and calibration all import them from here.

Limits: Franka Control Interface documentation, "Robot and interface specifications": position
[rad], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3], torque [N m], per joint 1..7.
No pydrake import here.
"""

from __future__ import annotations

import math

__all__ = [
    "PANDA_BASE_FRAME",
    "PANDA_COMMAND_PERIOD",
    "PANDA_CONTROL_MODE_POSITION",
    "PANDA_DRIVER_EXPIRE",
    "PANDA_DDDQ_MAX",
    "PANDA_DDQ_MAX",
    "PANDA_DQ_MAX",
    "PANDA_FLANGE_FRAME",
    "PANDA_JOINTS",
    "PANDA_MODEL",
    "PANDA_Q_MAX",
    "PANDA_Q_MIN",
    "PANDA_READY_Q",
    "PANDA_TAU_MAX",
]

PANDA_MODEL = "panda"
"""Model instance name of the arm in the cell's directives and the generated SDF."""

PANDA_JOINTS: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
"""The seven actuated joints, in the order of every 7-vector of arm positions."""

PANDA_BASE_FRAME = "panda_link0"
"""The arm's base frame (the station's world origin)."""
PANDA_FLANGE_FRAME = "panda_link8"
"""The flange frame the adapter and hand are mounted on."""

PANDA_Q_MIN = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
PANDA_Q_MAX = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
PANDA_DQ_MAX = (2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100)
PANDA_DDQ_MAX = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
PANDA_DDDQ_MAX = (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)
PANDA_TAU_MAX = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)

PANDA_READY_Q = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
"""[rad] the ready (home) configuration: every trial starts and ends here."""


# -- drake-franka-driver's LCM protocol (read from its source; FACTS) -------------------------
PANDA_COMMAND_PERIOD = 1e-3
"""[s] libfranka's control period: commands must arrive every 1 ms."""
PANDA_CONTROL_MODE_POSITION = 1
"""``lcmt_panda_status.CONTROL_MODE_POSITION``: a position command has
``control_mode_expected = 1``, 7 positions and no velocities or torques."""
PANDA_DRIVER_EXPIRE = 0.1
"""[s] the driver's default ``--expire_sec``: a command whose ``utime`` (wall clock, us since
the epoch) is further than this from the driver's clock is ignored; it keeps the last one."""

