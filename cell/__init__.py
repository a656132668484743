"""The cell's facts and models, the lowest layer of the stack (``docs/architecture.md``).

Facts, each defined once and imported everywhere else: the Panda's names, Franka's limits and
the ready pose (``cell.panda``); the BH8-282's names, ranges, coupling and limits
(``cell.barrett``); the other models' instance names (``cell.names``); the ChArUco board
(``cell.board``). Where the model files live and how Drake finds them (``cell.paths``), and
the generators of ``sdf/`` (``cell.authoring``, run by ``make models``).

Importing this package imports neither pydrake nor OpenCV (``cell.board`` needs OpenCV,
``cell.paths.load_directives`` pydrake; import them from their modules).
"""

from cell.barrett import (
    DISTAL_COUPLING,
    GRASP_JOINTS,
    HAND_BASE_LINK,
    HAND_FRAME,
    HAND_JOINTS,
    HAND_MODEL,
    HAND_MOTORS,
)
from cell.errors import BoardSpecError, CellError
from cell.names import ADAPTER_MODEL, BOARD_MODEL, BOARD_SDF, TABLE_MODEL
from cell.panda import (
    PANDA_BASE_FRAME,
    PANDA_DDDQ_MAX,
    PANDA_DDQ_MAX,
    PANDA_DQ_MAX,
    PANDA_FLANGE_FRAME,
    PANDA_JOINTS,
    PANDA_MODEL,
    PANDA_Q_MAX,
    PANDA_Q_MIN,
    PANDA_READY_Q,
    PANDA_TAU_MAX,
)
from cell.paths import REPO_ROOT, SDF_DIR, SDF_PACKAGE, add_project_packages, package_uri

__all__ = [
    "ADAPTER_MODEL",
    "BOARD_MODEL",
    "BOARD_SDF",
    "DISTAL_COUPLING",
    "GRASP_JOINTS",
    "HAND_BASE_LINK",
    "HAND_FRAME",
    "HAND_JOINTS",
    "HAND_MODEL",
    "HAND_MOTORS",
    "PANDA_BASE_FRAME",
    "PANDA_DDDQ_MAX",
    "PANDA_DDQ_MAX",
    "PANDA_DQ_MAX",
    "PANDA_FLANGE_FRAME",
    "PANDA_JOINTS",
    "PANDA_MODEL",
    "PANDA_Q_MAX",
    "PANDA_Q_MIN",
    "PANDA_READY_Q",
    "PANDA_TAU_MAX",
    "REPO_ROOT",
    "SDF_DIR",
    "SDF_PACKAGE",
    "TABLE_MODEL",
    "BoardSpecError",
    "CellError",
    "add_project_packages",
    "package_uri",
]
