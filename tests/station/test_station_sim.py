"""Every named scenario (and the defaults) builds and simulates 0.1 s; drivers track."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from cell.panda import PANDA_READY_Q
from station.ports import HandMode, hand_command, parse_hand_state
from station.scenario import Scenario, load_scenario, scenario_names
from station.twin.builder import MakeStation, station_plant
from station.twin.runner import StationSimulation


@pytest.mark.parametrize("name", [None, *sorted(scenario_names())])
def test_scenario_builds_and_simulates(name):
    scenario = Scenario() if name is None else load_scenario(name)
    station = MakeStation(scenario)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    station.GetInputPort("panda.position").FixValue(context, np.array(PANDA_READY_Q))
    station.GetInputPort("hand.command").FixValue(context, hand_command(HandMode.STOP))
    simulator.AdvanceTo(0.1)
    q = station.GetOutputPort("panda.position_measured").Eval(context)
    assert np.abs(q - PANDA_READY_Q).max() < 1e-3
    if scenario.object is not None:
        X_WO = station.GetOutputPort("sim.object_pose").Eval(context)
        assert np.all(np.isfinite(X_WO.translation()))
    for camera in scenario.cameras:
        assert station.GetOutputPort(f"{camera}.rgb_image").Eval(context).width() == 640
    assert np.all(np.isfinite(station_plant(station).GetPositions(
        station_plant(station).GetMyContextFromRoot(context))))


def test_free_hand_closes_to_its_limits_with_coupled_distals():
    sim = StationSimulation(load_scenario("no_camera"))
    sim.command_hand(hand_command(HandMode.CLOSE))
    assert sim.advance_until(lambda: all(sim.hand_state().done), timeout=3.0)
    state = sim.hand_state()
    assert not any(state.stalled) and not any(state.breakaway)
    prox, dist = np.array(state.q[2:5]), np.array(state.q[5:8])
    assert prox == pytest.approx(2.44, abs=0.03)
    assert dist == pytest.approx(prox * 0.84 / 2.44, abs=0.03)


def test_spread_move_keeps_f1_f2_coupled():
    sim = StationSimulation(load_scenario("no_camera"))
    sim.command_hand(hand_command(HandMode.MOVE, [1.0, 0.5, 0.5, 0.5]))
    assert sim.advance_until(lambda: all(sim.hand_state().done), timeout=3.0)
    state = parse_hand_state(sim.read("hand.state"))
    assert state.q[0] == pytest.approx(1.0, abs=0.03)
    assert state.q[1] == pytest.approx(state.q[0], abs=1e-3)
    assert np.array(state.q[2:5]) == pytest.approx(0.5, abs=0.03)
