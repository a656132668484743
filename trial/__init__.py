"""Grasp trials on the station, the library layer under ``experiment`` (``docs/architecture.md``):
the stages (``perception_stage``, the grasp-source registry ``grasp_sources``, ``evaluation``,
``execute``, ``judge``), one trial end to end (``run``), series and set-up (``series``,
``setup``), the close-lift-rotate sequence of the demo (``sequences``), the SQLite trial log
(``log``), success statistics (``stats``), per-trial artifacts (``artifacts``) and replay.

Importing this package does not import pydrake; import the stage modules themselves.
"""

from trial.errors import GraspSourceError, ReplayError, TrialError
from trial.log import TrialLog, TrialRecord, TrialRow
from trial.log_io import TrialLogError, code_revision, scenario_hash
from trial.stats import SuccessRow, TrialStatsError, success_table, wilson_interval

__all__ = [
    "GraspSourceError",
    "ReplayError",
    "TrialError",
    "SuccessRow",
    "TrialLog",
    "TrialLogError",
    "TrialRecord",
    "TrialRow",
    "TrialStatsError",
    "code_revision",
    "scenario_hash",
    "success_table",
    "wilson_interval",
]
