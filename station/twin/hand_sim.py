"""Simulated BH8-282 motor controllers: per-motor references, stall detection, TorqueSwitch.

The model (parameters in :class:`station.drivers_config.BarrettHandDriver`): every motor moves a
position reference at its speed towards its goal; the plant's joint PD controllers (implicit in
SAP, clipped to the joint effort limits) track the references. A reference leads its joint by at
most ``lead_margin x stall torque / kp``, so a blocked joint is pushed with a bounded torque.

Finger k before breakaway: distal reference = ``distal_coupling`` x proximal reference (the gear
train). Proximal blocked while closing (PD torque >= ``breakaway_torque`` and slower than
``stall_velocity`` for ``detect_time``) -> breakaway: the proximal reference freezes and the distal
reference keeps closing at ``distal_speed`` until the distal stalls or reaches its limit. A
motor whose reference has reached its goal while its joint stands still short of it (held by a
load below the stall torque) counts as stalled after ``detect_time``. A
blocked distal before breakaway stalls the whole finger. A stalled motor keeps its reference
(the worm drive holds the squeeze). Opening (OPEN, or MOVE below the current angle) resets the
TorqueSwitch. The spread motor moves F1 and F2 (coupled by the model's coupler constraint);
CLOSE and OPEN leave the spread where it is.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from cell.barrett import DISTAL_MAX, GRASP_JOINTS, PROXIMAL_MAX, SPREAD_MAX
from station.drivers_config import BarrettHandDriver
from station.ports import HAND_COMMAND_SIZE, HAND_JOINTS, HAND_STATE_SIZE, HandMode

__all__ = ["BarrettHandSim", "REFERENCE_OF_JOINT"]

# Reference index (0 spread, 1..3 proximal F1..F3, 4..6 distal F1..F3) of each hand joint.
# Spread F2 (HAND_JOINTS[1]) follows the spread reference.
REFERENCE_OF_JOINT = {name: i for i, name in enumerate(GRASP_JOINTS)} | {HAND_JOINTS[1]: 0}
_LOWER = np.zeros(7)
_UPPER = np.array([SPREAD_MAX] + [PROXIMAL_MAX] * 3 + [DISTAL_MAX] * 3)
# Discrete state layout.
_CMD, _REF, _VREF, _TIMER, _BTIMER, _STALL, _BREAK, _DONE = (
    slice(0, 8), slice(8, 15), slice(15, 22), slice(22, 26), slice(26, 29), slice(29, 33),
    slice(33, 36), slice(36, 40))
_STATE_SIZE = 40


class BarrettHandSim(LeafSystem):
    """Inputs ``command`` (``hand.command``) and ``plant_state`` (the whole plant's [q; v]);
    outputs ``desired_state`` (the hand instance's PD desired state, actuator order) and
    ``state`` (``hand.state``)."""

    def __init__(self, plant, instance, config: BarrettHandDriver):
        super().__init__()
        self._config = config
        nq = plant.num_positions()
        joints = [plant.GetJointByName(name, instance) for name in HAND_JOINTS]
        self._iq = np.array([j.position_start() for j in joints])
        self._iv = np.array([nq + j.velocity_start() for j in joints])
        # Joint k of HAND_JOINTS -> reference index, to read q in reference order.
        self._q_of_ref = np.array([0, 2, 3, 4, 5, 6, 7])
        actuated = [plant.get_joint_actuator(a).joint().name()
                    for a in plant.GetJointActuatorIndices(instance)]
        self._ref_of_actuator = np.array([REFERENCE_OF_JOINT[n] for n in actuated])
        kp = np.array(config.kp, dtype=float)
        self._kp = np.array([kp[0]] + [kp[1]] * 3 + [kp[2]] * 3)
        stall = np.array([config.spread_stall_torque] + [config.breakaway_torque] * 3
                         + [config.distal_stall_torque] * 3)
        self._stall_torque = stall
        self._lead = config.lead_margin * stall / self._kp
        initial = np.zeros(_STATE_SIZE)
        initial[_CMD] = np.nan  # the first command always counts as new
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(config.control_period, 0.0, self._update)
        self._command_port = self.DeclareVectorInputPort("command", HAND_COMMAND_SIZE)
        self._plant_port = self.DeclareVectorInputPort("plant_state",
                                                       plant.num_multibody_states())
        self.DeclareVectorOutputPort("desired_state", 2 * len(actuated), self._desired,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("state", HAND_STATE_SIZE, self._hand_state)

    # Outputs --------------------------------------------------------------------------------
    def _desired(self, context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state).get_value()
        ref, vref = x[_REF], x[_VREF]
        output.SetFromVector(np.concatenate([ref[self._ref_of_actuator],
                                             vref[self._ref_of_actuator]]))

    def _hand_state(self, context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state).get_value()
        q = self._plant_port.Eval(context)[self._iq]
        output.SetFromVector(np.concatenate([q, x[_STALL], x[_BREAK], x[_DONE]]))

    # Update ---------------------------------------------------------------------------------
    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state).get_value().copy()
        command = np.asarray(self._command_port.Eval(context), dtype=float)
        plant_state = self._plant_port.Eval(context)
        q = plant_state[self._iq][self._q_of_ref]
        v = plant_state[self._iv][self._q_of_ref]
        self._apply_command_changes(x, command, q)
        old_ref = x[_REF].copy()
        self._spread_step(x, command, q, v)
        for finger in range(3):
            self._finger_step(x, finger, command, q, v)
        x[_REF] = np.clip(x[_REF], _LOWER, _UPPER)
        x[_VREF] = (x[_REF] - old_ref) / self._config.control_period
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)

    def _apply_command_changes(self, x, command, q) -> None:
        last = x[_CMD]
        for motor in range(4):
            pair = [motor, 4 + motor]
            if np.array_equal(last[pair], command[pair]):
                continue
            mode = HandMode(int(round(command[4 + motor])))
            refs = [0] if motor == 0 else [motor, 3 + motor]
            x[_REF][refs] = q[refs]
            x[_TIMER][motor] = 0.0
            x[_STALL][motor] = 0.0
            x[_DONE][motor] = 0.0
            if motor > 0:
                opening = mode in (HandMode.OPEN, HandMode.STOP) or (
                    mode == HandMode.MOVE and command[motor] < q[motor])
                if opening:
                    x[_BREAK][motor - 1] = 0.0
                x[_BTIMER][motor - 1] = 0.0
        x[_CMD] = command

    def _blocked(self, x, i, q, v) -> bool:
        torque = self._kp[i] * abs(x[_REF][i] - q[i])
        return torque >= self._stall_torque[i] and abs(v[i]) < self._config.stall_velocity

    def _stopped_short(self, reference_at_goal: bool, i: int, v) -> bool:
        """The reference has arrived but the joint stands still short of it: a load holds it
        with less than the stall torque (counted as a stall once it lasts detect_time)."""
        return reference_at_goal and abs(v[i]) < self._config.stall_velocity

    def _count(self, x, where, index, condition) -> bool:
        """Advance the detection timer ``x[where][index]``; True once it reaches detect_time."""
        timer = x[where]
        timer[index] = timer[index] + self._config.control_period if condition else 0.0
        x[where] = timer
        return timer[index] >= self._config.detect_time - 1e-12

    def _spread_step(self, x, command, q, v) -> None:
        config, dt = self._config, self._config.control_period
        mode = HandMode(int(round(command[4])))
        if x[_DONE][0] or x[_STALL][0] or mode != HandMode.MOVE:
            x[_DONE][0] = 1.0
            return
        goal = float(np.clip(command[0], 0.0, SPREAD_MAX))
        step = config.spread_speed * dt
        ref = x[_REF][0] + np.clip(goal - x[_REF][0], -step, step)
        x[_REF][0] = np.clip(ref, q[0] - self._lead[0], q[0] + self._lead[0])
        if self._count(x, _TIMER, 0, self._blocked(x, 0, q, v)):
            x[_STALL][0] = x[_DONE][0] = 1.0
        elif abs(x[_REF][0] - goal) < 1e-9 and abs(q[0] - goal) < config.position_tolerance:
            x[_DONE][0] = 1.0

    def _finger_step(self, x, finger, command, q, v) -> None:
        config, dt = self._config, self._config.control_period
        motor, p, d = finger + 1, finger + 1, finger + 4
        mode = HandMode(int(round(command[4 + motor])))
        if x[_DONE][motor] or x[_STALL][motor] or mode == HandMode.STOP:
            x[_DONE][motor] = 1.0
            return
        goal = {HandMode.CLOSE: PROXIMAL_MAX, HandMode.OPEN: 0.0}.get(
            mode, float(np.clip(command[motor], 0.0, PROXIMAL_MAX)))
        ref = x[_REF]
        if x[_BREAK][finger]:
            ref[d] = min(ref[d] + config.distal_speed * dt, DISTAL_MAX, q[d] + self._lead[d])
            x[_REF] = ref
            at_limit = ref[d] >= DISTAL_MAX - 1e-9
            if at_limit and abs(q[d] - DISTAL_MAX) < config.position_tolerance:
                x[_DONE][motor] = 1.0
            elif self._count(x, _TIMER, motor, self._blocked(x, d, q, v)
                             or self._stopped_short(at_limit, d, v)):
                x[_STALL][motor] = x[_DONE][motor] = 1.0
            return
        closing = goal > ref[p]
        step = config.finger_speed * dt
        ref[p] += np.clip(goal - ref[p], -step, step)
        dstep = max(config.distal_speed, config.distal_coupling * config.finger_speed) * dt
        ref[d] += np.clip(config.distal_coupling * ref[p] - ref[d], -dstep, dstep)
        if closing:
            ref[p] = min(ref[p], q[p] + self._lead[p])
            ref[d] = min(ref[d], q[d] + self._lead[d])
        x[_REF] = ref
        if self._count(x, _BTIMER, finger, closing and self._blocked(x, p, q, v)):
            x[_BREAK][finger] = 1.0
        at_goal = abs(ref[p] - goal) < 1e-9
        if at_goal and abs(q[p] - goal) < config.position_tolerance:
            x[_DONE][motor] = 1.0
        elif self._count(x, _TIMER, motor, (closing and self._blocked(x, d, q, v))
                         or self._stopped_short(at_goal, p, v)):
            x[_STALL][motor] = x[_DONE][motor] = 1.0
