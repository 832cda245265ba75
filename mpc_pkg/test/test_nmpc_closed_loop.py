"""NMPC in closed loop with the model (RK4, 10 substeps), no ROS: bounds at every step, on both
solver paths (conftest.nmpc_config)."""
import numpy as np
import pytest

import nmpc_scenarios as sc
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from core_pkg.model.state import PHI, RATES, THETA, VELOCITY

CONFIG = NmpcConfig()      # the bounds (Table 1, Eq. (10)) every step is checked against


@pytest.fixture(scope='module')
def controller(nmpc_config):
    return NmpcController(nmpc_config)


def assert_bounds_every_step(log, tol=1e-6):
    assert np.all(np.abs(log.du) <= CONFIG.du_max + tol)
    assert np.all(np.abs(log.x[:, VELOCITY]) <= CONFIG.v_max + tol)          # body velocity
    assert np.all(np.abs(log.x[:, RATES]) <= CONFIG.omega_max + tol)     # body rates
    assert np.all(np.abs(log.tracking_error) <= CONFIG.tracking_error_max + tol)
    assert np.all(np.abs(log.x[:, PHI:THETA + 1]) <= CONFIG.euler_max + tol)
    assert np.all(np.isfinite(log.x))


def test_spiral_20s_respects_every_bound_and_settles(controller):
    controller.reset()
    log = sc.run_closed_loop(controller.solve, sc.spiral_scenario(duration=20.0))
    assert len(log.du) == 400
    assert np.all(log.status == NmpcStatus.OK)
    assert_bounds_every_step(log)
    err = np.linalg.norm(log.tracking_error, axis=1)
    last = err[-100:]                                   # the last 5 s
    assert last.max() < 0.3, last.max()
    assert last.max() < 0.5 * err[:100].max()           # the start-up transient has decayed
    assert np.ptp(last) < 0.1                           # steady on the helix, not drifting
    assert abs(log.x[-1, 2] - log.x[0, 2]) > 9.0        # it did climb 10 m


def test_obstacle_course_keeps_distance(controller):
    controller.reset()
    scenario = sc.obstacle_scenario()
    log = sc.run_closed_loop(controller.solve, scenario)
    assert_bounds_every_step(log)
    assert np.all(log.status != NmpcStatus.SOLVER_FAILED_FALLBACK)
    # every state keeps d_safe from the cloud, up to a small tolerance, or the step said so
    close = log.obstacle_distance[1:] < CONFIG.d_safe - 0.02
    assert np.all(log.status[close] == NmpcStatus.SLACK_ACTIVE)
    assert log.obstacle_distance.min() > CONFIG.d_safe - 0.1
    # and it got to the end of the course
    assert np.linalg.norm(log.tracking_error[-1]) < 1.0


def test_reference_through_an_obstacle_point(controller):
    controller.reset()
    ref = sc.polyline_reference([(0.0, 0.0, -2.0), (10.0, 0.0, -2.0)], speed=1.0)
    x0 = ref(np.array([0.0]))[0]
    point = np.array([[5.0, 0.0, -2.0]])                # on the reference line
    scenario = sc.Scenario('through_point', ref, x0, point, duration=12.0)
    log = sc.run_closed_loop(controller.solve, scenario)
    assert np.all(np.abs(log.du) <= CONFIG.du_max + 1e-6)
    assert np.all(log.status != NmpcStatus.SOLVER_FAILED_FALLBACK)
    close = log.obstacle_distance[1:] < CONFIG.d_safe - 0.02
    assert np.all(log.status[close] == NmpcStatus.SLACK_ACTIVE)
    assert log.obstacle_distance.min() > CONFIG.d_safe - 0.1
