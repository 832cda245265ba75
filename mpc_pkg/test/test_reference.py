"""Speed profile, reference states in the model frames, and the non-runaway path follower."""
import math

import numpy as np
import pytest

from mpc_pkg.bezier import smooth_waypoints
from mpc_pkg.reference import PathFollower, SpeedLimits, TimedPath, helix, model_reference
from core_pkg.model.state import EULER, POSITION, RATES, VELOCITY


def test_speed_profile_respects_limits_and_stops():
    w = np.array([[0, 0, 1], [10, 0, 1], [10, 10, 1], [20, 10, 2.0]])
    limits = SpeedLimits(v_cruise=3.0, v_max=5.0, a_max=1.0, a_lat_max=1.5)
    timed = TimedPath(smooth_waypoints(w), limits)
    t = np.linspace(0, timed.duration, 2000)
    pos, vel = timed.sample(t)
    speed = np.linalg.norm(vel, axis=1)
    assert speed.max() <= 3.0 + 1e-9
    assert speed[0] == pytest.approx(0.0) and speed[-1] == pytest.approx(0.0)
    acc = np.diff(speed) / np.diff(t)
    assert np.max(np.abs(acc)) <= 1.0 * 1.05
    # velocity integrates to the positions (consistency of the time law)
    assert np.max(np.linalg.norm(pos[0] + np.cumsum(vel[:-1] * np.diff(t)[:, None], axis=0)
                                 - pos[1:], axis=1)) < 0.1


def test_model_reference_frames():
    """ENU east at 2 m/s, heading east: NED velocity +y; body FRD forward; level attitude."""
    ref = model_reference(np.array([[1.0, 2.0, 3.0]]), np.array([[2.0, 0.0, 0.0]]), 0.0)[0]
    assert ref[POSITION] == pytest.approx([2.0, 1.0, -3.0])
    assert ref[VELOCITY] == pytest.approx([2.0, 0.0, 0.0])
    assert ref[EULER] == pytest.approx([0.0, 0.0, math.pi / 2])
    assert ref[RATES] == pytest.approx([0.0, 0.0, 0.0])
    # heading north while flying east: the body sees it on its right (+y FRD)
    ref = model_reference(np.array([[0, 0, 0.0]]), np.array([[2.0, 0, 0]]), math.pi / 2)[0]
    assert ref[VELOCITY] == pytest.approx([0.0, 2.0, 0.0])


def test_helix_is_consistent():
    t = np.linspace(0, 10, 1001)
    pos, vel = helix(t, [1, 2, 3], radius=4.0, angular_speed=0.5, climb_rate=0.2)
    assert np.linalg.norm(pos[:, :2] - [1, 2], axis=1) == pytest.approx(np.full(len(t), 4.0))
    assert np.linalg.norm(vel, axis=1) == pytest.approx(np.full(len(t), math.hypot(2.0, 0.2)))
    assert np.gradient(pos, t, axis=0)[1:-1] == pytest.approx(vel[1:-1], abs=1e-3)


def test_follower_waits_for_a_slow_vehicle():
    w = np.array([[0, 0, 1], [30, 0, 1.0]])
    timed = TimedPath(smooth_waypoints(w), SpeedLimits(v_cruise=2.0))
    follower = PathFollower(timed, dt=0.05, max_lead=1.5)
    for _ in range(400):                       # the vehicle never moves
        pos, _ = follower.step(np.array([0.0, 0.0, 1.0]), horizon=25)
    assert float(timed.s_at(follower.t_ref)) <= 1.5 + 0.2
    for k in range(2000):                      # a vehicle that follows perfectly
        here = timed.sample(follower.t_ref)[0][0]
        pos, _ = follower.step(here, horizon=25)
    assert follower.finished
    assert pos[-1] == pytest.approx(w[-1])
