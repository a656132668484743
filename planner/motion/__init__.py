"""Motion planning of the Panda, for every arm motion of the stack (trial, calibration, demo):
the planning model and its collision checker (``model``), IK and Cartesian lines (``ik``),
RRT-Connect paths (``path_planner``), Toppra timing within Franka's limits and the 1 kHz limit
check (``timing``, ``limits``, trajectories in ``trajectory``), the whole trial's arm motion and
single joint or line moves (``plan``), and the twin's set-up IK (``setup``).

Importing this package imports pydrake and ompl.
"""

from planner.motion.ik import (
    CartesianResult,
    IkConfig,
    IkResult,
    solve_cartesian_line,
    solve_hand_ik,
)
from planner.motion.limits import FrankaLimits, LimitCheck, check_command_stream
from planner.motion.model import (
    DISTAL_COUPLING,
    ArmCollisionChecker,
    PlanningModel,
    PlanningModelConfig,
    hand_q8,
    preshape,
)
from planner.motion.path_planner import PathPlannerConfig, PathResult, plan_joint_path
from planner.motion.plan import (
    PHASES,
    GraspCandidate,
    MotionPlanConfig,
    PlannedPhase,
    PlanResult,
    plan_grasp_motion,
    plan_joint_motion,
    plan_line_motion,
)
from planner.motion.timing import TimingConfig, TimingResult, time_joint_path
from planner.motion.trajectory import TimedTrajectory

__all__ = [
    "DISTAL_COUPLING",
    "PHASES",
    "ArmCollisionChecker",
    "CartesianResult",
    "FrankaLimits",
    "GraspCandidate",
    "IkConfig",
    "IkResult",
    "LimitCheck",
    "MotionPlanConfig",
    "PathPlannerConfig",
    "PathResult",
    "PlanResult",
    "PlannedPhase",
    "PlanningModel",
    "PlanningModelConfig",
    "TimedTrajectory",
    "TimingConfig",
    "TimingResult",
    "check_command_stream",
    "hand_q8",
    "plan_grasp_motion",
    "plan_joint_motion",
    "plan_line_motion",
    "plan_joint_path",
    "preshape",
    "solve_cartesian_line",
    "solve_hand_ik",
    "time_joint_path",
]
