"""The seams of the station the layers above use, as ``typing.Protocol``\\ s (no pydrake here).

:class:`StationRunner` is what the trial, calibration and the demo need from a running station:
time, advancing it, reading named output ports and sending commands to ``panda.position`` and
``hand.command``. The simulated twin (``station.twin.runner.StationSimulation``) implements it, and
so does the cell's ``station.hardware.runner.HardwareStationRunner`` over the real drivers
(LCM, CAN or serial, the RealSense). Simulation set-up
(teleporting the arm, ``sim.*`` ground truth) is :class:`SimulatedStationRunner` only, and no
code path that runs on hardware may need it.

:class:`SampledTrajectory` is what command streaming needs from a timed arm trajectory (the
motion planner's ``TimedTrajectory`` is one).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from station.ports import HandState

__all__ = ["SampledTrajectory", "SimulatedStationRunner", "StationRunner"]


@runtime_checkable
class StationRunner(Protocol):
    """A running station driven through its ports."""

    @property
    def time(self) -> float:
        """[s] station time (simulated time in the twin, wall time on hardware)."""
        ...

    def advance(self, duration: float) -> None:
        """Let ``duration`` [s] pass while the current commands are applied."""
        ...

    def advance_until(self, done: Callable[[], bool], timeout: float,
                      check_period: float = 0.01) -> bool:
        """Advance until ``done()`` or ``timeout`` [s]; returns whether ``done()`` held."""
        ...

    def read(self, port_name: str) -> Any:
        """The value of the named output port (``station.ports``)."""
        ...

    def panda_q(self) -> np.ndarray:
        """``panda.position_measured`` (7,) [rad]."""
        ...

    def hand_state(self) -> HandState:
        """``hand.state``, parsed."""
        ...

    def command_arm(self, function: Callable[[float], np.ndarray]) -> None:
        """``panda.position`` = ``function(t)`` [rad] (``t`` station time [s]) from now on."""
        ...

    def command_hand(self, command) -> None:
        """``hand.command`` = ``command`` (``station.ports.hand_command``) from now on."""
        ...


@runtime_checkable
class SimulatedStationRunner(StationRunner, Protocol):
    """The twin's extras: set-up and ground truth (tests, judges, benchmarks only)."""

    plant: Any
    """The station's ``MultibodyPlant``."""

    def set_arm_positions(self, q) -> None:
        """Teleport the arm to ``q`` [rad] and command it to hold there."""
        ...

    def object_pose(self) -> Any:
        """``sim.object_pose`` (``RigidTransform``)."""
        ...

    def frame_pose(self, frame_name: str) -> Any:
        """X_WF (``RigidTransform``) of a plant frame."""
        ...

    def bodies_in_contact_with(self, body_name: str) -> set[str]:
        """``"<model instance>::<body>"`` of the bodies touching ``body_name``."""
        ...


@runtime_checkable
class SampledTrajectory(Protocol):
    """A timed joint trajectory that can be sampled at the command period."""

    @property
    def duration(self) -> float:
        """[s]."""
        ...

    @property
    def checked_period(self) -> float | None:
        """[s] the command period at which the samples were checked against Franka's limits
        (None: never checked; such a trajectory is not streamed)."""
        ...

    @property
    def q_end(self) -> np.ndarray:
        """(7,) [rad] the position the trajectory ends at."""
        ...

    def sample(self, period: float) -> tuple[np.ndarray, np.ndarray]:
        """``(t (n,) [s] from 0, Q (n, 7) [rad])`` every ``period`` [s], end included."""
        ...
