"""Simulated-annealing grasp planner for the Barrett hand, after GraspIt!'s SimAnnPlanner.

C independent chains run GraspIt!'s annealing (``planner.annealing_space``) in lockstep,
vectorised: each iteration proposes one Ingber neighbour per chain at T(k), redraws the
neighbours that put the hand into the object (up to ``max_attempts`` more times, as SimAnn's
legal-neighbour loop), scores them with the guided potential quality energy on virtual contacts
(``planner.annealing_energy``, ``planner.virtual_contacts``) and applies Metropolis acceptance.
Every jump that beats the worst entry is offered to one shared list of the ``keep`` best states
that are pairwise >= ``min_distance`` apart (``planner.annealing_archive``). The step counter runs
from ``k0`` to ``steps`` (GraspIt!: 30 000 to 70 000). The kept pre-grasps are then closed
(close-hand) and evaluated (contacts, 6-D epsilon, interpenetration) by ``evaluate_grasps``.

Deviations from GraspIt!, with reasons:
- C chains instead of one, sharing one best list: vectorisation makes C chains cost about as much
  as one per iteration in Python, and more chains explore more of the space.
- Lockstep steps: a chain whose 11 neighbours are all illegal stays put (SimAnn's FAIL) but its
  step counter advances with the others (GraspIt! does not advance it); FAILs are counted in
  ``AnnealingResult.failed``. Legality = no hand surface sample (``collision_spacing`` grid)
  inside the object (or below ``table_plane`` when given) by more than ``collision_margin``;
  GraspIt! also rejects self-collisions, which are not checked here.
- Start states are uniform in the search ranges (redrawn while in collision) instead of the hand's
  current pose in the GraspIt! scene.
- Distances come from the object's SDF grid (trilinear) instead of GraspIt!'s exact mesh
  queries, and the best list's state distance is the normalised one of ``state_distance``.
- One seeded numpy Generator replaces rand() (deterministic for a seed).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from planner.annealing_archive import BestList
from planner.annealing_energy import EnergyBatch, EnergyConfig, GuidedPotentialEnergy
from planner.annealing_space import (
    SearchSpaceConfig,
    acceptance_probability,
    neighbours,
    random_states,
    state_to_grasp,
    temperature,
)
from planner.errors import GraspInputError
from planner.evaluate import EvaluationConfig, GraspEvaluation, ObjectInfo, evaluate_grasps
from planner.hand import PlannerHand
from planner.virtual_contacts import VirtualContactConfig, barrett_virtual_contacts

_log = logging.getLogger(__name__)
STATUSES = ("ok", "no_force_closure_found", "no_legal_start")


@dataclass(frozen=True)
class AnnealingConfig:
    """steps: last step counter value (exclusive) [-]; k0: first step counter value [-] (so
    steps - k0 iterations); chains: parallel chains [-]; keep: best-list size [-];
    min_distance: least normalised state distance [-] between kept states; t0, c, d: schedule
    T(k) = t0 exp(-c k^(1/d)) [-], used for neighbours and acceptance (GraspIt!'s YC = HC,
    YDIMS = HDIMS); nbr_adj, err_adj [-]: neighbour temperature and energy scales;
    max_attempts: extra neighbour draws when one is illegal; start_attempts: redraws of a start
    state in collision; collision_spacing [m]: hand sample spacing of the legality test;
    collision_margin [m]: tolerated penetration of those samples; progress_every [steps];
    evaluate: close the hands and evaluate the kept grasps; seed: of the numpy Generator."""

    steps: int = 70_000
    k0: int = 30_000
    chains: int = 8
    keep: int = 20
    min_distance: float = 0.2
    t0: float = 1.0e6
    c: float = 7.0
    d: float = 8.0
    nbr_adj: float = 1.0
    err_adj: float = 1.0e-6
    max_attempts: int = 10
    start_attempts: int = 200
    collision_spacing: float = 0.01
    collision_margin: float = 0.0
    table_plane: tuple[float, float, float, float] | None = None
    """Obstacle half-space (the table) in the object frame: ``(nx, ny, nz, offset)`` with
    ``n . p + offset >= 0`` the free side (n unit, pointing up); hand samples below it are
    illegal, as GraspIt! treats the table as an obstacle body. None: the object alone."""
    progress_every: int = 1000
    evaluate: bool = True
    seed: int = 0
    space: SearchSpaceConfig = SearchSpaceConfig()
    energy: EnergyConfig = EnergyConfig()
    contacts: VirtualContactConfig = VirtualContactConfig()
    evaluation: EvaluationConfig = EvaluationConfig(close_hand=True)

    def __post_init__(self) -> None:
        if not 0 < self.k0 < self.steps:
            raise GraspInputError(f"Need 0 < k0 < steps, got k0={self.k0}, steps={self.steps}.")
        if self.chains < 1 or self.keep < 1:
            raise GraspInputError(f"chains and keep must be >= 1, got {self.chains}, "
                                  f"{self.keep}.")

    def with_friction(self, mu: float) -> AnnealingConfig:
        """This config with hand-object friction ``mu`` [-] in both the annealing energy and
        the evaluation of the kept grasps (one friction model)."""
        energy = replace(self.energy, quality=replace(self.energy.quality, mu=mu))
        evaluation = replace(self.evaluation, quality=replace(self.evaluation.quality, mu=mu))
        return replace(self, energy=energy, evaluation=evaluation)


@dataclass(frozen=True)
class AnnealingResult:
    """The kept grasps (K <= keep), best energy first: states (K x 8, see annealing_space),
    energies, step of each, X_OH (K x 4 x 4, O), q_pregrasp (K x 7, the annealed posture), q
    (K x 7 after close-hand; = q_pregrasp when not evaluated), the evaluation (None when
    ``evaluate`` is off), iterations run, seed, status (STATUSES), jumps / FAILs / hulls counted
    over all chains, timings [s]."""

    states: np.ndarray
    energies: np.ndarray
    found_at_step: np.ndarray
    X_OH: np.ndarray
    q_pregrasp: np.ndarray
    q: np.ndarray
    evaluation: GraspEvaluation | None
    iterations: int
    seed: int
    status: str
    jumps: int = 0
    failed: int = 0
    qhull_calls: int = 0
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == "ok"

    @property
    def force_closure(self) -> np.ndarray:
        """K flags after close-hand (annealed force-space closure when not evaluated)."""
        if self.evaluation is not None:
            return self.evaluation.force_closure
        return self.energies < 0


class _Scorer:
    """Legality and energy of N states: coarse hand samples and virtual contacts, posed."""

    def __init__(self, hand: PlannerHand, obj: ObjectInfo, config: AnnealingConfig) -> None:
        self.hand, self.obj, self.config = hand, obj, config
        self.samples = [hand.link_samples(li, config.collision_spacing)
                        for li in range(len(hand.link_names))]
        self.contacts = barrett_virtual_contacts(hand, config.contacts)
        self.energy = GuidedPotentialEnergy(obj.sdf, config.energy)
        self.qhull_calls = 0

    def link_poses(self, states: np.ndarray) -> np.ndarray:
        X, q = state_to_grasp(states, self.obj.center_of_mass, self.hand, self.config.space)
        return self.hand.link_poses(X, q)

    def legal(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N flags: no legality sample deeper than the margin in the object, link poses)."""
        link_poses = self.link_poses(states)
        R, t = link_poses[:, :, :3, :3], link_poses[:, :, :3, 3]
        points = [pts @ R[:, li].transpose(0, 2, 1) + t[:, li, None]
                  for li, pts in enumerate(self.samples)]
        points = np.concatenate(points, axis=1).reshape(-1, 3)
        d = self.obj.sdf.distance(points).reshape(len(states), -1)
        if self.config.table_plane is not None:
            plane = np.asarray(self.config.table_plane, dtype=float)
            d = np.minimum(d, (points @ plane[:3] + plane[3]).reshape(len(states), -1))
        return d.min(axis=1) >= -self.config.collision_margin, link_poses

    def energies(self, link_poses: np.ndarray) -> EnergyBatch:
        batch = self.energy(*self.contacts.pose(link_poses))
        self.qhull_calls += batch.qhull_calls
        return batch


