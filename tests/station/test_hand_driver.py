"""The simulated BH8-282 driver alone, against a scripted joint state: TorqueSwitch breakaway
(proximal blocked -> distal keeps closing), stall, and reset on opening."""

from __future__ import annotations

import numpy as np
import pytest

from station.drivers_config import BarrettHandDriver
from station.ports import HAND_JOINTS, HandMode, hand_command, parse_hand_state
from station.scenario import load_scenario
from station.twin.builder import MakeStation, station_plant
from station.twin.hand_sim import BarrettHandSim

CONFIG = BarrettHandDriver()


@pytest.fixture(scope="module")
def plant():
    return station_plant(MakeStation(load_scenario("no_camera")))


def _run(plant, command, joint_model, steps: int, driver=None, context=None):
    """Step the driver; ``joint_model(ref) -> (q, v)`` in HAND_JOINTS order emulates the hand."""
    if driver is None:
        driver = BarrettHandSim(plant, plant.GetModelInstanceByName("bh282"), CONFIG)
        context = driver.CreateDefaultContext()
    hand = plant.GetModelInstanceByName("bh282")
    iq = [plant.GetJointByName(n, hand).position_start() for n in HAND_JOINTS]
    iv = [plant.num_positions() + plant.GetJointByName(n, hand).velocity_start()
          for n in HAND_JOINTS]
    x = np.zeros(plant.num_multibody_states())
    q = np.zeros(8)
    for _ in range(steps):
        x[iq], x[iv] = joint_model(q)
        driver.GetInputPort("command").FixValue(context, command)
        driver.GetInputPort("plant_state").FixValue(context, x)
        state = driver.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(state.get_vector().get_value())
        ref = context.get_discrete_state_vector().get_value()[8:15]
        q = np.array([ref[0], ref[0], *ref[1:4], *ref[4:7]])  # joints follow references
    driver.GetInputPort("plant_state").FixValue(context, x)
    return parse_hand_state(driver.GetOutputPort("state").Eval(context)), driver, context


def test_breakaway_then_distal_keeps_closing(plant):
    blocked_at = 0.8

    def proximal_blocked(ref):
        q = ref.copy()
        q[2:5] = np.minimum(q[2:5], blocked_at)  # proximal links stopped by contact
        return q, np.zeros(8)

    state, *_ = _run(plant, hand_command(HandMode.CLOSE), proximal_blocked, 1500)
    assert all(state.breakaway)
    assert np.array(state.q[2:5]) == pytest.approx(blocked_at)
    # The distal links went on to their 0.84 rad limit, beyond the coupled 0.344 x 0.8.
    assert np.array(state.q[5:8]) == pytest.approx(0.84, abs=1e-6)
    assert all(state.done[1:])


def test_fully_blocked_finger_stalls_and_opening_resets_the_switch(plant):
    def all_blocked(ref):
        q = ref.copy()
        q[2:5] = np.minimum(q[2:5], 0.8)
        q[5:8] = np.minimum(q[5:8], 0.4)
        return q, np.zeros(8)

    state, driver, context = _run(plant, hand_command(HandMode.CLOSE), all_blocked, 1500)
    assert all(state.stalled[1:]) and all(state.breakaway)
    state, *_ = _run(plant, hand_command(HandMode.OPEN), lambda ref: (ref, np.zeros(8)), 1500,
                     driver, context)
    assert not any(state.breakaway) and not any(state.stalled)
    assert np.array(state.q[2:]) == pytest.approx(0.0, abs=1e-6)


def test_distal_held_just_short_of_its_limit_counts_as_stalled(plant):
    """After breakaway the distal reference reaches its 0.84 rad limit while a load holds the
    link at 0.80 rad with less than the stall torque: the motion ends as a stall (it used to
    wait for the limit forever and CLOSE timed out)."""
    def held_short(ref):
        q = ref.copy()
        q[2:5] = np.minimum(q[2:5], 0.8)
        q[5:8] = np.minimum(q[5:8], 0.80)
        return q, np.zeros(8)

    state, *_ = _run(plant, hand_command(HandMode.CLOSE), held_short, 1500)
    assert all(state.breakaway)
    assert all(state.done[1:]) and all(state.stalled[1:])
    assert np.array(state.q[5:8]) == pytest.approx(0.80)
