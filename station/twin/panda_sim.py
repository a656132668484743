"""Simulated Panda driver: Franka-like joint impedance tracking of a joint position command.

``tau = kp (q_c - q) + kd (v_c - v) + g(q)`` with the PD evaluated implicitly by the plant (joint
actuator PD gains, SAP), ``v_c`` from a discrete derivative of the command at ``command_period``
and ``g(q)`` the plant's gravity torques (whole plant, so the hand's weight is compensated),
clipped to the joint torque limits. Outputs are what ``PandaStatusReceiver`` gives on hardware.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    PassThrough,
    StateInterpolatorWithDiscreteDerivative,
)

from station.drivers_config import PandaDriver
from station.ports import PANDA_JOINTS

__all__ = ["set_panda_gains", "wire_panda_driver"]


def set_panda_gains(plant, instance, config: PandaDriver) -> None:
    """Give the Panda's actuators the driver's PD gains (before ``Finalize``)."""
    if len(config.kp) != 7 or len(config.kd) != 7:
        raise ValueError(f"PandaDriver.kp/kd need 7 values, got {config.kp}, {config.kd}")
    for i, name in enumerate(PANDA_JOINTS):
        actuator = plant.get_mutable_joint_actuator(
            plant.GetJointActuatorByName(name, instance).index())
        actuator.set_controller_gains(PdControllerGains(p=config.kp[i], d=config.kd[i]))


def _selector(plant, instance, size_from: int, use_velocity: bool) -> np.ndarray:
    rows = []
    for name in PANDA_JOINTS:
        joint = plant.GetJointByName(name, instance)
        row = np.zeros(size_from)
        row[joint.velocity_start() if use_velocity else joint.position_start()] = 1.0
        rows.append(row)
    return np.array(rows)


def wire_panda_driver(builder, plant, instance, config: PandaDriver) -> dict:
    """Add the driver's systems; returns ``{port name: OutputPort or InputPort}`` to export."""
    command = builder.AddNamedSystem("panda.position_input", PassThrough(7))
    interpolator = builder.AddNamedSystem(
        "panda.command_interpolator",
        StateInterpolatorWithDiscreteDerivative(7, config.command_period,
                                                suppress_initial_transient=True))
    builder.Connect(command.get_output_port(), interpolator.get_input_port())
    builder.Connect(interpolator.get_output_port(),
                    plant.get_desired_state_input_port(instance))
    if config.gravity_compensation:
        gravity = builder.AddNamedSystem(
            "panda.gravity_compensation",
            InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
        builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
        select = builder.AddNamedSystem(
            "panda.gravity_select",
            MatrixGain(_selector(plant, instance, plant.num_velocities(), use_velocity=True)))
        builder.Connect(gravity.get_output_port_generalized_force(), select.get_input_port())
        builder.Connect(select.get_output_port(), plant.get_actuation_input_port(instance))
    else:
        zero = builder.AddNamedSystem("panda.zero_feedforward", ConstantVectorSource(np.zeros(7)))
        builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(instance))
    state = plant.get_state_output_port(instance)
    split_q = builder.AddNamedSystem("panda.position_measured",
                                     MatrixGain(np.hstack([np.eye(7), np.zeros((7, 7))])))
    split_v = builder.AddNamedSystem("panda.velocity_estimated",
                                     MatrixGain(np.hstack([np.zeros((7, 7)), np.eye(7)])))
    builder.Connect(state, split_q.get_input_port())
    builder.Connect(state, split_v.get_input_port())
    return {
        "panda.position": command.get_input_port(),
        "panda.position_measured": split_q.get_output_port(),
        "panda.velocity_estimated": split_v.get_output_port(),
        "panda.state_estimated": state,
        "panda.torque_measured": plant.get_net_actuation_output_port(instance),
        "panda.torque_external": plant.get_generalized_contact_forces_output_port(instance),
    }
