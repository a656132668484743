"""Grasp trials on the station: the stages (``perception_stage``, ``grasp_source``, ``execute``,
``judge``), one trial end to end (``run``), trial set-up (``setup``), the SQLite trial log
(``log``), success statistics (``stats``) and per-trial artifacts (``artifacts``).

Importing this package does not import pydrake; import the stage modules themselves.
"""

from trial.log import TrialLog, TrialRecord, TrialRow
from trial.log_io import TrialLogError, code_revision, scenario_hash
from trial.stats import SuccessRow, TrialStatsError, success_table, wilson_interval

__all__ = [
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