def plan_grasps_sa(hand: PlannerHand, obj: ObjectInfo,
                   config: AnnealingConfig = AnnealingConfig(),
                   progress: Callable[[int, float], None] | None = None) -> AnnealingResult:
    """Anneal ``config.chains`` chains on ``obj`` and return the kept grasps (module doc)."""
    start = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    scorer = _Scorer(hand, obj, config)
    states, energies = _start_states(scorer, config, rng)
    if states is None:
        _log.warning("no collision-free start state in %d draws", config.start_attempts)
        return _empty_result(config, "no_legal_start", time.perf_counter() - start)
    best = BestList(config.keep, config.min_distance, config.space)
    jumps = failed = 0
    for k in range(config.k0, config.steps):
        T = float(temperature(k, config.t0, config.c, config.d))
        cand, e_new, legal = _propose(scorer, states, T, config, rng)
        P = acceptance_probability(energies, e_new, T, config.err_adj)
        jump = legal & (P > rng.random(len(states)))
        states[jump], energies[jump] = cand[jump], e_new[jump]
        best.offer_many(states[jump], energies[jump], k)
        jumps += int(jump.sum())
        failed += int((~legal).sum())
        done = k + 1 - config.k0
        if progress is not None and (done % config.progress_every == 0 or k + 1 == config.steps):
            progress(k + 1, best.best)
    timings = {"anneal": time.perf_counter() - start}
    _log.info("annealed %d chains x %d steps in %.1f s: %d jumps, %d fails, %d hulls, best %.4g",
              config.chains, config.steps - config.k0, timings["anneal"], jumps, failed,
              scorer.qhull_calls, best.best)
    return _finish(hand, obj, config, best, timings, start,
                   (jumps, failed, scorer.qhull_calls))


