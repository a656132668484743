"""GraspIt!'s simulated-annealing ingredients: search space, schedule, neighbours, acceptance.

State (8 variables, GraspIt!'s SPACE_AXIS_ANGLE position + 2 Barrett eigengrasps), per chain:
``[x, y, z, theta, phi, alpha, a0, a1]``: x, y, z [m] the hand frame H's origin (palm centre)
relative to the object's centre of mass, in O; the rotation R_OH is ``alpha`` [rad] about the
axis (sin(theta) cos(phi), sin(theta) sin(phi), cos(theta)); a0, a1 [-] eigengrasp amplitudes.
Joints: q = origin + a0 EG0 + a1 EG1 over GraspIt!'s four Barrett DOFs (spread, finger 1..3
closure), EG0 = (1, 0, 0, 0) (spread), EG1 = (0, 1, 1, 1) / sqrt(3) (all three fingers equally;
unit norm, as both eigengrasps are unit vectors), origin (1.13, 0.79, 0.79, 0.79) rad; each
finger DOF is the proximal joint, the distal joint follows at the SDF's coupling; q is clamped to
the joint limits (GraspIt! clamps DOF values to their limits; the amplitudes keep their range).

GraspIt! (SimAnn.cpp): T(k) = T0 exp(-c k^(1/d)); neighbour v + y maxJump per variable with
Ingber's y = sgn(u - 1/2) T ((1 + 1/T)^|2u - 1| - 1), u uniform; a circular variable that leaves
its range wraps once by the range; a non-circular one is redrawn until it lands inside (GraspIt!
gives up after 100 draws; we then clamp); P(jump) = exp((E_old - E_new) ERR_ADJ / T), 1 when the
energy falls; jump when P > U, U uniform in [0, 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import GraspInputError
from planner.hand import PlannerHand

STATE_NAMES = ("x", "y", "z", "theta", "phi", "alpha", "a0", "a1")


@dataclass(frozen=True)
class SearchSpaceConfig:
    """Per variable of STATE_NAMES: lower / upper bound and maxJump ([m] for x, y, z; [rad] for
    theta, phi, alpha; [-] for the amplitudes), which are circular (phi); eigengrasp origin
    [rad] (spread, finger closure); max_redraws: redraws of an out-of-range neighbour value."""

    lower: tuple[float, ...] = (-0.25, -0.25, -0.25, 0.0, -np.pi, 0.0, -4.0, -4.0)
    upper: tuple[float, ...] = (0.25, 0.25, 0.35, np.pi, np.pi, np.pi, 4.0, 4.0)
    max_jump: tuple[float, ...] = (0.15, 0.15, 0.15, np.pi / 5, np.pi / 2, np.pi / 2, 2.0, 2.0)
    circular: tuple[bool, ...] = (False, False, False, False, True, False, False, False)
    origin_spread: float = 1.13
    origin_fingers: float = 0.79
    max_redraws: int = 100

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "max_jump", "circular"):
            if len(getattr(self, name)) != len(STATE_NAMES):
                raise GraspInputError(f"SearchSpaceConfig.{name} needs {len(STATE_NAMES)} values "
                                      f"({', '.join(STATE_NAMES)}).")
        if np.any(np.asarray(self.upper) <= np.asarray(self.lower)):
            raise GraspInputError("SearchSpaceConfig: every upper bound must exceed its lower.")

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=float)

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.upper, dtype=float)


def temperature(k, t0: float, c: float, d: float):
    """GraspIt!'s Ingber cooling schedule T(k) = t0 exp(-c k^(1/d)) (k: step, scalar or array)."""
    return t0 * np.exp(-c * np.power(np.asarray(k, dtype=float), 1.0 / d))


def ingber_step(u: np.ndarray, T: float) -> np.ndarray:
    """Ingber's neighbour y in [-1, 1] from uniform u in [0, 1) at temperature T."""
    y = T * (np.power(1.0 + 1.0 / T, np.abs(2.0 * u - 1.0)) - 1.0)
    return np.where(u < 0.5, -y, y)


