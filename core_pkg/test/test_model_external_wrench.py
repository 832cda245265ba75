"""The optional external force (world NED) and torque (body FRD) of state_derivative/rk4_step,
against hand-computed accelerations; None stays exactly Eq. (5)."""
import math

import numpy as np
import pytest

from core_pkg.model.quadrotor_model import (QuadrotorParams, casadi_backend, rk4_step,
                                           state_derivative)

P = QuadrotorParams()
HOVER = np.full(4, P.hover_thrust)


def test_none_is_bit_identical_to_eq5():
    rng = np.random.default_rng(7)
    x = rng.normal(size=12)
    u = P.hover_thrust + rng.uniform(-1.0, 1.0, size=4)
    assert np.array_equal(state_derivative(x, u, P, force=None, torque=None),
                          state_derivative(x, u, P))
    assert np.array_equal(rk4_step(x, u, 0.05, P, 10, force=None, torque=None),
                          rk4_step(x, u, 0.05, P, 10))


def test_world_force_at_level_hover_accelerates_by_f_over_m():
    """Level, yaw 0: body FRD = world NED, so v_dot = F / m exactly."""
    f = np.array([0.4, -0.8, 1.6])                  # N, NED
    xdot = state_derivative(np.zeros(12), HOVER, P, force=f)
    assert xdot[3:6] == pytest.approx(f / P.mass, abs=1e-15)
    assert xdot[9:12] == pytest.approx(np.zeros(3), abs=1e-15)


def test_world_force_is_rotated_into_the_body_frame():
    """Yaw 90 deg (nose east): a north force (NED x) is body -y (to the left). Roll right 90 deg
    (body y points down): a down force is body +y."""
    x = np.zeros(12)
    x[8] = math.pi / 2.0
    xdot = state_derivative(x, HOVER, P, force=[0.8, 0.0, 0.0])
    assert xdot[3:6] == pytest.approx([0.0, -1.0, 0.0], abs=1e-12)
    x = np.zeros(12)
    x[6] = math.pi / 2.0                             # roll right 90 deg: body y points down
    base = state_derivative(x, HOVER, P)
    xdot = state_derivative(x, HOVER, P, force=[0.0, 0.0, 0.8])
    assert xdot[3:6] - base[3:6] == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)


def test_body_torque_adds_to_tau_before_inverse_inertia():
    t = np.array([0.01, -0.02, 0.03])               # N m, FRD
    xdot = state_derivative(np.zeros(12), HOVER, P, torque=t)
    assert xdot[9:12] == pytest.approx(t / [P.jx, P.jy, P.jz], abs=1e-15)
    assert xdot[3:6] == pytest.approx(np.zeros(3), abs=1e-15)


def test_constant_force_integrates_to_half_a_t_squared():
    """1 s of a constant 0.8 N east force at hover: 0.5 m east (RK4 exact on a quadratic)."""
    x = np.zeros(12)
    for _ in range(20):
        x = rk4_step(x, HOVER, 0.05, P, 10, force=[0.0, 0.8, 0.0])
    assert x[0:3] == pytest.approx([0.0, 0.5, 0.0], abs=1e-12)


def test_symbolic_external_terms_equal_numeric():
    ca = pytest.importorskip('casadi')
    xs, us = ca.SX.sym('x', 12), ca.SX.sym('u', 4)
    fs, ts = ca.SX.sym('f', 3), ca.SX.sym('t', 3)
    f = ca.Function('f', [xs, us, fs, ts],
                    [state_derivative(xs, us, P, casadi_backend(), force=fs, torque=ts)])
    rng = np.random.default_rng(5)
    for _ in range(10):
        x = rng.normal(size=12)
        x[7] = rng.uniform(-1.2, 1.2)
        u = P.hover_thrust + rng.uniform(-1.0, 1.0, size=4)
        fe, te = rng.normal(size=3), 0.01 * rng.normal(size=3)
        assert np.asarray(f(x, u, fe, te)).ravel() == pytest.approx(
            state_derivative(x, u, P, force=fe, torque=te), abs=1e-12)
