"""Fixed train / validation / test splits, by object family.

Objects of one family (near-copies: the same kind of object in another size, colour or variant)
never straddle splits, so a held-out figure is never measured on an object whose near-copy was
trained on. The family of an object (:func:`object_family`):

- ``ycb``: the number before the variant letter (``065-a_cups`` .. ``065-j_cups`` are family
  ``065``), except the families of :data:`YCB_FAMILIES`, which group numbers that are the same
  kind of object at another size (the clamps 050-052, the balls 053-058, ...).
- ``egad``: the object itself. Each EGAD-like object is an independent draw from its own
  generator ``SeedSequence([seed, index])``; there are no near-copies by construction.
- ``primitives``: the shape (``box``, ``cylinder``, ``sphere``): the sizes of one shape are
  near-copies. :data:`PRIMITIVE_SPLITS` puts one shape in each split.

Rule for ``ycb`` and ``egad``: ``u = int(sha256(f"{set}/{family}")[:16 hex], 16) / 2**64`` is
stable and platform-independent in ``[0, 1)``; the family is in ``train`` if ``u < 0.70``, in
``val`` if ``u < 0.85`` and in ``test`` otherwise. The split therefore depends only on the set
and the family: adding or removing other objects or families never moves it. Fractions are of
families, so object counts vary with family sizes.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable

__all__ = ["PRIMITIVE_SPLITS", "SPLIT_FRACTIONS", "SPLIT_NAMES", "USER_SPLIT", "YCB_FAMILIES",
           "assign_split", "object_family", "split_names"]

SPLIT_NAMES: tuple[str, ...] = ("train", "val", "test")
SPLIT_FRACTIONS: tuple[float, float, float] = (0.70, 0.15, 0.15)

YCB_FAMILIES: dict[str, tuple[str, ...]] = {
    "clamps": ("050", "051", "052"),
    "balls": ("053", "054", "055", "056", "057", "058"),
    "round_fruit": ("013", "015", "017", "018"),  # apple, peach, orange, plum: near-spheres
    "food_boxes": ("003", "004", "008", "009"),  # cracker, sugar, pudding, gelatin boxes
    "cylinder_cans": ("002", "005", "007"),  # master chef, tomato soup, tuna fish cans
    "screwdrivers": ("043", "044"),
    "cutlery": ("030", "031", "032"),
    "cubes": ("062", "077"),  # dice, Rubik's cube
}
"""YCB numbers that are one family beyond the shared number of variants."""

PRIMITIVE_SPLITS: dict[str, str] = {"box": "train", "sphere": "val", "cylinder": "test"}
"""Split of each primitive shape (family)."""

_YCB_FAMILY_OF = {number: family for family, numbers in YCB_FAMILIES.items()
                  for number in numbers}
_YCB_NUMBER = re.compile(r"^(\d+)")


def object_family(set_name: str, name: str) -> str:
    """The family of object ``name`` of set ``set_name`` (see the module docstring)."""
    if set_name == "ycb":
        match = _YCB_NUMBER.match(name)
        if match is None:
            return name
        return _YCB_FAMILY_OF.get(match.group(1), match.group(1))
    if set_name == "primitives":
        return name.split("_", 1)[0]
    return name


def _unit_hash(set_name: str, key: str) -> float:
    digest = hashlib.sha256(f"{set_name}/{key}".encode()).hexdigest()
    return int(digest[:16], 16) / float(2**64)


USER_SPLIT = "user"
"""The split of a user's own objects (set ``user``): never train, val or test."""


def assign_split(set_name: str, name: str) -> str:
    """The split (``train``, ``val`` or ``test``; ``user`` for set ``user``) of object
    ``name`` of set ``set_name``."""
    if set_name == "user":
        return USER_SPLIT
    family = object_family(set_name, name)
    if set_name == "primitives" and family in PRIMITIVE_SPLITS:
        return PRIMITIVE_SPLITS[family]
    u = _unit_hash(set_name, family)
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
