"""Success judge of a grasp trial (the paper's criterion): after lifting, returning to the start
pose and rotating the hand by +-90 degrees about joint 7, the object is still held above the
table.

:class:`Judge` is the seam; :class:`SimJudge` is the twin's. In simulation the judge is the only
trial code that reads ``sim.object_pose`` (ground truth). A hardware judge (the hand's joint
state and the operator's verdict) is not built yet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from station.protocols import SimulatedStationRunner

__all__ = ["Judge", "JudgeConfig", "JudgeResult", "SimJudge"]


@dataclass(frozen=True)
class JudgeConfig:
    min_rise: float = 0.05
    """[m] the object's centre must be at least this much above where it started."""
    max_palm_distance: float = 0.25
    """[m] and at most this far from the palm frame (held, not lying on the robot)."""


@dataclass
class JudgeResult:
    success: bool
    status: str
    """``held``, ``dropped (...)``, ``not_near_hand (...)``, or ``not_judged: <why>``."""
    rise: float | None = None
    """[m] object centre height above its start."""
    palm_distance: float | None = None
    """[m] object centre to palm frame origin."""


@runtime_checkable
class Judge(Protocol):
    """Created before the trial moves anything (it may record the start); asked once at the
    end of the execution."""

    def judge(self, palm_position_W) -> JudgeResult:
        """``palm_position_W``: the hand frame origin [m] from the arm's measured joints."""
        ...


class SimJudge:
    """Reads the object's true pose at the start of the trial and at the end."""

    def __init__(self, sim: SimulatedStationRunner, config: JudgeConfig = JudgeConfig()):
        self.sim, self.config = sim, config
        self.start = np.array(sim.object_pose().translation())

    def judge(self, palm_position_W) -> JudgeResult:
        """``palm_position_W``: the hand frame origin [m] from the arm's measured joints."""
        p = np.array(self.sim.object_pose().translation())
        rise = float(p[2] - self.start[2])
        distance = float(np.linalg.norm(p - np.asarray(palm_position_W)))
        if rise < self.config.min_rise:
            return JudgeResult(False, f"dropped (object rose {rise:.3f} m < "
                                      f"{self.config.min_rise} m)", rise, distance)
        if distance > self.config.max_palm_distance:
            return JudgeResult(False, f"not_near_hand ({distance:.3f} m from the palm)", rise,
                               distance)
        return JudgeResult(True, "held", rise, distance)
