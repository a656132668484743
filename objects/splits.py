"""Fixed train / validation / test splits.

Primitives (a fixed list of 9) use a fixed table, :data:`FIXED_SPLITS`: within each shape the
first size is ``train``, the second ``val``, the third ``test`` (3 / 3 / 3), because hashing
9 names gives very uneven splits.

Rule for every other set (and for names not in the table): the number
``u = int(sha256(f"{set}/{name}")[:16 hex], 16) / 2**64`` is stable and platform-independent
in ``[0, 1)``; the object is in ``train`` if ``u < 0.70``, in ``val`` if ``u < 0.85`` and in
``test`` otherwise. The split of an object therefore depends only on its set and name: adding or
removing other objects, changing the seed of other objects or the order of materialization never
moves it. The fractions are approximate for small sets.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

__all__ = ["FIXED_SPLITS", "SPLIT_FRACTIONS", "SPLIT_NAMES", "assign_split", "split_names"]

SPLIT_NAMES: tuple[str, ...] = ("train", "val", "test")
SPLIT_FRACTIONS: tuple[float, float, float] = (0.70, 0.15, 0.15)

FIXED_SPLITS: dict[str, dict[str, str]] = {
    "primitives": {
        "box_5x5x5": "train",
        "box_6x6x12": "val",
        "box_4x8x16": "test",
        "cylinder_r3_h10": "train",
        "cylinder_r4_h15": "val",
        "cylinder_r3_h15": "test",
        "sphere_r3": "train",
        "sphere_r4": "val",
        "sphere_r5": "test",
    },
}
"""Explicit splits that override the hash rule, per set."""


def _unit_hash(set_name: str, name: str) -> float:
    digest = hashlib.sha256(f"{set_name}/{name}".encode()).hexdigest()
    return int(digest[:16], 16) / float(2**64)


def assign_split(set_name: str, name: str) -> str:
    """The split (``train``, ``val`` or ``test``) of object ``name`` of set ``set_name``."""
    fixed = FIXED_SPLITS.get(set_name, {}).get(name)
    if fixed is not None:
        return fixed
    u = _unit_hash(set_name, name)
    bound = 0.0
    for split, fraction in zip(SPLIT_NAMES, SPLIT_FRACTIONS, strict=True):
        bound += fraction
        if u < bound:
            return split
    return SPLIT_NAMES[-1]


def split_names(set_name: str, names: Iterable[str]) -> dict[str, list[str]]:
    """Group ``names`` of one set by split (each list sorted)."""
    groups: dict[str, list[str]] = {split: [] for split in SPLIT_NAMES}
    for name in names:
        groups[assign_split(set_name, name)].append(name)
    return {split: sorted(members) for split, members in groups.items()}
