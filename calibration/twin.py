"""The simulated twin set up for eye-to-hand calibration: the ChArUco board welded to the hand
(as if held), added through the scenario's model directives, so the unchanged station builder
and its ports are used. Hardware needs none of this: the real hand holds the real board."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective

from cell.barrett import HAND_FRAME, HAND_MODEL
from cell.board import DEFAULT_BOARD
from cell.names import BOARD_MODEL, BOARD_SDF
from cell.paths import package_uri

__all__ = ["HeldBoardMount", "held_board_scenario"]


def _default_X_PB() -> RigidTransform:
    """Board centre 0.12 m in front of the palm (beyond the open fingers' tips at 0.04 m), the
    printed face turned 45 deg from the approach axis about the palm's x axis."""
    R = RotationMatrix.MakeXRotation(np.radians(-45.0)) @ RotationMatrix.MakeXRotation(np.pi)
    half = np.array([DEFAULT_BOARD.size[0] / 2, DEFAULT_BOARD.size[1] / 2, 0.0])
    return RigidTransform(R, np.array([0.0, 0.0, 0.12]) - R.multiply(half))


@dataclass(frozen=True)
class HeldBoardMount:
    parent_frame: str = f"{HAND_MODEL}::{HAND_FRAME}"
    """Scoped frame the board is welded to."""
    X_PB: RigidTransform = field(default_factory=_default_X_PB)
    """Board frame in the parent frame [m]."""


def held_board_scenario(scenario, mount: HeldBoardMount = HeldBoardMount()):
    """A copy of ``scenario`` with the board welded to the hand and no object or table board."""
    result = copy.deepcopy(scenario)
    result.board.add = False
    result.object = None
    result.directives = list(result.directives) + [
        ModelDirective(add_model=AddModel(name=BOARD_MODEL,
                                          file=package_uri(BOARD_SDF))),
        ModelDirective(add_weld=AddWeld(parent=mount.parent_frame,
                                        child=f"{BOARD_MODEL}::{BOARD_MODEL}",
                                        X_PC=Transform(mount.X_PB))),
    ]
    return result
