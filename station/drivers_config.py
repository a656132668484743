"""Driver configurations (the tagged union ``Scenario.model_drivers``), every gain with units.

Plain dataclasses without pydrake imports so that the hardware side can share them.
"""


from dataclasses import dataclass, field

from cell.barrett import DISTAL_COUPLING, HAND_MODEL, SERIAL_BAUD

__all__ = ["BarrettHandDriver", "PandaDriver"]


@dataclass
class PandaDriver:
    """Franka Panda in joint-position mode.

    Simulation: the commanded positions go through a discrete derivative (``command_period``)
    into joint PD controllers evaluated implicitly by the plant (SAP), plus the plant's gravity
    torques as feed-forward: ``tau = kp (q_c - q) + kd (v_c - v) + g(q)``, clipped to the joint
    torque limits (87/12 N m). This is Franka's joint impedance controller; the default gains are
    libfranka's ``joint_impedance_control`` example gains. Hardware: ``lcm_bus`` and the
    drake-franka-driver channels.
    """

    kp: list[float] = field(default_factory=lambda: [600.0, 600.0, 600.0, 600.0, 250.0, 150.0,
                                                     50.0])
    """Joint stiffness [N m/rad]."""
    kd: list[float] = field(default_factory=lambda: [50.0, 50.0, 50.0, 20.0, 20.0, 20.0, 10.0])
    """Joint damping [N m s/rad]."""
    gravity_compensation: bool = True
    command_period: float = 0.001
    """[s] of the command's discrete derivative (libfranka's 1 kHz)."""
    hand_model_name: str = HAND_MODEL
    lcm_bus: str = "default"
    command_channel: str = "PANDA_COMMAND"
    status_channel: str = "PANDA_STATUS"


@dataclass
class BarrettHandDriver:
    """BH8-282: one spread motor (F1 and F2 coupled) and three finger motors with TorqueSwitch.

    Simulation (``station.twin.hand_sim``): each motor moves a position reference at its speed;
    joint PD controllers (implicit in the plant, clipped to the joint effort limits) track it.
    Before breakaway a finger's distal reference is ``distal_coupling`` x its proximal reference.
    When the proximal link is blocked (its PD torque >= ``breakaway_torque`` while slower than
    ``stall_velocity`` for ``detect_time``) the TorqueSwitch breaks away: the proximal reference
    freezes (the worm gear holds it) and the motor drives the distal link alone until it stalls
    (torque >= ``distal_stall_torque``) or reaches its limit. A stalled motor keeps its
    reference, so it keeps squeezing with the stall torque (non-backdrivable worm drive).
    """

    control_period: float = 0.002
    """[s] of the simulated motor controllers (the pucks run faster; the plant step suffices)."""
    finger_speed: float = 1.5
    """[rad/s] proximal closing/opening speed (full 2.44 rad range in ~1.6 s)."""
    distal_speed: float = 1.0
    """[rad/s] distal speed after breakaway."""
    spread_speed: float = 1.5
    """[rad/s]."""
    distal_coupling: float = DISTAL_COUPLING
    """Distal / proximal angle ratio before breakaway (public ROS descriptions)."""
    kp: list[float] = field(default_factory=lambda: [5.0, 20.0, 10.0])
    """PD stiffness [N m/rad] of spread, proximal, distal joints."""
    kd: list[float] = field(default_factory=lambda: [0.1, 0.15, 0.05])
    """PD damping [N m s/rad] of spread, proximal, distal joints."""
    breakaway_torque: float = 1.2
    """[N m] proximal torque at which the TorqueSwitch releases (effort limit 2.4 N m)."""
    distal_stall_torque: float = 0.6
    """[N m] distal torque counted as a stall (effort limit 1.0 N m)."""
    spread_stall_torque: float = 0.6
    """[N m] spread torque counted as a stall (effort limit 1.0 N m)."""
    lead_margin: float = 1.3
    """A reference leads its joint by at most this x the stall torque / kp (bounded squeeze)."""
    stall_velocity: float = 0.1
    """[rad/s] below which a joint counts as stopped."""
    detect_time: float = 0.02
    """[s] a stall / breakaway condition must last."""
    position_tolerance: float = 0.02
    """[rad] goal reached."""
    can_interface: str = "socketcan"
    """Hardware: the python-can interface of the hand's bus (socketcan, pcan, virtual,
    udp_multicast, ...)."""
    can_channel: str = "can0"
    """Hardware: its channel (SocketCAN: the network interface; udp_multicast: the group)."""
    can_bitrate: int = 0
    """Hardware: [bit/s] for interfaces that set it (pcan: 1 000 000); 0: the interface's own
    (SocketCAN's is set with ``ip link``)."""
    can_timeout: float = 0.5
    """Hardware: [s] a puck has to answer."""
    serial_port: str = ""
    """Hardware: the older BH8-262's serial device (e.g. ``/dev/ttyUSB0``); when given, the
    hand is driven over it (``station.hardware.barrett_serial``) instead of CAN."""
    serial_baud: int = SERIAL_BAUD
    """Hardware: [bit/s] of the serial line."""
