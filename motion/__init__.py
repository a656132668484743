"""Motion planning of the Panda, for every arm motion of the stack (trial, calibration, demo):
the planning model and its collision checker (``model``), IK and Cartesian lines (``ik``),
RRT-Connect paths (``path_planner``), Toppra timing within Franka's limits and the 1 kHz limit
check (``timing``, ``limits``, trajectories in ``trajectory``), the stop of a streaming motion
along its path (``stopping``), the whole trial's arm motion and
single joint or line moves (``plan``), and the twin's set-up IK (``setup``); its errors are
rooted in :class:`MotionError` (``errors``).

Layer 2 (``docs/architecture.md``), beside the grasp planner (``planner``), which it does not
import: it builds on the cell's facts (``cell``), plans in a station's ``Scenario`` and sets the
twin up through the station's seam (``station.protocols``, ``station.scene_object``:
``motion.setup``). The trial, calibration, the demo and the twin's test renders
(``perception.twin``) plan with it; ``station.streaming`` plays what it times.

Importing this package imports pydrake and ompl.
"""

from motion.errors import MotionError, MotionInputError
from motion.ik import (
    CartesianResult,
    IkConfig,
    IkResult,
    solve_cartesian_line,
    solve_hand_ik,
)
from motion.limits import FrankaLimits, LimitCheck, check_command_stream
from motion.model import (
    DISTAL_COUPLING,
    ArmCollisionChecker,
    PlanningModel,
    PlanningModelConfig,
    hand_q8,
    preshape,
)
from motion.path_planner import PathPlannerConfig, PathResult, plan_joint_path
from motion.plan import (
    PHASES,
    GraspCandidate,
    MotionPlanConfig,
    PlannedPhase,
    PlanResult,
    plan_grasp_motion,
    plan_joint_motion,
    plan_line_motion,
)
from motion.stopping import StopRamp, StopRampConfig, stop_along_path
from motion.timing import TimingConfig, TimingResult, time_joint_path
from motion.trajectory import TimedTrajectory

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
    "MotionError",
    "MotionInputError",
    "MotionPlanConfig",
    "PathPlannerConfig",
    "PathResult",
    "PlanResult",
    "PlannedPhase",
    "PlanningModel",
    "PlanningModelConfig",
    "StopRamp",
    "StopRampConfig",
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
    "stop_along_path",
    "time_joint_path",
]
