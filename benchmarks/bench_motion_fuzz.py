"""Benchmark (not a test): fuzz the motion stack, every 1 kHz command of every random plan
checked against every Franka limit and against collisions.

    .venv/bin/python benchmarks/bench_motion_fuzz.py [--worlds 50] [--plans 20] [--seed 0]
        [--boxes 0,4] [--path-timeout 1.0]

``--worlds`` random cells, each the default scenario's robot, table, board and camera with
``--boxes`` (a range) random obstacle boxes (5-25 cm sides, anywhere from the table up to
80 cm over it, within 0.9 m of the base) and one random object (a box or cylinder, 4-14 cm)
standing on the table; in each, ``--plans`` moves between random collision-free joint
configurations within the planning limits, planned by ``motion.plan_joint_motion``
(RRT-Connect, Toppra timing, the 1 kHz limit check: what every arm motion of the stack goes
through) with one OMPL attempt of ``--path-timeout`` s (failures to find a path are counted,
not retried). Every planned trajectory is sampled at 1 kHz, as it would be streamed, and each
sample checked independently of the planner:

- positions, velocities, accelerations and jerks (backward differences, as libfranka derives
  them) against Franka's limits (``motion.check_command_stream``);
- joint torques of the planning plant's rigid-body model (arm and hand, no payload) against
  Franka's torque limits, from the sampled positions and their central differences;
- collisions: every sample with the collision checker at zero padding (a true contact), and
  the planner's own padded clearance (an intrusion into the padding is reported, not a
  violation).

Prints the plans tried, found and their statuses, the violations of each kind (the goal: 0),
the worst limit ratios and the median planning time. Exit 1 if any sample violates a limit or
collides.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

from cell.panda import PANDA_JOINTS, PANDA_TAU_MAX
from motion import (
    MotionPlanConfig,
    PlanningModel,
    PlanningModelConfig,
    check_command_stream,
    plan_joint_motion,
)
from trial.cli import require_results, run_app, summary

_BOX_SDF = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="{name}">
    <link name="box">
      <collision name="collision"><geometry><box><size>{x} {y} {z}</size></box></geometry>
      </collision>
    </link>
  </model>
</sdf>
"""


def _random_world(rng: np.random.Generator, boxes: tuple[int, int], folder: Path,
                  config: PlanningModelConfig, index: int):
    """A planning model of the default cell with random obstacle boxes and a random object;
    returns the model and a description."""
    import trimesh
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective

    from station.scenario import ObjectConfig, Scenario

    scenario = Scenario()
    table_z = ObjectConfig().table_z  # the table top [m]
    directives = list(scenario.directives)
    n_boxes = int(rng.integers(boxes[0], boxes[1] + 1))
    for k in range(n_boxes):
        size = rng.uniform(0.05, 0.25, 3)
        name = f"fuzz_obstacle_{index}_{k}"
        path = folder / f"{name}.sdf"
        path.write_text(_BOX_SDF.format(name=name, x=size[0], y=size[1], z=size[2]))
        radius, angle = rng.uniform(0.3, 0.9), rng.uniform(-np.pi / 2, np.pi / 2)
        centre = [radius * np.cos(angle), radius * np.sin(angle),
                  table_z + size[2] / 2 + rng.uniform(0.0, 0.8)]
        pose = RigidTransform(RollPitchYaw(0.0, 0.0, rng.uniform(-np.pi, np.pi)), centre)
        directives += [ModelDirective(add_model=AddModel(name=name, file=f"file://{path}")),
                       ModelDirective(add_weld=AddWeld(parent="world", child=f"{name}::box",
                                                       X_PC=_transform(pose)))]
    if rng.random() < 0.5:
        extent = rng.uniform(0.04, 0.14, 3)
        mesh, kind = trimesh.creation.box(extent), "box"
        height = extent[2]
    else:
        radius, height = rng.uniform(0.02, 0.07), rng.uniform(0.04, 0.14)
        mesh, kind = trimesh.creation.cylinder(radius, height), "cylinder"
    X_WO = RigidTransform(RollPitchYaw(0.0, 0.0, rng.uniform(-np.pi, np.pi)),
                          [rng.uniform(0.35, 0.75), rng.uniform(-0.35, 0.35),
                           table_z + height / 2])
    board = scenario.board.X_WB.GetDeterministicValue() if scenario.board.add else None
    model = PlanningModel(directives, board, mesh, X_WO, config)
    return model, f"{n_boxes} boxes, a {kind} object"


