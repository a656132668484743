"""Generators of the model files in ``sdf/`` (SDFormat text from published dimensions)."""

from station.model_authoring.barrett import BH282Dimensions, BH282Masses, bh282_sdf
from station.model_authoring.panda import (
    PANDA_DDDQ_MAX,
    PANDA_DDQ_MAX,
    PANDA_DQ_MAX,
    PANDA_Q_MAX,
    PANDA_Q_MIN,
    PANDA_READY_Q,
    PANDA_TAU_MAX,
    panda_sdf,
)
from station.model_authoring.write import stale_models, write_models

__all__ = [
    "BH282Dimensions",
    "BH282Masses",
    "PANDA_DDDQ_MAX",
    "PANDA_DDQ_MAX",
    "PANDA_DQ_MAX",
    "PANDA_Q_MAX",
    "PANDA_Q_MIN",
    "PANDA_READY_Q",
    "PANDA_TAU_MAX",
    "bh282_sdf",
    "panda_sdf",
    "stale_models",
    "write_models",
]
