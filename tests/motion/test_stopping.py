"""A stop of a streamed motion along its own path (``motion.stopping``): the commands stay on
the path's samples, pass Franka's limits at 1 kHz after the commands already sent, and end at
rest; the shortest blend that passes is used; a motion that ends sooner is kept; no ramp is
a result, not a jump."""

from __future__ import annotations

import numpy as np
import pytest
from on_path import distance_to_polyline  # tests/on_path.py (tests/ is on sys.path)

from cell.panda import PANDA_READY_Q
from motion import MotionInputError, check_command_stream, time_joint_path
from motion.limits import FrankaLimits
from motion.stopping import StopRampConfig, stop_along_path

DT = 1e-3


def _samples(dq) -> np.ndarray:
    q0 = np.array(PANDA_READY_Q)
    timed = time_joint_path(np.array([q0, q0 + np.asarray(dq, float)]))
    assert timed.success, timed.status
    return timed.trajectory.sample(DT)[1]


@pytest.mark.parametrize("dq", [[1.0, 0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0, 0],
                                [0.6, -0.5, 0.4, 0.5, 0.6, 0.8, 1.0]])
@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.8])
def test_the_ramp_stays_on_the_path_within_the_limits_and_ends_at_rest(dq, fraction):
    Q = _samples(dq)
    cut = int(fraction * len(Q))
    ramp = stop_along_path(Q[:cut], Q[cut:], DT)
    assert ramp.success and ramp.status == f"ramp {ramp.blend:g} s", ramp.status
    assert len(ramp.samples) == round(ramp.blend / DT)
    streamed = np.vstack([Q[:cut], ramp.samples])  # then held: the check counts the stop
    check = check_command_stream(np.arange(len(streamed)) * DT, streamed)
    assert check.success, check.status
    assert distance_to_polyline(ramp.samples, Q[cut - 1:]).max() < 1e-6
    # Slower than the motion from the cut on, never back: along the path, forwards.
    progress = np.linalg.norm(ramp.samples - Q[cut - 1], axis=1)
    assert np.all(np.diff(progress) >= -1e-12)
    assert np.abs(np.diff(ramp.samples[-2:], axis=0)).max() / DT < 1e-4  # at rest [rad/s]
    shorter = [b for b in StopRampConfig().blends if b < ramp.blend]
    for blend in shorter:  # the shortest that passes was taken
        assert not stop_along_path(Q[:cut], Q[cut:], DT, StopRampConfig((blend,))).success


def test_a_motion_that_ends_within_the_shortest_blend_is_kept():
    Q = _samples([1.0, 0, 0, 0, 0, 0, 0])
    cut = len(Q) - 150
    kept = stop_along_path(Q[:cut], Q[cut:], DT)
    assert kept.success and kept.blend is None and kept.status == "the motion ends within 0.2 s"
    np.testing.assert_array_equal(kept.samples, Q[cut:])


def test_no_ramp_within_the_limits_is_a_result_without_samples():
    Q = _samples([1.0, 0, 0, 0, 0, 0, 0])
    cut = len(Q) // 2
    slow = FrankaLimits.panda().scaled(acceleration=0.05)
    none = stop_along_path(Q[:cut], Q[cut:], DT, StopRampConfig((0.2, 0.4)), slow)
    assert not none.success and none.samples is None
    assert none.status.startswith("no ramp within the limits: acceleration_limit")


def test_malformed_inputs_are_refused():
    Q = _samples([1.0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(MotionInputError, match="sent and remaining"):
        stop_along_path(Q[:0], Q, DT)
    with pytest.raises(MotionInputError):
        stop_along_path(Q[:10, :6], Q[10:, :6], DT)
    with pytest.raises(MotionInputError, match="ascending"):
        StopRampConfig((0.4, 0.2))