def _transform(pose):
    from pydrake.common.schema import Rotation, Transform
    from pydrake.math import RollPitchYaw

    rpy = np.degrees(RollPitchYaw(pose.rotation()).vector())
    return Transform(translation=pose.translation().tolist(),
                     rotation=Rotation(value=Rotation.Rpy(deg=rpy.tolist())))


def _free_configuration(model: PlanningModel, checker, rng: np.random.Generator,
                        tries: int = 200) -> np.ndarray | None:
    for _ in range(tries):
        q = rng.uniform(model.q_min, model.q_max)
        if checker.config_free(q):
            return q
    return None


class _TorqueModel:
    """Rigid-body joint torques of the arm (M(q) qdd + C(q, qd) qd - g(q)) on the planning
    plant, the hand held still at its posture."""

    def __init__(self, model: PlanningModel, q_hand8: np.ndarray):
        self.model, self.plant = model, model.plant
        self.context = self.plant.CreateDefaultContext()
        self.q_hand8 = q_hand8
        panda = model.panda
        self.v_index = np.array([self.plant.GetJointByName(n, panda).velocity_start()
                                 for n in PANDA_JOINTS])

    def torques(self, Q: np.ndarray, dt: float) -> np.ndarray:
        V = np.gradient(Q, dt, axis=0)
        A = np.gradient(V, dt, axis=0)
        out = np.empty_like(Q)
        nv = self.plant.num_velocities()
        for i, (q, v, a) in enumerate(zip(Q, V, A, strict=True)):
            self.plant.SetPositions(self.context, self.model.full_q(q, self.q_hand8))
            full_v, full_a = np.zeros(nv), np.zeros(nv)
            full_v[self.v_index], full_a[self.v_index] = v, a
            self.plant.SetVelocities(self.context, full_v)
            M = self.plant.CalcMassMatrix(self.context)
            tau = (M @ full_a + self.plant.CalcBiasTerm(self.context)
                   - self.plant.CalcGravityGeneralizedForces(self.context))
            out[i] = tau[self.v_index]
        return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--worlds", type=int, default=50)
    parser.add_argument("--plans", type=int, default=20, help="plans per world")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--boxes", default="0,4", help="fewest,most obstacle boxes per world")
    parser.add_argument("--path-timeout", type=float, default=1.0,
                        help="[s] of the one OMPL attempt per plan")
    args = parser.parse_args(argv)
    try:
        boxes = tuple(int(b) for b in args.boxes.split(","))
        if len(boxes) != 2 or not 0 <= boxes[0] <= boxes[1]:
            raise ValueError
    except ValueError:
        parser.error(f"--boxes needs two counts FEWEST,MOST, got {args.boxes!r}")
    if args.worlds < 1 or args.plans < 1 or args.path_timeout <= 0:
        parser.error("--worlds and --plans must be >= 1 and --path-timeout > 0")
    from motion import ArmCollisionChecker
    from motion.limits import FrankaLimits

    rng = np.random.default_rng(args.seed)
    base = MotionPlanConfig()
    config = replace(base, path=replace(base.path, timeout=args.path_timeout, attempts=1))
    limits = FrankaLimits.panda()
    model_config = PlanningModelConfig()
    statuses, walls, ratios = Counter(), [], np.zeros(4)
    violations = Counter()
    samples = plans = 0
    worst_tau, intrusions = 0.0, 0
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="motion_fuzz_") as folder:
        for w in range(args.worlds):
            model, what = _random_world(rng, boxes, Path(folder), model_config, w)
            q_hand = np.zeros(7)
            padded = ArmCollisionChecker(model, np.zeros(8))
            exact = _ExactChecker(model)
            torque = _TorqueModel(model, np.zeros(8))
            found = 0
            for _ in range(args.plans):
                qa, qb = (_free_configuration(model, padded, rng) for _ in range(2))
                if qa is None or qb is None:
                    statuses["no free configuration"] += 1
                    continue
                plans += 1
                t0 = time.perf_counter()
                result = plan_joint_motion(model, qa, qb, q_hand, config)
                walls.append(time.perf_counter() - t0)
                statuses[result.status if result.success else result.status.split(" (")[0]] += 1
                if not result.success:
                    continue
                found += 1
                for motion in result.motions:
                    t, Q = motion.trajectory.sample()
                    samples += len(t)
                    check = check_command_stream(t, Q, limits)
                    ratios = np.maximum(ratios, list(check.ratios.values()))
                    if not check.success:
                        violations["franka limits"] += 1
                        print(f"  world {w}: LIMIT {check.status}")
                    tau = np.abs(torque.torques(Q, 1e-3)) / np.array(PANDA_TAU_MAX)
                    worst_tau = max(worst_tau, float(tau.max()))
                    if tau.max() > 1.0:
                        violations["torque"] += 1
                        print(f"  world {w}: TORQUE {tau.max():.3f} of the limit")
                    colliding = ~exact.configs_free(Q)
                    if colliding.any():
                        violations["collision"] += 1
                        print(f"  world {w}: COLLISION at {int(colliding.sum())} samples")
                    intrusions += int((~padded.configs_free(Q)).any())
            print(f"world {w + 1}/{args.worlds} ({what}): {found}/{args.plans} plans found; "
                  f"{time.perf_counter() - start:.0f} s", flush=True)
    require_results("bench_motion_fuzz", walls)
    print(f"\nplans tried {plans} (pairs of free configurations), statuses: "
          + ", ".join(f"{k} {n}" for k, n in statuses.most_common()))
    print(f"1 kHz samples checked: {samples}; violations (plans): franka limits "
          f"{violations['franka limits']}, torque {violations['torque']}, collision "
          f"{violations['collision']}; plans whose samples enter the planner's padding "
          f"{intrusions}")
    print(f"worst ratios to Franka's limits: q/v/a/j {np.round(ratios, 3).tolist()}, torque "
          f"{worst_tau:.3f}")
    print(f"planning wall time: median {statistics.median(walls):.3f} s, p90 "
          f"{np.percentile(walls, 90):.3f} s")
    return 1 if sum(violations.values()) else 0


class _ExactChecker:
    """The planning model's collision checker at zero padding everywhere (a true contact),
    hand open, hand-object pairs checked."""

    def __init__(self, model: PlanningModel):
        from pydrake.planning import SceneGraphCollisionChecker

        robots = [model.plant.GetModelInstanceByName(n) for n in _robot_instances(model)]
        self.model = model
        self.checker = SceneGraphCollisionChecker(
            model=model.diagram, robot_model_instances=robots,
            edge_step_size=model.config.edge_step, env_collision_padding=0.0,
            self_collision_padding=0.0)

    def configs_free(self, Q: np.ndarray) -> np.ndarray:
        full = [self.model.full_q(q, np.zeros(8)) for q in Q]
        return np.array(self.checker.CheckConfigsCollisionFree(full), dtype=bool)


def _robot_instances(model: PlanningModel) -> list[str]:
    """Names of the model instances the planner moves (arm, hand, adapter, carried bodies)."""
    from pydrake.multibody.tree import BodyIndex

    plant = model.plant
    bodies = (plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies()))
    return sorted({plant.GetModelInstanceName(b.model_instance()) for b in bodies
                   if b.name() in model.robot_body_names})


if __name__ == "__main__":
    sys.exit(run_app(main))
