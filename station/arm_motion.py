"""Arm helpers acting only through ``panda.position`` / ``panda.position_measured``: move to a
joint target along a smooth (minimum-jerk) path, lift the hand along +z (Cartesian), rotate
joint 7. Each returns an :class:`ArmResult`. IK uses the station plant's kinematics (the planner
will provide its own IK later)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve
from scipy.interpolate import CubicSpline

from station.model_authoring.panda import PANDA_DDQ_MAX, PANDA_DQ_MAX, PANDA_Q_MAX, PANDA_Q_MIN
from station.ports import PANDA_JOINTS

__all__ = ["ArmMotionConfig", "ArmResult", "JointPath", "arm_lift", "arm_move_to",
           "arm_rotate_joint7", "hand_pose", "solve_hand_ik"]

HAND_FRAME = "bh_palm"


@dataclass(frozen=True)
class ArmMotionConfig:
    speed_fraction: float = 0.3
    """Fraction of Franka's joint velocity and acceleration limits used by a path."""
    min_duration: float = 0.3
    """[s]."""
    settle_time: float = 0.3
    """[s] held at the end of a path."""
    tolerance: float = 0.02
    """[rad] largest joint error at the end that counts as arrived."""
    lift_step: float = 0.025
    """[m] between Cartesian IK waypoints."""
    ik_position_tolerance: float = 1e-3
    """[m]."""
    ik_orientation_tolerance: float = 1e-2
    """[rad]."""


@dataclass(frozen=True)
class ArmResult:
    success: bool
    status: str
    """``arrived``, ``tracking_error``, ``ik_failed``, ``joint_limit``."""
    q_final: np.ndarray
    duration: float
    wall_time: float


class JointPath:
    """Cubic spline through joint waypoints in the path parameter s, timed by the
    minimum-jerk profile s(t) = 10 u^3 - 15 u^4 + 6 u^5, u = (t - t0) / T."""

    def __init__(self, waypoints, t0: float, config: ArmMotionConfig = ArmMotionConfig()):
        self.waypoints = np.atleast_2d(np.asarray(waypoints, dtype=float))
        n = len(self.waypoints)
        self._s = np.linspace(0.0, 1.0, n)
        self._spline = None if n < 3 else CubicSpline(self._s, self.waypoints, axis=0)
        length = np.abs(np.diff(self.waypoints, axis=0)).sum(axis=0)
        f = config.speed_fraction
        t_v = 1.875 * length / (f * np.asarray(PANDA_DQ_MAX))
        t_a = np.sqrt(5.7735 * length / (f * np.asarray(PANDA_DDQ_MAX)))
        self.t0 = t0
        self.duration = float(max(config.min_duration, t_v.max(), t_a.max()))

    def __call__(self, t: float) -> np.ndarray:
        u = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        s = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        if self._spline is not None:
            return self._spline(s)
        if len(self.waypoints) == 1:
            return self.waypoints[0]
        return (1.0 - s) * self.waypoints[0] + s * self.waypoints[1]


def _follow(sim, waypoints, config: ArmMotionConfig) -> ArmResult:
    start, wall = sim.time, time.perf_counter()
    path = JointPath(waypoints, sim.time, config)
    sim.command_arm(path)
    sim.advance(path.duration + config.settle_time)
    q = sim.panda_q()
    error = float(np.abs(q - path.waypoints[-1]).max())
    ok = error <= config.tolerance
    return ArmResult(ok, "arrived" if ok else f"tracking_error ({error:.3f} rad)", q,
                     sim.time - start, time.perf_counter() - wall)


def _in_limits(q) -> bool:
    return bool(np.all(q >= np.asarray(PANDA_Q_MIN)) and np.all(q <= np.asarray(PANDA_Q_MAX)))


def arm_move_to(sim, q_goal, config: ArmMotionConfig = ArmMotionConfig()) -> ArmResult:
    """Move from the measured position to ``q_goal`` [rad] along a straight joint-space path."""
    q_goal = np.asarray(q_goal, dtype=float)
    if not _in_limits(q_goal):
        return ArmResult(False, "joint_limit", sim.panda_q(), 0.0, 0.0)
    return _follow(sim, [sim.panda_q(), q_goal], config)


def arm_rotate_joint7(sim, angle: float, config: ArmMotionConfig = ArmMotionConfig()):
    """Rotate joint 7 by ``angle`` [rad] (e.g. +-pi/2), other joints held."""
    q = sim.panda_q()
    goal = q.copy()
    goal[6] += angle
    return arm_move_to(sim, goal, config)


def hand_pose(plant, q_panda) -> RigidTransform:
    """X_WH of the hand frame ``bh_palm`` at arm positions ``q_panda`` (other joints default)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plant.GetModelInstanceByName("panda"), np.asarray(q_panda))
    return plant.GetFrameByName(HAND_FRAME).CalcPoseInWorld(context)


def solve_hand_ik(plant, X_WH: RigidTransform, q_seed,
                  config: ArmMotionConfig = ArmMotionConfig()) -> np.ndarray | None:
    """Arm positions [rad] putting ``bh_palm`` at ``X_WH`` (None if IK fails); every other
    position is held at the plant's default."""
    ik = InverseKinematics(plant, with_joint_limits=True)
    q = ik.q()
    q_default = plant.GetPositions(plant.CreateDefaultContext())
    panda = plant.GetModelInstanceByName("panda")
    arm_index = [plant.GetJointByName(n, panda).position_start() for n in PANDA_JOINTS]
    others = [i for i in range(plant.num_positions()) if i not in arm_index]
    prog = ik.get_mutable_prog()
    if others:
        prog.AddBoundingBoxConstraint(q_default[others], q_default[others], q[others])
    frame = plant.GetFrameByName(HAND_FRAME)
    tol = config.ik_position_tolerance
    p = X_WH.translation()
    ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(), p - tol, p + tol)
    ik.AddOrientationConstraint(plant.world_frame(), X_WH.rotation(), frame, RotationMatrix(),
                                config.ik_orientation_tolerance)
    seed = q_default.copy()
    seed[arm_index] = np.asarray(q_seed, dtype=float)
    prog.AddQuadraticErrorCost(np.eye(7), seed[arm_index], q[arm_index])
    prog.SetInitialGuess(q, seed)
    result = Solve(prog)
    if not result.is_success():
        return None
    return result.GetSolution(q)[arm_index]


def arm_lift(sim, height: float = 0.15, config: ArmMotionConfig = ArmMotionConfig()):
    """Move the hand by ``height`` [m] along world +z, keeping its orientation (Cartesian IK
    waypoints every ``lift_step``)."""
    plant = sim.plant
    q = sim.panda_q()
    X_WH = hand_pose(plant, q)
    steps = max(1, int(np.ceil(abs(height) / config.lift_step)))
    waypoints = [q]
    for k in range(1, steps + 1):
        target = RigidTransform(X_WH.rotation(),
                                X_WH.translation() + [0.0, 0.0, height * k / steps])
        solution = solve_hand_ik(plant, target, waypoints[-1], config)
        if solution is None:
            return ArmResult(False, "ik_failed", q, 0.0, 0.0)
        waypoints.append(solution)
    return _follow(sim, waypoints, config)
