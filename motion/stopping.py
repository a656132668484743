"""A stop in the middle of a streamed motion, along its own path: the commands from a cut on
are replaced by a deceleration to rest over the samples still to come (which were planned and
collision-checked), checked at the command period against Franka's limits like every other
stream (:func:`motion.limits.check_command_stream`).

The time-scaling: the trajectory's own time t runs at rate ``ṡ(τ) = 1 - b(τ / T)`` after the
cut, ``b`` the quintic smoothstep ``10x³ - 15x⁴ + 6x⁵`` and ``T`` the blend's duration [s], so
ṡ falls from 1 to 0 with its first and second derivatives 0 at both ends: the commanded
velocity, acceleration and jerk are continuous at the cut, and the arm comes to rest with
acceleration and jerk 0. The stop covers ``T / 2`` of the trajectory's time; the positions are
the samples interpolated (a C2 cubic spline through them, whose error at 1 kHz is far below
what the jerk check would see) at the scaled time. The shortest blend of
:attr:`StopRampConfig.blends` whose commands pass the check is used; when the rest of the motion
is no longer than a blend, the motion itself is the quickest stop that was checked, and it is
kept.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from motion.errors import MotionInputError
from motion.limits import FrankaLimits, LimitCheck, check_command_stream

__all__ = ["StopRamp", "StopRampConfig", "stop_along_path"]

_LOG = logging.getLogger(__name__)

_HISTORY = 3
"""Commands before the cut that the check (jerk: three backward differences) and the spline
use."""


@dataclass(frozen=True)
class StopRampConfig:
    """blends [s]: durations of the deceleration tried, shortest first (each > 0)."""

    blends: tuple[float, ...] = (0.2, 0.4, 0.8)

    def __post_init__(self) -> None:
        if not self.blends or min(self.blends) <= 0 or list(self.blends) != sorted(self.blends):
            raise MotionInputError(f"StopRampConfig.blends must be > 0 and ascending, got "
                                   f"{self.blends}")


@dataclass(frozen=True)
class StopRamp:
    """Result of :func:`stop_along_path`.

    success: ``samples`` end at rest within Franka's limits; status: ``ramp <T> s``, ``the
    motion ends within <T> s`` (the samples are the rest of the motion, unchanged) or ``no
    ramp within the limits: <the last check's violation>``; samples: (k, 7) [rad] the commands
    from the cut on, the last one to be held (None without success); blend: [s] the ramp's
    duration T (None when the motion is kept); check: the 1 kHz check of the ramp after the
    commands sent (None when the motion is kept: it was checked when it was timed)."""

    success: bool
    status: str
    samples: np.ndarray | None = None
    blend: float | None = None
    check: LimitCheck | None = None


def _scaled_time(blend: float, period: float) -> np.ndarray:
    """σ(τ_j) / period at τ_j = j * period, j = 1..round(blend / period): the trajectory's
    time covered since the cut [periods], ending at blend / (2 period)."""
    n = max(1, round(blend / period))
    x = np.arange(1, n + 1) / n
    # σ(τ) = τ - T B(x), B(x) = ∫₀ˣ b = 2.5x⁴ - 3x⁵ + x⁶ (B(1) = 1/2).
    return n * (x - (2.5 * x**4 - 3.0 * x**5 + x**6))


def _ramp(sent: np.ndarray, remaining: np.ndarray, blend: float, period: float) -> np.ndarray:
    """The commands from the cut on: the path of ``sent[-1]``, ``remaining`` interpolated at
    the scaled time of a ``blend`` [s] stop."""
    u = _scaled_time(blend, period)  # in samples after sent[-1]
    reach = min(len(remaining), math.ceil(u[-1]) + _HISTORY)
    knots = np.vstack([sent[-_HISTORY:], remaining[:reach]])
    index = np.arange(len(knots)) - (min(len(sent), _HISTORY) - 1)  # sent[-1] at index 0
    if len(knots) < 4:  # too few for a not-a-knot cubic: linear
        return np.column_stack([np.interp(u, index, knots[:, j]) for j in range(knots.shape[1])])
    return CubicSpline(index, knots, bc_type="not-a-knot")(u)


def stop_along_path(sent, remaining, period: float = 1e-3,
                    config: StopRampConfig | None = None,
                    limits: FrankaLimits | None = None) -> StopRamp:
    """The quickest checked stop of a streamed motion from a cut on.

    sent: (m >= 1, 7) [rad] the commands before the cut, oldest first (the last three count:
    the check's history); remaining: (r >= 1, 7) [rad] the motion's samples from the cut on,
    every ``period`` [s], its last the rest it was timed to end at. Returns the commands to
    stream instead of ``remaining`` (:class:`StopRamp`): the shortest blend of ``config``
    whose commands, after ``sent``, pass :func:`check_command_stream` at ``period`` against
    ``limits`` (Panda's if None), ending at rest; ``remaining`` itself where it is no longer
    than that blend; no samples (success False) when every blend fails the check.
    MotionInputError for malformed arrays."""
    config = StopRampConfig() if config is None else config
    limits = FrankaLimits.panda() if limits is None else limits
    sent, remaining = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (sent, remaining))
    n = limits.n_joints
    if sent.shape[1:] != (n,) or remaining.shape[1:] != (n,) or not len(sent) or \
            not len(remaining) or period <= 0:
        raise MotionInputError(f"stop_along_path: sent and remaining must be (m >= 1, {n}) and "
                               f"period > 0, got {sent.shape}, {remaining.shape}, {period}")
    check = None
    for blend in config.blends:
        if len(remaining) <= round(blend / period):
            return StopRamp(True, f"the motion ends within {blend:g} s", remaining.copy())
        samples = _ramp(sent, remaining, blend, period)
        check = check_command_stream(np.arange(len(samples)) * period, samples, limits,
                                     q_prev=sent[-_HISTORY:], dt=period)
        if check.success:
            return StopRamp(True, f"ramp {blend:g} s", samples, blend, check)
        _LOG.debug("stop ramp of %g s: %s", blend, check.status)
    return StopRamp(False, f"no ramp within the limits: {check.status}", check=check)
