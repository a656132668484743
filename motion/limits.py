"""Franka Panda joint limits and a check of a 1 kHz position command stream against them.

libfranka aborts a motion whose commanded positions, or the velocities, accelerations and jerks
it derives from them by backward finite differences of consecutive commands, exceed a limit.
:func:`check_command_stream` applies that same test to a sampled stream, so a planner can verify
what it is about to send. Joints are numbered 1..7 in messages, as in Franka's documentation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.panda import (
    PANDA_DDDQ_MAX,
    PANDA_DDQ_MAX,
    PANDA_DQ_MAX,
    PANDA_Q_MAX,
    PANDA_Q_MIN,
)
from motion.errors import MotionInputError

_QUANTITIES = ("position", "velocity", "acceleration", "jerk")
_UNITS = ("rad", "rad/s", "rad/s^2", "rad/s^3")
_HISTORY = 3  # commands before a sample that its jerk depends on


class CommandStreamError(MotionInputError):
    """A command stream given to :func:`check_command_stream` is malformed (shape, NaN, timing)."""


def _frozen(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class FrankaLimits:
    """Per-joint limits: q_min, q_max [rad], dq_max [rad/s], ddq_max [rad/s^2], dddq_max
    [rad/s^3]; read-only arrays of equal length (7 for the Panda)."""

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    dddq_max: np.ndarray

    def __post_init__(self) -> None:
        for name in ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        n = self.q_min.shape
        if len(n) != 1 or any(getattr(self, k).shape != n for k in ("q_max", "dq_max", "ddq_max",
                                                                       "dddq_max")):
            raise MotionInputError("FrankaLimits: limits must be vectors of one length")
        if not np.all(self.q_min < self.q_max):
            raise MotionInputError("FrankaLimits: q_min must be below q_max")
        if min(self.dq_max.min(), self.ddq_max.min(), self.dddq_max.min()) <= 0:
            raise MotionInputError("FrankaLimits: dq, ddq and dddq limits must be > 0")

    @classmethod
    def panda(cls) -> FrankaLimits:
        """The Panda's limits from Franka's interface specification (cell.authoring)."""
        return cls(PANDA_Q_MIN, PANDA_Q_MAX, PANDA_DQ_MAX, PANDA_DDQ_MAX, PANDA_DDDQ_MAX)

    @property
    def n_joints(self) -> int:
        return int(self.q_min.shape[0])

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0,
               jerk: float = 1.0) -> FrankaLimits:
        """These limits with dq_max, ddq_max and dddq_max multiplied by the given fractions [-]
        (each > 0); position limits unchanged."""
        if min(velocity, acceleration, jerk) <= 0:
            raise MotionInputError("FrankaLimits.scaled: fractions must be > 0")
        return FrankaLimits(self.q_min, self.q_max, self.dq_max * velocity,
                            self.ddq_max * acceleration, self.dddq_max * jerk)


@dataclass(frozen=True)
class LimitCheck:
    """Result of :func:`check_command_stream`.

    success: no limit exceeded; status: 'ok' or the first violation, e.g. 'velocity_limit joint 3
    at t=1.234 s (2.31 > 2.175 rad/s)'; position_ratio: largest |q - centre| / half range [-]
    (> 1 outside the limits); velocity_ratio, acceleration_ratio, jerk_ratio: largest |value| /
    limit [-] over all joints and samples; first_violation: sample index of the first violation
    (None if none; n, n+1, n+2 denote the implicit rest samples after a stream of n samples);
    violation: 'position', 'velocity', 'acceleration', 'jerk' or None.
    """

    success: bool
    status: str
    position_ratio: float
    velocity_ratio: float
    acceleration_ratio: float
    jerk_ratio: float
    first_violation: int | None = None
    violation: str | None = None

    @property
    def ratios(self) -> dict[str, float]:
        """Worst ratio [-] per quantity: position, velocity, acceleration, jerk."""
        return dict(zip(_QUANTITIES, (self.position_ratio, self.velocity_ratio,
                                      self.acceleration_ratio, self.jerk_ratio), strict=True))


def _as_stream(t, Q, n_joints: int, dt: float, time_tolerance: float):
    Q = np.asarray(Q, dtype=float)
    t = np.asarray(t, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != n_joints or Q.shape[0] < 1:
        raise CommandStreamError(f"Q must be (n, {n_joints}) with n >= 1, got {Q.shape}")
    if t.shape != (Q.shape[0],):
        raise CommandStreamError(f"t must be ({Q.shape[0]},), got {t.shape}")
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(t))):
        raise CommandStreamError("t and Q must be finite")
    if dt <= 0:
        raise CommandStreamError(f"dt must be > 0, got {dt}")
    if t.size > 1:
        gap = np.max(np.abs(np.diff(t) - dt))
        if gap > time_tolerance:
            raise CommandStreamError(
                f"t must be uniform with period {dt} s (largest deviation {gap:.3g} s)")
    return t, Q


def _history(Q: np.ndarray, q_prev) -> np.ndarray:
    if q_prev is None:
        return np.repeat(Q[:1], _HISTORY, axis=0)
    prev = np.atleast_2d(np.asarray(q_prev, dtype=float))
    if prev.size == 0:
        return np.repeat(Q[:1], _HISTORY, axis=0)
    if prev.ndim != 2 or prev.shape[1] != Q.shape[1] or not np.all(np.isfinite(prev)):
        raise CommandStreamError(f"q_prev must be finite (m, {Q.shape[1]}) or ({Q.shape[1]},)")
    prev = prev[-_HISTORY:]
    return np.vstack([np.repeat(prev[:1], _HISTORY - len(prev), axis=0), prev])


def check_command_stream(t, Q, limits: FrankaLimits | None = None, q_prev=None, *,
                         dt: float = 1e-3, end_at_rest: bool = True,
                         time_tolerance: float = 1e-9) -> LimitCheck:
    """Check positions Q (n, 7) [rad] commanded at times t (n,) [s], every dt [s].

    Velocity, acceleration and jerk are backward finite differences of consecutive commands, as
    libfranka sees them: v_k = (q_k - q_{k-1}) / dt, a_k = (v_k - v_{k-1}) / dt, j_k = (a_k -
    a_{k-1}) / dt, for every sample k >= 0. The commands before the stream are q_prev ((m, 7),
    oldest first, or (7,)), else the robot is at rest at Q[0]; with end_at_rest the robot holds
    Q[-1] afterwards, so stopping abruptly counts. limits: Panda's limits if None. Raises
    CommandStreamError if t is not uniform at dt (within time_tolerance [s]) or data are bad.
    """
    limits = FrankaLimits.panda() if limits is None else limits
    t, Q = _as_stream(t, Q, limits.n_joints, dt, time_tolerance)
    tail = np.repeat(Q[-1:], _HISTORY, axis=0) if end_at_rest else Q[:0]
    padded = np.vstack([_history(Q, q_prev), Q, tail])
    velocity = np.diff(padded, axis=0) / dt  # row i: sample i - 2
    acceleration = np.diff(velocity, axis=0) / dt  # row i: sample i - 1
    jerk = np.diff(acceleration, axis=0) / dt  # row i: sample i
    velocity, acceleration = velocity[2:], acceleration[1:]
    centre, half = (limits.q_max + limits.q_min) / 2, (limits.q_max - limits.q_min) / 2
    ratios = [np.abs(Q - centre) / np.maximum(half, 1e-12), np.abs(velocity) / limits.dq_max,
              np.abs(acceleration) / limits.ddq_max, np.abs(jerk) / limits.dddq_max]
    exceeded = [(Q < limits.q_min) | (Q > limits.q_max)] + [r > 1.0 for r in ratios[1:]]
    worst = {name: float(r.max()) for name, r in zip(_QUANTITIES, ratios, strict=True)}
    first, kind = None, None
    for name, mask in zip(_QUANTITIES, exceeded, strict=True):
        rows = np.flatnonzero(np.any(mask, axis=1))
        if rows.size and (first is None or rows[0] < first):
            first, kind = int(rows[0]), name
    if kind is None:
        return LimitCheck(True, "ok", *worst.values())
    status = _describe(kind, first, t[0] + first * dt, limits, Q, velocity, acceleration, jerk,
                       exceeded, ratios)
    return LimitCheck(False, status, *worst.values(), first_violation=first, violation=kind)


def _describe(kind: str, k: int, time: float, limits: FrankaLimits, Q, velocity, acceleration,
              jerk, exceeded, ratios) -> str:
    """Message for the worst joint among those over their limit at sample k."""
    i = _QUANTITIES.index(kind)
    joint = int(np.argmax(np.where(exceeded[i][k], ratios[i][k], -1.0)))
    where = f"{kind}_limit joint {joint + 1} at t={time:.3f} s"
    if kind == "position":
        q = Q[k, joint]
        return (f"{where} ({q:.6g} outside [{limits.q_min[joint]:.6g}, "
                f"{limits.q_max[joint]:.6g}] rad)")
    value = (velocity, acceleration, jerk)[i - 1][k, joint]
    limit = (limits.dq_max, limits.ddq_max, limits.dddq_max)[i - 1][joint]
    return f"{where} ({abs(value):.6g} > {limit:.6g} {_UNITS[i]})"
