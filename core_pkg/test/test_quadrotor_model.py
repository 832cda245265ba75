"""Eq. (5) model: hover equilibrium, signs of the Eq. (3) thrust/torque map, symbolic = numeric."""
import math

import numpy as np
import pytest

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import (QuadrotorParams, casadi_backend, rk4_step,
                                     state_derivative)

P = QuadrotorParams()
HOVER = np.full(4, P.hover_thrust)


def fly(thrust, seconds, x0=None, dt=0.05, substeps=10):
    x = np.zeros(12) if x0 is None else np.asarray(x0, dtype=float)
    for _ in range(int(round(seconds / dt))):
        x = rk4_step(x, thrust, dt, P, substeps)
    return x


def test_table1_defaults_and_hover_thrust():
    assert (P.mass, P.gravity, P.jx, P.jy, P.jz, P.arm_length, P.gamma) == (
        0.8, 9.81, 0.0244, 0.0244, 0.0436, 0.162, 2.17e-3)
    assert P.hover_thrust == pytest.approx(0.8 * 9.81 / 4, abs=1e-15)


def test_hover_stays_put_for_10_s():
    x0 = np.zeros(12)
    x0[0:3] = [3.0, -2.0, -5.0]   # NED, 5 m up
    x0[8] = 0.7                   # any yaw
    x = fly(HOVER, 10.0, x0)
    assert np.max(np.abs(x[0:3] - x0[0:3])) < 1e-9
    assert np.max(np.abs(x[3:] - x0[3:])) < 1e-9


def test_mixer_matches_eq3():
    m = P.mixer()
    L, c = P.arm_length, P.gamma
    f = np.array([1.0, 2.0, 3.0, 4.0])
    assert m @ f == pytest.approx([-10.0, L * (-2 + 4), L * (1 - 3), c * (-1 + 2 - 3 + 4)])


def test_more_thrust_climbs_up_in_enu():
    x = fly(HOVER + 0.1, 1.0)
    assert x[2] < -0.1                                   # NED z decreases
    assert frames.ned_to_enu(x[0:3])[2] > 0.1            # ENU z increases
    assert abs(x[0]) < 1e-12 and abs(x[1]) < 1e-12


def test_left_rotor_rolls_right_and_drifts_right():
    """F4 (left, FLU +y) > F2 (right): tau_1 > 0, roll right (phi > 0), drift to body right."""
    x = fly(HOVER + np.array([0.0, -0.01, 0.0, 0.01]), 1.0)
    assert x[6] > 0.0 and abs(x[7]) < 1e-9
    assert x[1] > 0.0                                    # NED east, the right side at psi = 0
    assert frames.ned_to_enu(x[0:3])[0] > 0.0            # ENU x = east


def test_front_rotor_pitches_nose_up_and_drifts_back():
    """F1 (front) > F3 (back): tau_2 > 0, nose up (theta > 0), drift backwards (NED -x)."""
    x = fly(HOVER + np.array([0.01, 0.0, -0.01, 0.0]), 1.0)
    assert x[7] > 0.0 and abs(x[6]) < 1e-9
    assert x[0] < 0.0


def test_rotors_2_and_4_yaw_clockwise_from_above():
    """tau_3 = gamma (-F1 + F2 - F3 + F4) > 0: psi (about NED down) grows, ENU heading falls."""
    x = fly(HOVER + np.array([-0.02, 0.02, -0.02, 0.02]), 1.0)
    assert x[8] > 0.0
    assert abs(x[6]) < 1e-9 and abs(x[7]) < 1e-9
    q = frames.euler_ned_frd_to_quaternion_enu_flu(*x[6:9])
    enu_yaw = 2.0 * math.atan2(q[2], q[3])
    assert enu_yaw < math.pi / 2     # started facing east, 0 rad ENU -> now facing a bit south


def test_coriolis_term_in_body_velocity():
    """With a yaw rate and a body velocity, v_dot contains -omega x v."""
    x = np.zeros(12)
    x[3] = 2.0        # forward at 2 m/s (body)
    x[11] = 0.5       # yawing at 0.5 rad/s
    xdot = state_derivative(x, HOVER, P)
    assert xdot[4] == pytest.approx(-(0.5 * 2.0))   # -(w_z v_x - w_x v_z)


def test_symbolic_model_equals_numeric():
    ca = pytest.importorskip('casadi')
    xs, us = ca.SX.sym('x', 12), ca.SX.sym('u', 4)
    f = ca.Function('f', [xs, us], [state_derivative(xs, us, P, casadi_backend())])
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.normal(size=12)
        x[7] = rng.uniform(-1.2, 1.2)
        u = P.hover_thrust + rng.uniform(-1.96, 1.96, size=4)
        assert np.asarray(f(x, u)).ravel() == pytest.approx(state_derivative(x, u, P), abs=1e-12)


def test_invalid_parameters_are_refused():
    with pytest.raises(ValueError, match='mass'):
        QuadrotorParams(mass=float('nan'))
