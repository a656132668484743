"""The trial log: one SQLite row per finished trial, with its commanded joint trajectory.

The database runs in WAL mode with ``synchronous=FULL``; :meth:`TrialLog.append` writes a trial
and its trajectory in one ``BEGIN IMMEDIATE`` transaction, so readers (another process, the
report) only ever see finished trials, and a writer killed at any instant leaves every
committed trial readable. Several processes may append to the same file (busy timeout).

Tables (schema version :data:`SCHEMA_VERSION`, kept in ``PRAGMA user_version``):

``trials``
    ``id`` (autoincrement), ``started_at``/``logged_at`` (ISO-8601 UTC), the scalar fields of
    :class:`TrialRecord` (booleans as 0/1), and ``stage_times``, ``chosen_grasp``, ``extra`` as
    JSON text. Version 2 added ``force_closure`` (of the executed grasp) and ``mu`` (the
    hand-object friction the grasps were evaluated with); version 3 ``series_key`` and
    ``series_k`` (the series a trial belongs to, ``trial.series.SeriesConfig.key``, and its
    index there; NULL outside a series), indexed so that a series' resume is one query. An
    older file is migrated in place on opening (the new columns NULL for its trials, the series
    taken from where version 2 kept it, ``extra["series"]``).
``trajectories``
    ``trial_id`` (-> ``trials.id``), ``codec``, ``samples``, ``dof``, ``t_start``/``t_end`` [s],
    ``t_order``/``q_order`` and the blobs ``t_data``/``q_data`` (see
    :mod:`trial.log_io`: bit-exact float64, about 7-12 kB per second of a 1 kHz,
    7-joint stream instead of 64 kB raw).
"""

from __future__ import annotations

import logging
import sqlite3
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from trial.log_io import (
    CODEC,
    TrialLogError,
    decode_array,
    encode_trajectory,
    from_json,
    to_json,
    where_clause,
)

__all__ = ["SCHEMA_VERSION", "TrialLog", "TrialLogError", "TrialRecord", "TrialRow",
           "id_ranges"]

_log = logging.getLogger(__name__)

SCHEMA_VERSION = 3
_SERIES_INDEX = "CREATE INDEX trials_by_series ON trials (series_key, series_k)"
_MIGRATIONS = {1: ("ALTER TABLE trials ADD COLUMN force_closure INTEGER "
                   "CHECK (force_closure IN (0, 1))",
                   "ALTER TABLE trials ADD COLUMN mu REAL"),
               2: ("ALTER TABLE trials ADD COLUMN series_key TEXT",
                   "ALTER TABLE trials ADD COLUMN series_k INTEGER",
                   "UPDATE trials SET series_key = json_extract(extra, '$.series.key'), "
                   "series_k = json_extract(extra, '$.series.k'), "
                   "extra = json_remove(extra, '$.series') "
                   "WHERE json_extract(extra, '$.series') IS NOT NULL",
                   _SERIES_INDEX)}
"""Statements taking a file from the key's version to the next."""

_SCHEMA = (
    """CREATE TABLE trials (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        started_at TEXT NOT NULL, logged_at TEXT NOT NULL,
        object_name TEXT NOT NULL, object_set TEXT NOT NULL, split TEXT,
        grasp_source TEXT NOT NULL, seed INTEGER NOT NULL,
        scenario_name TEXT NOT NULL, scenario_hash TEXT NOT NULL, code_revision TEXT NOT NULL,
        success INTEGER NOT NULL CHECK (success IN (0, 1)),
        failed_stage TEXT, reason TEXT, stage_times TEXT NOT NULL,
        chosen_grasp TEXT, chosen_index INTEGER, epsilon REAL, interpenetration REAL,
        num_candidates INTEGER NOT NULL,
        oracle_perception INTEGER NOT NULL CHECK (oracle_perception IN (0, 1)),
        hardware INTEGER NOT NULL CHECK (hardware IN (0, 1)),
        extra TEXT NOT NULL,
        force_closure INTEGER CHECK (force_closure IN (0, 1)), mu REAL,
        series_key TEXT, series_k INTEGER)""",
    """CREATE TABLE trajectories (
        trial_id INTEGER PRIMARY KEY REFERENCES trials (id) ON DELETE CASCADE,
        codec TEXT NOT NULL, samples INTEGER NOT NULL, dof INTEGER NOT NULL,
        t_start REAL, t_end REAL, t_order INTEGER NOT NULL, q_order INTEGER NOT NULL,
        t_data BLOB NOT NULL, q_data BLOB NOT NULL)""",
    "CREATE INDEX trials_by_source ON trials (grasp_source, object_name)",
    "CREATE INDEX trials_by_set ON trials (object_set, split)",
    _SERIES_INDEX,
)


