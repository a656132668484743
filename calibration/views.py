"""Robot poses for eye-to-hand calibration: board poses spread over the camera's view (distance,
tilt about both image axes, in-plane rotation), turned into arm joint targets by the motion
planner's collision-checked IK (``motion``) for a *nominal* camera pose and board mount.
The calibration does not use the nominal values; they only need to be good enough that the board
is seen."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from cell.board import DEFAULT_BOARD, CharucoBoardSpec
from motion import PlanningModel, solve_hand_ik

__all__ = ["ViewPlanConfig", "plan_board_views"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ViewPlanConfig:
    distance: tuple[float, float] = (0.45, 0.62)
    """Range [m] of the board centre's distance from the camera."""
    off_axis: tuple[float, float] = (np.radians(8.0), np.radians(5.0))
    """Largest angle [rad] of the board centre from the optical axis, horizontally/vertically."""
    tilt: tuple[float, float, float] = (np.radians(25.0), np.radians(25.0), np.radians(30.0))
    """Largest rotation [rad] of the board about the camera's x, y (tilt) and z (in-plane)."""
    max_attempts_per_view: int = 20


def _sample_X_CB(rng, spec: CharucoBoardSpec, config: ViewPlanConfig) -> RigidTransform:
    ax, ay = rng.uniform(-1.0, 1.0, 2) * np.asarray(config.off_axis)
    ray = RollPitchYaw(ay, ax, 0.0).ToRotationMatrix().multiply(np.array([0.0, 0.0, 1.0]))
    centre = rng.uniform(*config.distance) * ray
    R_CB = RollPitchYaw(rng.uniform(-1.0, 1.0, 3) * np.asarray(config.tilt)).ToRotationMatrix()
    half = np.array([spec.size[0] / 2, spec.size[1] / 2, 0.0])
    return RigidTransform(R_CB, centre - R_CB.multiply(half))


def plan_board_views(model: PlanningModel, X_WC: RigidTransform, X_HB: RigidTransform, n: int,
                     rng: np.random.Generator, spec: CharucoBoardSpec = DEFAULT_BOARD,
                     config: ViewPlanConfig = ViewPlanConfig(), q_seed=None,
                     q_hand8=None) -> list[np.ndarray]:
    """Up to ``n`` collision-free arm joint targets [rad] showing the board's printed face to
    the camera.

    ``model``: the planning model of the cell with the board held (welded to the hand);
    X_WC: nominal camera pose; X_HB: nominal board pose on the hand frame ``bh_palm``;
    ``q_seed``: IK seed (default the ready pose); ``q_hand8``: the hand's 8 joint positions
    (default open). Views whose IK fails or collides are redrawn (``max_attempts_per_view``);
    fewer than ``n`` may return.
    """
    q_seed = model.q_ready if q_seed is None else np.asarray(q_seed, dtype=float)
    q_hand8 = np.zeros(len(model.hand_index)) if q_hand8 is None else np.asarray(q_hand8)
    targets = []
    for _ in range(n * config.max_attempts_per_view):
        if len(targets) == n:
            break
        X_WH = X_WC @ _sample_X_CB(rng, spec, config) @ X_HB.inverse()
        ik = solve_hand_ik(model, X_WH, q_seed, q_hand8)
        if ik.success:
            targets.append(ik.q)
    if len(targets) < n:
        _log.warning("planned %d of %d board views (IK failures)", len(targets), n)
    return targets