def _propose(scorer: _Scorer, states: np.ndarray, T: float, config: AnnealingConfig,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One legal neighbour per chain where found in 1 + max_attempts draws: (candidates,
    their energies (+inf where illegal), legal flags). SimAnn draws the attempts one after the
    other; here the chains still without a legal neighbour get their next draws in batches of
    1, 1, 2, 4, ... per chain and take the first legal one in draw order (the same distribution
    in a few vectorised rounds)."""
    n = len(states)
    cand = np.empty_like(states)
    poses = np.empty((n, len(scorer.hand.link_names), 4, 4))
    legal = np.zeros(n, dtype=bool)
    todo = np.arange(n)
    for m in _attempt_batches(1 + config.max_attempts):
        if len(todo) == 0:
            break
        tries = neighbours(np.repeat(states[todo], m, axis=0), T, config.space, rng,
                           config.nbr_adj)
        ok, tried_poses = scorer.legal(tries)
        ok = ok.reshape(len(todo), m)
        found = ok.any(axis=1)
        pick = (np.arange(len(todo)) * m + np.argmax(ok, axis=1))[found]
        cand[todo[found]], poses[todo[found]] = tries[pick], tried_poses[pick]
        legal[todo[found]] = True
        todo = todo[~found]
    e_new = np.full(n, np.inf)
    if np.any(legal):
        e_new[legal] = scorer.energies(poses[legal]).energy
    return cand, e_new, legal


def _attempt_batches(total: int) -> list[int]:
    """Draws per chain in each round: 1, 1, 2, 4, ... summing to ``total``."""
    sizes, size = [], 1
    while sum(sizes) < total:
        sizes.append(min(size, total - sum(sizes)))
        size = size if len(sizes) == 1 else 2 * size
    return sizes


def _start_states(scorer: _Scorer, config: AnnealingConfig, rng: np.random.Generator
                  ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Uniform random collision-free start states and their energies (None if not found)."""
    states = random_states(config.chains, config.space, rng)
    energies = np.full(config.chains, np.inf)
    todo = np.arange(config.chains)
    for _ in range(config.start_attempts):
        ok, poses = scorer.legal(states[todo])
        if np.any(ok):
            energies[todo[ok]] = scorer.energies(poses[ok]).energy
        todo = todo[~ok]
        if len(todo) == 0:
            return states, energies
        states[todo] = random_states(len(todo), config.space, rng)
    return None, None


def _finish(hand: PlannerHand, obj: ObjectInfo, config: AnnealingConfig, best: BestList,
            timings: dict[str, float], start: float, counts: tuple[int, int, int]
            ) -> AnnealingResult:
    """Pose the kept states, close and evaluate them, and build the result."""
    X, q_pre = state_to_grasp(best.states, obj.center_of_mass, hand, config.space)
    evaluation, q = None, q_pre
    t = time.perf_counter()
    if config.evaluate and len(best):
        evaluation = evaluate_grasps(hand, obj, X, q_pre, config.evaluation)
        q = evaluation.q
    timings["evaluate"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - start
    fc = (evaluation.force_closure if evaluation is not None else best.energies < 0)
    status = "ok" if np.any(fc) else "no_force_closure_found"
    return AnnealingResult(best.states.copy(), best.energies.copy(), best.steps.copy(), X,
                           q_pre, q, evaluation, config.steps - config.k0, config.seed, status,
                           *counts, timings=timings)


def _empty_result(config: AnnealingConfig, status: str, elapsed: float) -> AnnealingResult:
    return AnnealingResult(np.zeros((0, 8)), np.zeros(0), np.zeros(0, dtype=np.int64),
                           np.zeros((0, 4, 4)), np.zeros((0, 7)), np.zeros((0, 7)), None, 0,
                           config.seed, status, timings={"total": elapsed})