def acceptance_probability(e_old: np.ndarray, e_new: np.ndarray, T: float,
                           err_adj: float) -> np.ndarray:
    """GraspIt!'s prob(): 1 if the (scaled) energy falls, else exp((E_old - E_new) ERR_ADJ / T)."""
    delta = (np.asarray(e_old) - np.asarray(e_new)) * err_adj
    with np.errstate(over="ignore"):
        return np.where(delta > 0, 1.0, np.exp(np.minimum(delta, 0.0) / T))


def neighbours(states: np.ndarray, T: float, space: SearchSpaceConfig,
               rng: np.random.Generator, nbr_adj: float = 1.0) -> np.ndarray:
    """One neighbour per row of ``states`` (N x 8) at temperature T * nbr_adj (see module doc)."""
    lo, hi, jump = space.lo, space.hi, np.asarray(space.max_jump)
    circ = np.asarray(space.circular)
    base = np.asarray(states, dtype=float)
    out = base.copy()
    todo = np.ones(base.shape, dtype=bool)
    for _ in range(max(space.max_redraws, 1)):
        rows, cols = np.nonzero(todo)
        if len(rows) == 0:
            break
        v = base[rows, cols] + ingber_step(rng.random(len(rows)), T * nbr_adj) * jump[cols]
        span = hi[cols] - lo[cols]
        c = circ[cols]
        v = np.where(c & (v > hi[cols]), v - span, v)
        v = np.where(c & (v < lo[cols]), v + span, v)
        out[rows, cols] = v
        todo[rows, cols] = (v > hi[cols]) | (v < lo[cols])
    return np.clip(out, lo, hi)


def random_states(n: int, space: SearchSpaceConfig, rng: np.random.Generator) -> np.ndarray:
    """n states uniform within the ranges (N x 8)."""
    return space.lo + rng.random((n, len(STATE_NAMES))) * (space.hi - space.lo)


def state_distance(a: np.ndarray, b: np.ndarray, space: SearchSpaceConfig) -> np.ndarray:
    """Normalised distance between states (broadcasting ... x 8): Euclidean norm of the per-
    variable differences divided by each variable's range, circular differences wrapped to the
    shorter way round first (so two states differ by at most sqrt(8 * ...) < 3)."""
    span = space.hi - space.lo
    diff = np.asarray(a) - np.asarray(b)
    circ = np.asarray(space.circular)
    wrapped = (diff + span / 2) % span - span / 2
    diff = np.where(circ, wrapped, diff)
    return np.linalg.norm(diff / span, axis=-1)


def state_to_grasp(states: np.ndarray, center: np.ndarray, hand: PlannerHand,
                   space: SearchSpaceConfig) -> tuple[np.ndarray, np.ndarray]:
    """X_OH (N x 4 x 4) and clamped joints q (N x 7) of N states (see module docstring)."""
    s = np.asarray(states, dtype=float).reshape(-1, len(STATE_NAMES))
    theta, phi, alpha = s[:, 3], s[:, 4], s[:, 5]
    axis = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
    X = np.tile(np.eye(4), (len(s), 1, 1))
    X[:, :3, :3] = rodrigues(axis, alpha)
    X[:, :3, 3] = np.asarray(center, dtype=float) + s[:, :3]
    prox = space.origin_fingers + s[:, 7:8] / np.sqrt(3.0) * np.ones((1, 3))
    spread = space.origin_spread + s[:, 6:7]
    q = np.concatenate([spread, prox, prox * hand.distal_coupling[None, :]], axis=1)
    q = np.clip(q, hand.q_lower, hand.q_upper)
    q[:, 4:] = np.clip(q[:, 1:4] * hand.distal_coupling, hand.q_lower[4:], hand.q_upper[4:])
    return X, q


def rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """N x 3 x 3 rotations by ``angle`` (N) [rad] about unit ``axis`` (N x 3)."""
    k = np.zeros((len(axis), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k = k - k.transpose(0, 2, 1)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)
