"""The demo's set-up on any ``StationRunner``, the cell included: the open hand brought over the
scenario's object by planned motions, then the close-lift-rotate sequence
(``trial.sequences.close_lift_rotate``) judged from the hand's joints.

On the twin, ``apps/station_demo.py`` places the arm directly (``motion.setup``). On the
cell nothing may be placed: the arm moves from its measured position to a pre-pose ``rise``
above the hover pose (planned with collision checking, timed, checked at 1 kHz: ``trial.move``),
then straight down to the hover pose (``plan_line_motion``). The object must stand where the
scenario puts it (``object.X_WO``); the planning model holds the cell without the object, whose
pose on the cell is the operator's placement.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from trial.judge import GRIP_PHASE, HandJudge

__all__ = ["GripJudge", "HoverResult", "hover_over_object"]

_log = logging.getLogger(__name__)


@dataclass
class HoverResult:
    success: bool
    status: str
    """``ok``, or the step that failed and why (nothing moved after it)."""


def hover_over_object(runner, scenario, model, clearance: float = 0.012, rise: float = 0.15,
                      settle_time: float = 0.3, tolerance: float = 0.01) -> HoverResult:
    """Bring the open hand ``clearance`` [m] above the top of the scenario's upright object,
    palm down, by a planned move to ``rise`` [m] above that and a straight descent."""
    from pydrake.math import RigidTransform

    from motion import plan_line_motion, solve_hand_ik
    from motion.setup import hand_over_object_pose
    from station.scene_object import object_extents
    from station.streaming import CommandStream
    from trial.move import move_arm

    X_WO = scenario.object.X_WO.GetDeterministicValue()
    X_WH = hand_over_object_pose(X_WO, object_extents(scenario.object)[2], clearance)
    X_pre = RigidTransform(X_WH.rotation(), X_WH.translation() + np.array([0.0, 0.0, rise]))
    ik = solve_hand_ik(model, X_pre, model.q_ready, np.zeros(len(model.hand_index)))
    if not ik.success:
        return HoverResult(False, f"pre-pose: no IK solution ({ik.status}); nothing moved")
    move = move_arm(runner, scenario, ik.q, q_hand=np.zeros(7), settle_time=settle_time,
                    tolerance=tolerance)
    if not move.success:
        return HoverResult(False, f"pre-pose: {move.status}")
    line = plan_line_motion(model, runner.panda_q(), X_WH, np.zeros(7))
    if not line.success:
        return HoverResult(False, f"descent: not planned ({line.status}); the arm holds the "
                                  "pre-pose")
    follow = CommandStream(runner).follow(line.motions[0].trajectory, settle_time, tolerance)
    if not follow.success:
        return HoverResult(False, f"descent: {follow.status}")
    return HoverResult(True, "ok")


class GripJudge(HandJudge):
    """:class:`HandJudge` for the demo's phases (lift and the rotations), which has no evaluated
    grasp: the fingers' angles where they stopped at the grip are where they met the object.
    After each phase it also reads ``stop`` (``trial.stop``): a requested stop raises
    ``TrialAborted`` there, between phases, with the arm holding."""

    def __init__(self, runner, stop=None) -> None:
        from trial.sequences import SequenceConfig

        super().__init__(runner, phases=("lift", *SequenceConfig().rotation_names))
        self.stop = stop

    def observe(self, phase: str):
        if phase == GRIP_PHASE and self.contact is None:
            self.expect(np.asarray(self.runner.hand_state().grasp_q, dtype=float))
        verdict = super().observe(phase)
        if self.stop is not None:
            self.stop.check(f"after {phase}")
        return verdict