@dataclass
class _TrialFields:
    object_name: str
    object_set: str  # 'primitives' | 'ycb' | 'egad'
    split: str | None  # 'train' | 'val' | 'test' | None
    grasp_source: str  # a registered source name (trial.grasp_sources), e.g. 'sa'
    seed: int
    scenario_name: str
    scenario_hash: str  # sha256 hex of the scenario YAML (log_io.scenario_hash)
    code_revision: str  # git describe (+ '-dirty')
    success: bool
    failed_stage: str | None  # 'perception', ..., 'execution', 'judge'; None on success
    reason: str | None
    stage_times: dict[str, float]  # [s] per stage
    chosen_grasp: dict | None  # the project's grasp JSON dict (Grasp.to_json())
    chosen_index: int | None
    epsilon: float | None  # Ferrari-Canny epsilon [-]; NaN is stored as None
    interpenetration: float | None  # [m^3]
    num_candidates: int
    oracle_perception: bool
    hardware: bool
    force_closure: bool | None = field(default=None, kw_only=True)  # of the executed grasp
    mu: float | None = field(default=None, kw_only=True)  # hand-object friction [-] evaluated
    series_key: str | None = field(default=None, kw_only=True)  # SeriesConfig.key(); None: none
    series_k: int | None = field(default=None, kw_only=True)  # the trial's index in its series


@dataclass
class TrialRecord(_TrialFields):
    """One finished trial as the trial runner hands it to :meth:`TrialLog.append`.

    ``trajectory_t`` (n,) [s] and ``trajectory_q`` (n, 7) [rad] are the commanded Panda
    positions as streamed (1 kHz); both None when nothing was streamed. ``extra`` takes any
    other JSON-able detail (plan phases, judge details); NumPy arrays/scalars are converted.
    ``started_at`` (ISO-8601 UTC) is filled with the append time when left empty.
    """

    trajectory_t: np.ndarray | None
    trajectory_q: np.ndarray | None
    extra: dict = field(default_factory=dict)
    started_at: str = ""


@dataclass
class TrialRow(_TrialFields):
    """A logged trial without its trajectory (see :meth:`TrialLog.trajectory`)."""

    id: int
    started_at: str
    logged_at: str
    extra: dict
    trajectory_samples: int  # 0 when no trajectory was recorded
    trajectory_duration: float | None  # [s] last minus first command time


_FIELDS = tuple(_TrialFields.__dataclass_fields__)
_JSON_FIELDS = ("stage_times", "chosen_grasp", "extra")
_BOOL_FIELDS = ("success", "oracle_perception", "hardware", "force_closure")
_COLUMNS = (*_FIELDS, "extra", "started_at", "logged_at")
FILTERABLE = tuple(f for f in (*_FIELDS, "id") if f not in _JSON_FIELDS)
_SELECT = ("SELECT trials.*, COALESCE(tr.samples, 0) AS trajectory_samples, "
           "tr.t_end - tr.t_start AS trajectory_duration FROM trials "
           "LEFT JOIN trajectories AS tr ON tr.trial_id = trials.id")


