"""Simulated-annealing grasp planner for the Barrett hand, after GraspIt!'s SimAnnPlanner.

C independent chains run GraspIt!'s annealing (``planner.annealing_space``) side by side: at
each step counter value k every chain proposes an Ingber neighbour at T(k), redraws it while it
puts the hand into the object (up to ``max_attempts`` more times, as SimAnn's legal-neighbour
loop), scores it with the guided potential quality energy on virtual contacts
(``planner.annealing_energy``, ``planner.virtual_contacts``) and applies Metropolis acceptance.
Every jump that beats the worst entry is offered, in the order it happened, to one shared list
of the ``keep`` best states that are pairwise >= ``min_distance`` apart
(``planner.annealing_archive``). The step counter runs from ``k0`` to ``steps`` (GraspIt!:
30 000 to 70 000). The loop itself is compiled (``planner.annealing_kernel``, tested against the
numpy reference of those modules) and runs ``progress_every`` steps per call. The kept
pre-grasps are then closed (close-hand) and evaluated (contacts, 6-D epsilon,
interpenetration) by ``evaluate_grasps``.

Deviations from GraspIt!, with reasons:
- C chains instead of one, sharing one best list: more chains explore more of the space
  (``chains=1`` is GraspIt!'s single chain).
- One step counter for all chains: a chain whose 11 neighbours are all illegal stays put
  (SimAnn's FAIL) but its counter advances with the others (GraspIt! does not advance it);
  FAILs are counted in ``AnnealingResult.failed``. Legality = no hand surface sample
  (``collision_spacing`` grid) inside the object (or below ``table_plane`` when given) by more
  than ``collision_margin``; GraspIt! also rejects self-collisions, which are not checked here.
- Start states are uniform in the search ranges (redrawn while in collision) instead of the hand's
  current pose in the GraspIt! scene.
- Distances come from the object's SDF grid (trilinear) instead of GraspIt!'s exact mesh
  queries, and the best list's state distance is the normalised one of ``state_distance``.
- Seeded generators replace rand(): numpy's for the start states, the kernel's for the loop
  (deterministic for a seed).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from planner import annealing_kernel as kernel
from planner.annealing_archive import BestList
from planner.annealing_energy import EnergyConfig, fibonacci_directions
from planner.annealing_space import SearchSpaceConfig, random_states, state_to_grasp
from planner.errors import GraspInputError
from planner.evaluate import EvaluationConfig, GraspEvaluation, ObjectInfo, evaluate_grasps
from planner.hand import PlannerHand
from planner.sdf_kernel import sdf_channels
from planner.virtual_contacts import VirtualContactConfig, barrett_virtual_contacts

_log = logging.getLogger(__name__)
STOPPED = "stopped"
"""Status of a search ended early by its ``should_stop``."""
STATUSES = ("ok", "no_force_closure_found", "no_legal_start", STOPPED)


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

    @property
    def iterations(self) -> int:
        """Annealing steps per chain: steps - k0."""
        return self.steps - self.k0

    def with_iterations(self, iterations: int) -> AnnealingConfig:
        """This config annealing ``iterations`` steps per chain from its ``k0`` (GraspIt!'s
        step counter then runs k0 .. k0 + iterations; the full schedule is 40 000 from 30 000).
        The one way the apps give annealing effort."""
        if int(iterations) != iterations or iterations < 1:
            raise GraspInputError(f"annealing iterations must be a whole number >= 1, got "
                                  f"{iterations} (the full schedule is "
                                  f"{AnnealingConfig().iterations})")
        return replace(self, steps=self.k0 + int(iterations))

    def with_friction(self, mu: float) -> AnnealingConfig:
        """This config with hand-object friction ``mu`` [-] in both the annealing energy and
        the evaluation of the kept grasps (one friction model)."""
        energy = replace(self.energy, quality=replace(self.energy.quality, mu=mu))
        evaluation = replace(self.evaluation, quality=replace(self.evaluation.quality, mu=mu))
        return replace(self, energy=energy, evaluation=evaluation)


FULL_ITERATIONS = AnnealingConfig().iterations
"""GraspIt!'s full schedule in iterations (counter 30 000 -> 70 000)."""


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
    hulls: int = 0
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


