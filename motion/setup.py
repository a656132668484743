"""Simulation set-up with the motion planner's IK: put the arm of the twin where a test, a
benchmark or the demo starts (the palm facing down just above the scenario's object). The arm
is teleported (``SimulatedStationRunner.set_arm_positions``), so this is for the twin only; on
hardware every motion is planned and streamed.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from motion.ik import IkResult, solve_hand_ik
from motion.model import PlanningModel
from station.protocols import SimulatedStationRunner
from station.scene_object import object_extents

__all__ = ["hand_over_object_pose", "pose_hand_over_object"]


def hand_over_object_pose(X_WO: RigidTransform, height: float, clearance: float
                          ) -> RigidTransform:
    """X_WH with the approach axis +z_H pointing down, ``clearance`` [m] above the top of an
    upright object of ``height`` [m] whose centre is at ``X_WO``, centred on it."""
    top = X_WO.translation()[2] + height / 2.0
    return RigidTransform(RotationMatrix.MakeXRotation(np.pi),
                          [*X_WO.translation()[:2], top + clearance])


def pose_hand_over_object(sim: SimulatedStationRunner, scenario, clearance: float = 0.012,
                          model: PlanningModel | None = None) -> IkResult:
    """Teleport the twin's arm so that the palm faces down ``clearance`` [m] above the top of
    the scenario's (upright) object. IK is the planner's (joint limits, minimum distance to the
    table and the cell, collision-checked; ``model`` default: the scenario's cell without the
    object, which the open hand hovers over). The arm moves only when IK succeeds."""
    model = model or PlanningModel.for_scenario(scenario)
    X_WH = hand_over_object_pose(sim.object_pose(), object_extents(scenario.object)[2],
                                 clearance)
    result = solve_hand_ik(model, X_WH, model.q_ready, np.zeros(len(model.hand_index)))
    if result.success:
        sim.set_arm_positions(result.q)
    return result