class TrialLog:
    """Append-only log of trials in the SQLite file ``path`` (created with its folders).

    Raises :class:`TrialLogError` when the file is not a trial log or has an unknown schema
    version. ``timeout`` [s] is how long a write waits for another writer's lock.
    """

    def __init__(self, path: str | Path, timeout: float = 30.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._conn = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
        except sqlite3.Error as err:
            raise TrialLogError(f"Cannot open trial log {self.path}: {err}; pass a writable "
                                "file path") from err
        try:
            self._conn.row_factory = sqlite3.Row
            self._conn.execute(f"PRAGMA busy_timeout = {int(timeout * 1000)}")
            mode = self._conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
            self._conn.execute("PRAGMA synchronous = FULL")
            self._conn.execute("PRAGMA foreign_keys = ON")
            self._init_schema()
        except sqlite3.Error as err:
            self._conn.close()
            raise TrialLogError(f"Cannot open trial log {self.path}: {err}; check that it is "
                                f"a trial log (SQLite) and writable, or pass a new path") from err
        except TrialLogError:
            self._conn.close()
            raise
        if mode.lower() != "wal":
            _log.warning("%s: journal mode %s instead of WAL (file system without shared "
                         "memory?); concurrent readers will block writers", self.path, mode)

    def _init_schema(self) -> None:
        version = self._conn.execute("PRAGMA user_version").fetchone()[0]
        if version == SCHEMA_VERSION:
            return
        if version in _MIGRATIONS:
            self._migrate()
            return
        if version != 0:
            raise TrialLogError(f"{self.path} has trial-log schema version {version}; this code "
                                f"reads version {SCHEMA_VERSION}: use a matching code revision "
                                "or log to a new file")
        with self._transaction():
            if self._conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION:
                return  # another process created it meanwhile
            tables = self._conn.execute("SELECT name FROM sqlite_master").fetchall()
            if tables:
                raise TrialLogError(f"{self.path} is an SQLite database but not a trial log "
                                    f"(tables {[t[0] for t in tables]}); pass another path")
            for statement in _SCHEMA:
                self._conn.execute(statement)
            self._conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")

    def _migrate(self) -> None:
        with self._transaction():
            version = self._conn.execute("PRAGMA user_version").fetchone()[0]
            while version in _MIGRATIONS:  # another process may have migrated meanwhile
                for statement in _MIGRATIONS[version]:
                    self._conn.execute(statement)
                version += 1
                self._conn.execute(f"PRAGMA user_version = {version}")
        _log.info("%s: trial-log schema migrated to version %d", self.path, version)

    def _transaction(self):
        return _Transaction(self._conn)

    def append(self, record: TrialRecord) -> int:
        """Write ``record`` and its trajectory in one transaction; returns the trial id."""
        values = _row_values(record)
        blobs = encode_trajectory(record.trajectory_t, record.trajectory_q)
        try:
            with self._transaction():
                columns = ", ".join(_COLUMNS)
                marks = ", ".join("?" * len(_COLUMNS))
                cursor = self._conn.execute(
                    f"INSERT INTO trials ({columns}) VALUES ({marks})", values)
                trial_id = int(cursor.lastrowid)
                if blobs is not None:
                    self._conn.execute(
                        "INSERT INTO trajectories (trial_id, codec, samples, dof, t_start, "
                        "t_end, t_order, q_order, t_data, q_data) VALUES "
                        "(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", (trial_id, *blobs))
        except sqlite3.Error as err:
            raise TrialLogError(f"Could not append the trial to {self.path}: {err}; if the "
                                "database is locked, another process holds a write "
                                "transaction too long") from err
        return trial_id

    def trials(self, **filters) -> list[TrialRow]:
        """Logged trials in id order, without trajectories.

        ``filters`` are column names from :data:`FILTERABLE` with a value (equality), None
        (``IS NULL``) or a list/tuple/set of values (any of them), e.g.
        ``log.trials(grasp_source='sa', object_set=('ycb', 'egad'), success=False)``.
        """
        where, params = where_clause(filters, FILTERABLE, table="trials")
        return self._select(f"{_SELECT}{where} ORDER BY trials.id", params)

    def trial(self, trial_id: int) -> TrialRow:
        """The trial with id ``trial_id``; :class:`TrialLogError` when there is none."""
        rows = self.trials(id=int(trial_id))
        if not rows:
            ids = [r[0] for r in self._conn.execute("SELECT id FROM trials ORDER BY id")]
            raise TrialLogError(f"No trial with id {trial_id} in {self.path}; it holds "
                                f"{id_ranges(ids) if ids else 'no trials'}")
        return rows[0]

    def trajectory(self, trial_id: int) -> tuple[np.ndarray, np.ndarray]:
        """``(t (n,) [s], q (n, dof) [rad])`` of the trial, bit-identical to what was logged."""
        row = self._conn.execute("SELECT * FROM trajectories WHERE trial_id = ?",
                                 (int(trial_id),)).fetchone()
        if row is None:
            self.trial(trial_id)  # raises for an unknown id
            raise TrialLogError(f"Trial {trial_id} in {self.path} has no recorded trajectory "
                                "(nothing was streamed to the arm)")
        if row["codec"] != CODEC:
            raise TrialLogError(f"Trial {trial_id} uses trajectory codec {row['codec']!r}; "
                                f"this code reads {CODEC!r}: use a matching code revision")
        n, dof = row["samples"], row["dof"]
        return (decode_array(row["t_data"], row["t_order"], (n,)),
                decode_array(row["q_data"], row["q_order"], (n, dof)))

    def _select(self, sql: str, params: list) -> list[TrialRow]:
        rows = []
        for r in self._conn.execute(sql, params).fetchall():
            values = dict(r)
            for name in _JSON_FIELDS:
                values[name] = from_json(values[name])
            for name in _BOOL_FIELDS:
                values[name] = None if values[name] is None else bool(values[name])
            rows.append(TrialRow(**values))
        return rows

    def close(self) -> None:
        """Close the connection (committed trials are already durable)."""
        self._conn.close()

    def __enter__(self) -> TrialLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT``, rolled back on any exception."""

    def __init__(self, conn: sqlite3.Connection):
        self._conn = conn

    def __enter__(self) -> None:
        self._conn.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            try:
                self._conn.execute("COMMIT")
                return
            except BaseException:
                if self._conn.in_transaction:
                    self._conn.execute("ROLLBACK")
                raise
        if self._conn.in_transaction:
            self._conn.execute("ROLLBACK")


def _row_values(record: TrialRecord) -> list:
    if record.success and record.failed_stage is not None:
        raise TrialLogError(f"Trial on {record.object_name!r} is marked successful but names "
                            f"failed stage {record.failed_stage!r}; set one of them right")
    values = []
    for name in (*_FIELDS, "extra"):
        value = getattr(record, name)
        if name in _JSON_FIELDS:
            value = to_json(value, name)
        elif name in _BOOL_FIELDS:
            value = None if value is None else int(bool(value))
        elif isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, float) and np.isnan(value):
            value = None
        values.append(value)
    now = datetime.now(UTC).isoformat(timespec="microseconds")
    return [*values, record.started_at or now, now]


def id_ranges(ids: list[int]) -> str:
    """'ids 1-12, 15, 20-21' (at most 10 ranges shown)."""
    ranges: list[list[int]] = []
    for i in ids:
        if ranges and i == ranges[-1][1] + 1:
            ranges[-1][1] = i
        else:
            ranges.append([i, i])
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in ranges[:10])
    return f"{len(ids)} trials, ids {text}{', ...' if len(ranges) > 10 else ''}"
