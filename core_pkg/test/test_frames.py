"""REP-103 (ENU/FLU) <-> model (NED/FRD) conversions."""
import math

import numpy as np
import pytest

from core_pkg.model import frames


def test_enu_up_is_ned_minus_z_and_axes_swap():
    assert frames.enu_to_ned([0, 0, 1]) == pytest.approx([0, 0, -1])
    assert frames.enu_to_ned([1, 0, 0]) == pytest.approx([0, 1, 0])    # east
    assert frames.enu_to_ned([0, 1, 0]) == pytest.approx([1, 0, 0])    # north
    assert frames.flu_to_frd([0, 1, 0]) == pytest.approx([0, -1, 0])   # left is -right
    assert frames.flu_to_frd([0, 0, 1]) == pytest.approx([0, 0, -1])   # up is -down


def test_vector_round_trips():
    v = np.random.default_rng(0).normal(size=(50, 3))
    assert frames.ned_to_enu(frames.enu_to_ned(v)) == pytest.approx(v)
    assert frames.frd_to_flu(frames.flu_to_frd(v)) == pytest.approx(v)


def test_heading_conventions():
    # Level, facing north in NED (psi = 0) is ENU yaw +90 deg.
    q = frames.euler_ned_frd_to_quaternion_enu_flu(0.0, 0.0, 0.0)
    assert q == pytest.approx([0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    # ENU yaw 0 (east) is NED psi = +90 deg.
    phi, theta, psi = frames.quaternion_enu_flu_to_euler_ned_frd(frames.enu_yaw_to_quaternion(0.0))
    assert (phi, theta, psi) == pytest.approx((0.0, 0.0, math.pi / 2))


def test_roll_right_is_negative_flu_roll():
    """A positive FRD roll (right side down) is a negative rotation about FLU x."""
    q = frames.euler_ned_frd_to_quaternion_enu_flu(0.3, 0.0, math.pi / 2)   # facing east
    r = frames.quaternion_to_matrix(q)
    body_left_in_enu = r @ np.array([0.0, 1.0, 0.0])
    assert body_left_in_enu[2] > 0.0     # left side goes up


def test_attitude_round_trip_random():
    rng = np.random.default_rng(1)
    for _ in range(500):
        e = (rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi))
        q = frames.euler_ned_frd_to_quaternion_enu_flu(*e)
        assert np.linalg.norm(q) == pytest.approx(1.0)
        assert frames.quaternion_enu_flu_to_euler_ned_frd(q) == pytest.approx(e, abs=1e-9)


def test_state_round_trip_and_odometry_semantics():
    rng = np.random.default_rng(2)
    for _ in range(100):
        x = rng.normal(size=12)
        x[6], x[7], x[8] = rng.uniform(-3, 3), rng.uniform(-1.4, 1.4), rng.uniform(-3, 3)
        pos, q, lin, ang = frames.model_state_to_ros(x)
        assert frames.ros_to_model_state(pos, q, lin, ang) == pytest.approx(x, abs=1e-9)
        # World velocity from the odometry (R(q) v_flu, ENU) equals the model's R^T v, in ENU.
        r_ned_frd = frames.euler_zyx_to_matrix(*x[6:9])
        assert frames.quaternion_to_matrix(q) @ lin == pytest.approx(
            frames.ned_to_enu(r_ned_frd @ x[3:6]))


def test_matrix_quaternion_branches():
    for axis in np.eye(3):
        for angle in (0.1, 3.0, math.pi):
            q = np.append(axis * math.sin(angle / 2), math.cos(angle / 2))
            r = frames.quaternion_to_matrix(q)
            assert frames.quaternion_to_matrix(frames.matrix_to_quaternion(r)) == pytest.approx(r)
