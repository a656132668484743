"""Generators of the model files in ``sdf/`` (SDFormat text from published dimensions; the
facts they use come from ``cell.panda``, ``cell.barrett`` and ``cell.board``)."""

from cell.authoring.barrett import BH282Dimensions, BH282Masses, bh282_sdf
from cell.authoring.panda import panda_sdf
from cell.authoring.write import stale_models, write_models

__all__ = [
    "BH282Dimensions",
    "BH282Masses",
    "bh282_sdf",
    "panda_sdf",
    "stale_models",
    "write_models",
]
