"""Letting the twin's object come to rest before anything looks at it.

An object placed upright with its lowest vertex on the table (``perception.twin.resting_pose``)
is not always in a stable pose: many of the EGAD-like shapes tip over, and some still rock a
second later. A camera frame taken while the object moves shows a pose the grasp is then planned
on, and the object is elsewhere when the hand arrives. On the cell the object is put down by a
person and lies still; in the twin, :func:`settle_object` advances the simulation until the
object's pose stays within a tolerance over a window (ground truth, ``sim.object_pose``: twin
set-up only, never a path that runs on hardware).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cell.errors import ComputationStopped
from station.errors import StationError

__all__ = ["SettleConfig", "SettleResult", "rotation_angle", "settle_object"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SettleConfig:
    min_time: float = 0.5
    """[s] simulated at least (the object drops the clearance it was placed with)."""
    max_time: float = 4.0
    """[s] simulated at most; an object still moving then is reported as such."""
    window: float = 0.2
    """[s] over which the pose must stay within the tolerances."""
    step: float = 0.05
    """[s] between reads of the object's pose."""
    tolerance: float = 5e-4
    """[m] largest motion of the object's origin over the window."""
    angle_tolerance_deg: float = 0.3
    """[deg] largest rotation over the window."""

    def __post_init__(self) -> None:
        if not (0 < self.step <= self.window and 0 <= self.min_time <= self.max_time
                and self.tolerance > 0 and self.angle_tolerance_deg > 0):
            raise StationError(f"SettleConfig needs 0 < step <= window, 0 <= min_time <= "
                               f"max_time and positive tolerances, got {self}")


@dataclass(frozen=True)
class SettleResult:
    at_rest: bool
    """The pose stayed within the tolerances over a whole window before ``max_time``."""
    time: float
    """[s] simulated."""
    moved: float
    """[m] of the object's origin from its placed pose to where it settled (or was at the end)."""
    turned_deg: float
    """[deg] from its placed orientation."""

    def describe(self) -> str:
        state = "at rest" if self.at_rest else "still moving"
        return (f"{state} after {self.time:.2f} s (moved {self.moved * 1e3:.1f} mm, turned "
                f"{self.turned_deg:.1f} deg from its placed pose)")


def _pose(sim) -> tuple[np.ndarray, np.ndarray]:
    X = sim.object_pose()
    return np.array(X.translation(), dtype=float), np.array(X.rotation().matrix(), dtype=float)


def rotation_angle(R: np.ndarray) -> float:
    """[rad] the angle of the rotation matrix ``R`` (3 x 3) about its axis."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(rotation_angle(Ra.T @ Rb)))


def settle_object(sim, config: SettleConfig = SettleConfig(),
                  should_stop: Callable[[], bool] | None = None) -> SettleResult:
    """Advance the twin ``sim`` (``station.protocols.SimulatedStationRunner``) until its object
    has been at rest for ``config.window`` (at least ``min_time``, at most ``max_time``).
    ``should_stop`` is read every step: True raises :class:`cell.errors.ComputationStopped`."""
    start = sim.time
    p0, R0 = _pose(sim)
    history: list[tuple[float, np.ndarray, np.ndarray]] = []
    at_rest = False
    while True:
        elapsed = sim.time - start
        if elapsed >= config.max_time - 1e-9:
            break
        if should_stop is not None and should_stop():
            raise ComputationStopped(f"settling the object stopped after {elapsed:.2f} s")
        sim.advance(min(config.step, config.max_time - elapsed))
        p, R = _pose(sim)
        history.append((sim.time, p, R))
        history = [h for h in history if h[0] >= sim.time - config.window - 1e-9]
        if (sim.time - start < config.min_time - 1e-9
                or history[-1][0] - history[0][0] < config.window - 1e-9):
            continue
        moved = max(float(np.linalg.norm(h[1] - p)) for h in history)
        turned = max(_angle_deg(h[2], R) for h in history)
        if moved <= config.tolerance and turned <= config.angle_tolerance_deg:
            at_rest = True
            break
    p, R = _pose(sim)
    result = SettleResult(at_rest, sim.time - start, float(np.linalg.norm(p - p0)),
                          _angle_deg(R0, R))
    (_log.info if at_rest else _log.warning)("object %s", result.describe())
    return result