class _Kernel:
    """The arrays of ``planner.annealing_kernel`` for one hand, object and config: legality
    samples, virtual contacts, kinematics tables, the SDF grid with its gradient (float64)."""

    def __init__(self, hand: PlannerHand, obj: ObjectInfo, config: AnnealingConfig) -> None:
        self.hand, self.obj, self.config = hand, obj, config
        samples = [hand.link_samples(li, config.collision_spacing)
                   for li in range(len(hand.link_names))]
        contacts = barrett_virtual_contacts(hand, config.contacts)
        sdf = obj.sdf
        grid = sdf_channels(sdf)
        space, energy, quality = config.space, config.energy, config.energy.quality
        angles = 2 * np.pi * np.arange(quality.n_edges) / quality.n_edges
        plane = config.table_plane
        k = hand._tables
        self.space_args = (space.lo, space.hi, np.asarray(space.max_jump, dtype=float),
                           np.asarray(space.circular, dtype=np.bool_), int(space.max_redraws),
                           int(config.max_attempts))
        self.model_args = (
            np.asarray(obj.center_of_mass, dtype=float),
            np.array([space.origin_spread, space.origin_fingers]),
            np.asarray(hand.distal_coupling, dtype=float), hand.q_lower, hand.q_upper,
            k["coupling"], k["coupling_offset"], k["K"], k["K2"], k["X_PJ"], k["X_JC"],
            k["X_HB"], int(k["root"]), np.asarray(k["parent"], dtype=np.int64),
            np.asarray(k["child"], dtype=np.int64),
            np.concatenate([np.full(len(p), li, dtype=np.int64)
                            for li, p in enumerate(samples)]),
            np.ascontiguousarray(np.vstack(samples)), grid,
            np.asarray(sdf.origin, dtype=float), float(sdf.spacing),
            float(config.collision_margin),
            np.zeros(4) if plane is None else np.asarray(plane, dtype=float), plane is not None,
            np.asarray(contacts.link, dtype=np.int64), contacts.points_local.astype(float),
            contacts.normals_local.astype(float),
            np.array([energy.max_distance, energy.min_alignment, energy.count_factor,
                      energy.min_count, energy.normal_weight, energy.interior_tol]),
            quality.mu * np.cos(angles), quality.mu * np.sin(angles),
            fibonacci_directions(energy.test_directions))
        self.schedule = np.array([config.t0, config.c, config.d, config.nbr_adj,
                                  config.err_adj])

    def score(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N legality flags, N energies: +inf where illegal) of N states."""
        legal, energy, _ = kernel.score_states(np.ascontiguousarray(states, dtype=float),
                                               *self.model_args)
        return legal, energy

    def run(self, states: np.ndarray, energies: np.ndarray, k_begin: int, k_end: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int, int, int]]:
        """Steps k_begin .. k_end - 1 in place; (jump states, energies, steps, counts)."""
        n = (k_end - k_begin) * len(states)
        js, je, jk = np.empty((n, 8)), np.empty(n), np.empty(n, dtype=np.int64)
        counts = kernel.anneal_block(states, energies, k_begin, k_end, self.schedule,
                                     *self.space_args, *self.model_args, js, je, jk)
        m = counts[0]
        return js[:m], je[:m], jk[:m], counts


def plan_grasps_sa(hand: PlannerHand, obj: ObjectInfo,
                   config: AnnealingConfig = AnnealingConfig(),
                   progress: Callable[[int, float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None) -> AnnealingResult:
    """Anneal ``config.chains`` chains on ``obj`` and return the kept grasps (module doc).
    ``progress(step, best energy)`` and ``should_stop()`` are called after each block of
    ``config.progress_every`` steps; when ``should_stop`` returns True the search ends there
    with no grasps (status ``"stopped"``)."""
    start = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    runner = _Kernel(hand, obj, config)
    states, energies = _start_states(runner, config, rng)
    if states is None:
        _log.warning("no collision-free start state in %d draws", config.start_attempts)
        return _empty_result(config, "no_legal_start", time.perf_counter() - start)
    kernel.seed(int(rng.integers(2**31 - 1)))
    best = BestList(config.keep, config.min_distance, config.space)
    jumps = failed = hulls = overruns = 0
    block = max(1, config.progress_every)
    for k_begin in range(config.k0, config.steps, block):
        k_end = min(k_begin + block, config.steps)
        js, je, jk, counts = runner.run(states, energies, k_begin, k_end)
        _offer_in_order(best, js, je, jk)
        jumps, failed = jumps + counts[0], failed + counts[1]
        hulls, overruns = hulls + counts[2] + counts[3], overruns + counts[3]
        if progress is not None:
            progress(k_end, best.best)
        if should_stop is not None and k_end < config.steps and should_stop():
            _log.info("annealing stopped at step %d of %d", k_end, config.steps)
            return _empty_result(config, STOPPED, time.perf_counter() - start)
    timings = {"anneal": time.perf_counter() - start}
    if overruns:
        _log.debug("%d of %d force-space hulls went to qhull (degenerate for the kernel's hull)",
                   overruns, hulls + overruns)
    _log.info("annealed %d chains x %d steps in %.1f s: %d jumps, %d fails, %d hulls, best %.4g",
              config.chains, config.steps - config.k0, timings["anneal"], jumps, failed,
              hulls, best.best)
    return _finish(hand, obj, config, best, timings, start, (jumps, failed, hulls))


def _offer_in_order(best: BestList, states: np.ndarray, energies: np.ndarray,
                    steps: np.ndarray) -> None:
    """Offer a block's jumps in the order they happened, as a per-step loop would. The worst
    entry only falls as states are inserted, so the jumps not beating it at the start of the
    block can never qualify and are skipped unseen."""
    for i in np.flatnonzero(energies < best.worst):
        best.offer(states[i], float(energies[i]), int(steps[i]))


def _start_states(runner: _Kernel, config: AnnealingConfig, rng: np.random.Generator
                  ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Uniform random collision-free start states and their energies (None if not found)."""
    states = random_states(config.chains, config.space, rng)
    energies = np.full(config.chains, np.inf)
    todo = np.arange(config.chains)
    for _ in range(config.start_attempts):
        ok, e = runner.score(states[todo])
        energies[todo[ok]] = e[ok]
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
