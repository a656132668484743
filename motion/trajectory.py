"""The pieces of a timed joint trajectory: a geometric path q(s) (a straight segment or a C2
cubic spline, parameterised by path length s [rad]), a rest-to-rest time law s(t) (TOPPRA's
profile smoothed by a moving average, see ``motion.timing``) and
:class:`TimedTrajectory`, their concatenation, evaluated and sampled at 1 kHz."""

from __future__ import annotations

import math

import numpy as np
from pydrake.trajectories import PiecewisePolynomial
from scipy.interpolate import CubicSpline

__all__ = ["TimeLaw", "Segment", "Spline", "TimedTrajectory"]


class TimeLaw:
    """Moving average over window [s] of TOPPRA's s(t) (breaks t, s, sd; held at 0 before and at
    s_end after): s_f(u) = (S(u) - S(u - window)) / window, S the antiderivative; rest-to-rest
    with zero path acceleration at both ends, duration t_end + window [s]."""

    def __init__(self, t: np.ndarray, s: np.ndarray, sd: np.ndarray, window: float) -> None:
        h = np.diff(t)
        self.t, self.s, self.sd, self.window = t, s, sd, window
        self.a = np.diff(sd) / h
        self.S = np.concatenate([[0.0], np.cumsum(s[:-1] * h + sd[:-1] * h**2 / 2
                                                  + self.a * h**3 / 6)])
        self.s_end = float(s[-1])
        self.duration = float(t[-1] + window)

    def _antiderivative(self, x: np.ndarray) -> np.ndarray:
        x = np.maximum(x, 0.0)
        i = np.clip(np.searchsorted(self.t, x, side="right") - 1, 0, len(self.t) - 2)
        tau = np.minimum(x, self.t[-1]) - self.t[i]
        inside = self.S[i] + tau * (self.s[i] + tau * (self.sd[i] / 2 + tau * self.a[i] / 6))
        return inside + self.s_end * np.maximum(x - self.t[-1], 0.0)

    def value(self, u: np.ndarray) -> np.ndarray:
        """Path parameter s [rad of path length] at times u [s] since the law began."""
        s = (self._antiderivative(u) - self._antiderivative(u - self.window)) / self.window
        s = np.clip(s, 0.0, self.s_end)
        return np.where(u >= self.duration, self.s_end, np.where(u <= 0, 0.0, s))


class Segment:
    """Straight joint-space segment w0 -> w1 by path length s in [0, length] [rad]."""

    def __init__(self, w0: np.ndarray, w1: np.ndarray) -> None:
        self.w0, self.w1 = w0, w1
        self.length = float(np.linalg.norm(w1 - w0))
        self.knots = np.array([0.0, self.length])
        self.lo, self.hi = np.minimum(w0, w1), np.maximum(w0, w1)

    def value(self, s: np.ndarray) -> np.ndarray:
        u = np.clip(s / self.length, 0.0, 1.0)[:, None]  # exactly w0 at u = 0, w1 at u = 1
        return np.clip((1.0 - u) * self.w0 + u * self.w1, self.lo, self.hi)

    def derivative(self, s: np.ndarray, order: int) -> np.ndarray:
        slope = (self.w1 - self.w0) / self.length if order == 1 else np.zeros_like(self.w0)
        return np.broadcast_to(slope, (len(s), len(self.w0)))

    def drake(self) -> PiecewisePolynomial:
        return PiecewisePolynomial.FirstOrderHold(self.knots, np.column_stack([self.w0, self.w1]))


class Spline:
    """C2 cubic spline through waypoints W (m, 7) by chord length s in [0, length] [rad]."""

    def __init__(self, W: np.ndarray, boundary: str) -> None:
        self.knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0),
                                                                     axis=1))])
        self.spline = CubicSpline(self.knots, W, bc_type=boundary)
        self.length, self.q_end = float(self.knots[-1]), W[-1]

    def value(self, s: np.ndarray) -> np.ndarray:
        q = self.spline(np.clip(s, 0.0, self.length))
        q[s >= self.length] = self.q_end
        return q

    def derivative(self, s: np.ndarray, order: int) -> np.ndarray:
        return self.spline(s, order)

    def drake(self) -> PiecewisePolynomial:
        return PiecewisePolynomial.CubicHermite(self.knots, self.spline(self.knots).T,
                                                self.spline(self.knots, 1).T)


class TimedTrajectory:
    """q(t) over consecutive pieces, each a path q(s) and a rest-to-rest time law s(t).

    duration [s]; q_start, q_end (7,) [rad]: exact end points; breaks (pieces + 1,) [s]: times
    at which pieces begin and the last ends ('polyline': the times at the waypoints).
    """

    def __init__(self, pieces: list, q_start: np.ndarray, q_end: np.ndarray) -> None:
        self._pieces = pieces
        self.q_start, self.q_end = q_start.copy(), q_end.copy()
        self.breaks = np.concatenate([[0.0], np.cumsum([law.duration for _, law in pieces])])
        self.duration = float(self.breaks[-1])
        self.checked_period: float | None = None
        """[s] the command period at which the samples passed the 1 kHz check of Franka's
        limits (set by ``motion.timing``); None: not checked, and
        ``station.streaming.CommandStream`` refuses to stream it."""

    def value(self, t) -> np.ndarray:
        """Positions [rad] at times t [s] (scalar -> (7,), array (m,) -> (m, 7)), t clamped to
        [0, duration]."""
        tc = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        q = np.empty((tc.size, self.q_start.size))
        q[:] = self.q_start
        if self._pieces:
            index = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0,
                            len(self._pieces) - 1)
            for i in np.unique(index):
                mask = index == i
                path, law = self._pieces[i]
                q[mask] = path.value(law.value(tc[mask] - self.breaks[i]))
        q[tc >= self.duration] = self.q_end
        q[tc <= 0.0] = self.q_start
        return q[0] if np.ndim(t) == 0 else q

    def sample(self, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
        """Times (n,) [s] every dt [s] from 0 and positions (n, 7) [rad]; the first sample is
        exactly q_start, the last (at or just after duration) exactly q_end."""
        n = max(0, math.ceil(self.duration / dt))
        t = np.arange(n + 1) * dt
        Q = self.value(t)
        Q[0], Q[-1] = self.q_start, self.q_end
        return t, Q
