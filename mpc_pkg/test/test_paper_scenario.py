"""The paper's Section 4.2 world without ROS (nmpc_scenarios.paper_flight): the smoothed
reference is collision-free in the world's true geometry, and the NMPC flies it with the model
in the loop, on both solver paths."""
import numpy as np
import pytest

import nmpc_scenarios as sc
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig
from core_pkg.model import frames
from core_pkg.model.state import POSITION, RATES, VELOCITY

LIMITS = NmpcConfig()


@pytest.fixture(scope='module')
def flight():
    return sc.paper_flight()


def test_smoothed_paper_obstacles_reference_is_collision_free(flight):
    path = flight.timed.path
    samples = path.position(np.arange(0.0, path.length, 0.02))
    clearance = flight.world.signed_distance(samples)          # exact solids, not the voxels
    # the smoothing is checked on the map inflated by d_safe at 0.25 m: the true clearance can
    # fall short of d_safe by at most a voxel diagonal
    assert clearance.min() >= LIMITS.d_safe - np.sqrt(3) * 0.25
    assert clearance.min() > 0.0
    np.testing.assert_allclose(samples[0], flight.world.start, atol=1e-9)
    np.testing.assert_allclose(path.position(np.array([path.length]))[0], flight.world.goal,
                               atol=1e-9)
    assert flight.timed.v.max() <= 2.0 + 1e-9                    # the cruise speed, < v_max


def test_nmpc_flies_paper_obstacles_to_the_goal(nmpc_config, flight):
    scenario = sc.paper_obstacles_scenario()
    log = sc.run_closed_loop(NmpcController(nmpc_config).solve, scenario)
    p_enu = frames.ned_to_enu(log.x[:, POSITION])
    assert np.linalg.norm(p_enu[-1] - flight.world.goal) < 0.3
    # true clearance of the simulated trajectory: the OCP keeps d_safe from surface points
    # 0.25 m apart, so the true surface can be nearer by a few cm only; and every bound at every
    # step
    assert flight.world.signed_distance(p_enu).min() >= LIMITS.d_safe - 0.05
    assert np.all(np.abs(log.du) <= LIMITS.du_max + 1e-6)
    assert np.all(np.abs(log.x[:, VELOCITY]) <= LIMITS.v_max + 1e-6)
    assert np.all(np.abs(log.x[:, RATES]) <= LIMITS.omega_max + 1e-6)
    assert np.all(np.abs(log.tracking_error) <= LIMITS.tracking_error_max + 1e-6)
