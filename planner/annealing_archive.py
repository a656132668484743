"""GraspIt!'s list of best unique solutions (EGPlanner::addToListOfUniqueSolutions).

A jump whose energy beats the list's worst (or that finds the list not full) is offered to the
list. GraspIt! walks the list, deletes the close (distance < min_distance) entries that are
worse and drops the new state when it meets a close entry that is better, then sorts and trims
to ``size``. This version first checks every close entry and inserts only when the new state is
better than all of them (removing them all): the same outcome unless the new state is close to
both a better and a worse entry (GraspIt! then deletes the worse one anyway). It keeps the
invariant that entries are pairwise >= min_distance apart, which the planner promises.
"""

from __future__ import annotations

import numpy as np

from planner.annealing_space import SearchSpaceConfig, state_distance


class BestList:
    """Up to ``size`` states (8 each) with their energies, sorted by energy (best first)."""

    def __init__(self, size: int, min_distance: float, space: SearchSpaceConfig) -> None:
        self.size, self.min_distance, self.space = size, min_distance, space
        self.states = np.zeros((0, 8))
        self.energies = np.zeros(0)
        self.steps = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.energies)

    @property
    def worst(self) -> float:
        """The energy a new state must beat (infinite while the list is not full)."""
        return float(self.energies[-1]) if len(self) >= self.size else np.inf

    @property
    def best(self) -> float:
        return float(self.energies[0]) if len(self) else np.inf

    def offer(self, state: np.ndarray, energy: float, step: int) -> bool:
        """Insert ``state`` if it qualifies (see module docstring); True if inserted."""
        if energy >= self.worst:
            return False
        close = state_distance(self.states, state[None], self.space) < self.min_distance
        if np.any(self.energies[close] <= energy):
            return False
        keep = ~close
        states = np.vstack([self.states[keep], state[None]])
        energies = np.append(self.energies[keep], energy)
        steps = np.append(self.steps[keep], step)
        order = np.argsort(energies, kind="stable")[: self.size]
        self.states, self.energies, self.steps = states[order], energies[order], steps[order]
        return True

    def offer_many(self, states: np.ndarray, energies: np.ndarray, step: int) -> int:
        """Offer several states in order (chain index order); returns how many were inserted."""
        inserted = 0
        for i in np.flatnonzero(energies < self.worst) if len(self) >= self.size else range(
                len(energies)):
            inserted += self.offer(states[i], float(energies[i]), step)
        return inserted
