"""Helpers of the trial log: exact trajectory blobs, JSON columns, filters, scenario hash, revision.

Trajectory codec (:data:`CODEC`): the float64 values are reinterpreted as little-endian int64
bit patterns, differenced ``order`` times along the samples (wrapping integer arithmetic, so
the inverse cumulative sums restore every bit, NaN and infinities included), split into byte
planes (all first bytes of a column, then all second bytes, ...) and zlib-compressed.
Smoothly streamed commands have nearly constant high bytes and small differences, which
compresses about 5-9x; the order (0 to :data:`MAX_DELTA_ORDER`) giving the smallest blob is
chosen per array and stored with it.
"""

from __future__ import annotations

import json
import logging
import subprocess
import zlib
from hashlib import sha256
from pathlib import Path
from typing import Any

import numpy as np

from cell.paths import REPO_ROOT
from trial.errors import TrialError

__all__ = [
    "CODEC",
    "MAX_DELTA_ORDER",
    "TrialLogError",
    "code_revision",
    "decode_array",
    "encode_array",
    "encode_trajectory",
    "from_json",
    "scenario_hash",
    "to_json",
    "where_clause",
]

_log = logging.getLogger(__name__)

CODEC = "f8-intdelta-byteplanes-zlib"
MAX_DELTA_ORDER = 4
_ZLIB_LEVEL = 6


class TrialLogError(TrialError):
    """The trial log cannot be opened, written or read as asked."""


def encode_array(values: np.ndarray) -> tuple[int, bytes]:
    """``(order, blob)`` of a float64 array (first axis: samples), exactly invertible."""
    a = np.ascontiguousarray(values, dtype="<f8")
    n = a.shape[0]
    bits = a.reshape(n, _columns(a.shape)).view("<i8")
    best_order, best = 0, b""
    for order in range(MAX_DELTA_ORDER + 1):
        if order:
            bits = np.diff(bits, axis=0, prepend=np.zeros((1, bits.shape[1]), "<i8"))
        blob = zlib.compress(_byte_planes(bits), _ZLIB_LEVEL)
        if order == 0 or len(blob) < len(best):
            best_order, best = order, blob
    return best_order, best


def decode_array(blob: bytes, order: int, shape: tuple[int, ...]) -> np.ndarray:
    """Inverse of :func:`encode_array`: the float64 array of ``shape``, bit for bit."""
    n, k = shape[0], _columns(shape)
    try:
        raw = zlib.decompress(blob)
    except zlib.error as err:
        raise TrialLogError(f"Corrupt trajectory blob ({err}); the row cannot be replayed") from err
    if len(raw) != n * k * 8:
        raise TrialLogError(f"Trajectory blob holds {len(raw)} bytes, expected {n * k * 8} for "
                            f"shape {shape}; the row is corrupt")
    planes = np.frombuffer(raw, dtype=np.uint8).reshape(k, 8, n)
    bits = np.ascontiguousarray(planes.transpose(2, 0, 1)).view("<i8").reshape(n, k)
    for _ in range(order):
        bits = np.cumsum(bits, axis=0, dtype="<i8")
    return bits.view("<f8").astype(np.float64, copy=False).reshape(shape)


def _columns(shape: tuple[int, ...]) -> int:
    return int(np.prod(shape[1:], dtype=np.int64))


def _byte_planes(bits: np.ndarray) -> bytes:
    n, k = bits.shape
    as_bytes = np.ascontiguousarray(bits, dtype="<i8").view(np.uint8).reshape(n, k, 8)
    return np.ascontiguousarray(as_bytes.transpose(1, 2, 0)).tobytes()


def encode_trajectory(t: np.ndarray | None, q: np.ndarray | None) -> tuple | None:
    """``(CODEC, n, dof, t_start, t_end, t_order, q_order, t_blob, q_blob)``; None without."""
    if t is None and q is None:
        return None
    if t is None or q is None:
        raise TrialLogError("Give both trajectory_t and trajectory_q, or neither")
    t, q = np.asarray(t, dtype=np.float64), np.asarray(q, dtype=np.float64)
    if t.ndim != 1 or q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise TrialLogError(f"trajectory_t must be (n,) and trajectory_q (n, dof); got "
                            f"{t.shape} and {q.shape}")
    t_order, t_data = encode_array(t)
    q_order, q_data = encode_array(q)
    t_start, t_end = (float(t[0]), float(t[-1])) if t.size else (None, None)
    return CODEC, t.shape[0], q.shape[1], t_start, t_end, t_order, q_order, t_data, q_data


def where_clause(filters: dict, allowed: tuple[str, ...], table: str) -> tuple[str, list]:
    """SQL ``WHERE`` text and parameters: equality, ``IS NULL`` for None, ``IN`` for lists."""
    clauses, params = [], []
    for name, value in filters.items():
        if name not in allowed:
            raise TrialLogError(f"Cannot filter trials by {name!r}; use one of {allowed}")
        column = f"{table}.{name}"
        if value is None:
            clauses.append(f"{column} IS NULL")
        elif isinstance(value, list | tuple | set | frozenset):
            values = [int(v) if isinstance(v, bool) else v for v in value]
            clauses.append(f"{column} IN ({', '.join('?' * len(values))})")
            params.extend(values)
        else:
            clauses.append(f"{column} = ?")
            params.append(int(value) if isinstance(value, bool) else value)
    return (" WHERE " + " AND ".join(clauses) if clauses else ""), params


def to_json(value: Any, name: str) -> str | None:
    """JSON text of a column value (NumPy arrays and scalars converted); None stays None."""
    if value is None:
        return None
    try:
        return json.dumps(value, default=_json_default)
    except (TypeError, ValueError) as err:
        raise TrialLogError(f"Field {name!r} is not JSON-serialisable ({err}); give dicts, "
                            "lists, strings and numbers only") from err


def from_json(text: str | None) -> Any:
    """Inverse of :func:`to_json`."""
    return None if text is None else json.loads(text)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def scenario_hash(source: bytes | str | Path) -> str:
    """sha256 hex digest of a scenario: a YAML file (``Path``) or its text (``str``/bytes)."""
    if isinstance(source, Path):
        source = source.read_bytes()
    if isinstance(source, str):
        source = source.encode("utf-8")
    return sha256(source).hexdigest()


def code_revision(root: str | Path = REPO_ROOT) -> str:
    """``git describe --always --dirty`` of ``root``; ``'unknown'`` (logged) without git."""
    try:
        done = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                              cwd=root, capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError) as err:
        _log.warning("No git revision for %s (%s); logging 'unknown'", root, err)
        return "unknown"
    return done.stdout.strip()
