"""The close-lift-rotate sequence of the real-robot protocol (hand already around the object),
used by ``apps/station_demo.py`` and ``benchmarks/bench_station.py``; the trial will use it too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from station.arm_motion import ArmMotionConfig, arm_lift, arm_rotate_joint7, solve_hand_ik
from station.hand_primitives import hand_close_until_stall
from station.model_authoring.panda import PANDA_READY_Q
from station.scene_object import object_extents

__all__ = ["SequenceResult", "close_lift_rotate", "pose_hand_over_object"]


@dataclass
class SequenceResult:
    success: bool
    status: str
    """``ok`` or the name of the failed phase with its status."""
    phases: dict[str, bool] = field(default_factory=dict)
    sim_time: float = 0.0
    """[s] simulated."""
    wall_time: float = 0.0
    """[s]."""


def pose_hand_over_object(sim, scenario, clearance: float = 0.012) -> bool:
    """Teleport the arm so that the palm faces down ``clearance`` [m] above the top of the
    scenario's (upright) object, centred on it (simulation set-up). Returns IK success."""
    X_WO = sim.object_pose()
    top = X_WO.translation()[2] + object_extents(scenario.object)[2] / 2.0
    X_WH = RigidTransform(RotationMatrix.MakeXRotation(np.pi),
                          [*X_WO.translation()[:2], top + clearance])
    q = solve_hand_ik(sim.plant, X_WH, PANDA_READY_Q)
    if q is None:
        return False
    sim.set_arm_positions(q)
    return True


def close_lift_rotate(sim, lift: float = 0.15, angles=(np.pi / 2, -np.pi / 2, -np.pi / 2,
                                                        np.pi / 2),
                      config: ArmMotionConfig = ArmMotionConfig()) -> SequenceResult:
    """Close until stall, lift by ``lift`` [m], rotate joint 7 by each of ``angles`` [rad]."""
    start, wall = sim.time, time.perf_counter()
    result = SequenceResult(True, "ok")
    steps = [("close", lambda: hand_close_until_stall(sim)),
             ("lift", lambda: arm_lift(sim, lift, config))]
    steps += [(f"rotate_{k}", lambda a=a: arm_rotate_joint7(sim, a, config))
              for k, a in enumerate(angles)]
    for name, step in steps:
        outcome = step()
        result.phases[name] = outcome.success
        if not outcome.success:
            result.success, result.status = False, f"{name}: {outcome.status}"
            break
    result.sim_time = sim.time - start
    result.wall_time = time.perf_counter() - wall
    return result
