"""Issue 18's targets for the offset-free NMPC, in-process: the node's ControlLoop flies the
HLT* plan of paper_obstacles (disturbance_scenarios.fly_paper) on a disturbed plant, judged
from the true state. Compiled solver only (the uncompiled path takes the same steps,
test_nmpc_codegen)."""
import shutil

import numpy as np
import pytest

import disturbance_scenarios as ds
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from mpc_pkg.nmpc_params import NmpcParameters
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import PHI, THETA

LIMITS = NmpcConfig()
TABLE1 = QuadrotorParams()
WIND = ds.CONDITIONS['steady 4 m/s cross wind + drag']
PAYLOAD = ds.CONDITIONS['+20 % payload']


@pytest.fixture(scope='module')
def nmpc(tmp_path_factory):
    if shutil.which('gcc') is None:
        pytest.skip('compiled mode needs gcc')
    return NmpcController(NmpcConfig(cache_dir=str(tmp_path_factory.mktemp('nmpc_cache'))))


@pytest.fixture(scope='module')
def wind_flights(nmpc):
    return {on: ds.fly_paper(WIND, nmpc, estimation=on) for on in (False, True)}


def test_cross_wind_offset_is_removed(wind_flights):
    """sim_pkg's breezy profile: without estimation the wind leaves a standing offset (the
    issue's 1.67 m on its plant); with it: goal within 0.15 m, mean tracking error <= 0.15 m."""
    off, on = wind_flights[False], wind_flights[True]
    assert off.goal_error > 0.5
    assert on.goal_error <= 0.15, on.goal_error
    assert on.tracking_error.mean() <= 0.15, on.tracking_error.mean()
    assert on.clearance.min() >= LIMITS.d_safe - 0.15
    # hovering at the goal, heading north, the estimate is the drag of the plant in the wind,
    # by hand (sim_pkg README, the plant: D = -c_p |a| a - c_r a per body axis, airspeed
    # a = -wind): wind ENU (-2.4, 3.2) = NED/FRD (3.2, -2.4), so D_x = 0.005 * 3.2^2 + 0.155 *
    # 3.2 = 0.547 N and D_y = -(0.005 * 2.4^2 + 0.155 * 2.4) = -0.401 N (NED)
    np.testing.assert_allclose(on.disturbance[-1, :2], (0.547, -0.401), atol=0.03)


def test_payload_sag_is_removed(nmpc):
    """sim_pkg's payload profile, +20 % mass the NMPC does not know of: goal within 0.15 m,
    altitude error <= 0.2 m after the first 3 s; the estimate is the extra weight 0.2 m g
    (down, NED z)."""
    flight = ds.fly_paper(PAYLOAD, nmpc)
    assert flight.goal_error <= 0.15, flight.goal_error
    altitude_error = np.abs(flight.positions[:-1, 2] - flight.log.p_ref[:, 2])
    assert altitude_error[60:].max() <= 0.2, altitude_error[60:].max()
    assert flight.disturbance[-1, 2] == pytest.approx(0.2 * TABLE1.mass * TABLE1.gravity,
                                                      rel=0.05)


def test_nominal_is_unchanged(nmpc):
    """No disturbance: the goal within 0.07 m with the estimator on, as without it."""
    flight = ds.fly_paper(ds.CONDITIONS['nominal'], nmpc)
    assert flight.goal_error <= 0.07
    assert np.abs(flight.disturbance).max() < 0.05
    assert flight.clearance.min() >= LIMITS.d_safe - 0.05


def test_odometry_loss_at_2_m_s_keeps_level_altitude_and_rejoins(nmpc):
    """sim_pkg's odometry outage, 3 s from 6 s into the flight (at 2 m/s): tilt below 30 deg,
    altitude within 0.5 m of where it was lost, the vehicle stops within 3 m, STALE_INPUT from
    odom_timeout on; after the return it re-joins the path and reaches the goal."""
    lost = ds.Condition('outage', values=(('odom_outage_start', 6.0),
                                          ('odom_outage_duration', 3.0)))
    k0, k1 = 119, 180                       # the last odometry before, the first after
    flight = ds.fly_paper(lost, nmpc, duration=ds.paper_plan()[1].timed.duration + 8.0)
    x = flight.log.x_true
    p = flight.positions
    assert np.linalg.norm(x[k0, 3:6]) == pytest.approx(2.0, abs=0.1)
    tilt = np.arccos(np.cos(x[:, PHI]) * np.cos(x[:, THETA]))
    assert np.degrees(tilt[k0:k1 + 1]).max() < 30.0
    assert np.abs(p[k0:k1 + 1, 2] - p[k0, 2]).max() <= 0.5
    assert np.linalg.norm(p[k0:k1 + 1] - p[k0], axis=1).max() < 3.0
    stale = k0 + int(round(NmpcParameters().odom_timeout / 0.05)) + 1
    assert np.all(flight.log.status[stale:k1] == NmpcStatus.STALE_INPUT)
    assert [k for k, text in flight.log.events if 'odometry lost' in text] == [stale]
    assert flight.log.status[-1] == NmpcStatus.GOAL_REACHED
    assert flight.goal_error <= 0.15
    assert flight.clearance.min() >= LIMITS.d_safe - 0.15


def test_field_profile_meets_the_targets(nmpc):
    """sim_pkg's field profile (moderate Dryden turbulence on a 2 m/s cross wind, drag, 30 ms
    motors, +10 % mass, odometry and IMU noise): goal within 0.3 m, true clearance >= d_safe -
    0.15 m and Table 1's bounds on the true state at every step."""
    flight = ds.fly_paper(ds.CONDITIONS['field'], nmpc)
    x = flight.log.x_true
    assert flight.goal_error <= 0.3, flight.goal_error
    assert flight.clearance.min() >= LIMITS.d_safe - 0.15
    assert np.all(np.abs(flight.log.thrust - TABLE1.hover_thrust) <= LIMITS.du_max + 1e-9)
    assert np.all(np.abs(x[:, 3:6]) <= LIMITS.v_max)
    assert np.all(np.abs(x[:, 9:12]) <= LIMITS.omega_max)
    assert np.all(np.abs(x[:, PHI:THETA + 1]) <= LIMITS.euler_max)
    assert np.all(np.abs(flight.positions[:-1] - flight.log.p_ref) <= LIMITS.tracking_error_max)


def test_estimation_off_is_todays_controller(nmpc, monkeypatch):
    """disturbance_estimation off: the NMPC is given no disturbance (Eq. (5) alone, bit for bit
    today's solve, test_disturbance_estimator); switched on live, the estimate goes in."""
    seen = []
    solve = nmpc.solve

    def spy(x, x_ref, obstacles=None, disturbance=None):
        seen.append(disturbance)
        return solve(x, x_ref, obstacles, disturbance)
    monkeypatch.setattr(nmpc, 'solve', spy)
    flight = ds.fly_paper(WIND, nmpc, estimation=False, duration=1.0)
    assert len(seen) == 20 and all(d is None for d in seen)
    assert np.abs(flight.disturbance[-1]).max() > 0.1     # estimated, not used
    seen.clear()
    ds.fly_paper(WIND, nmpc, estimation=False, duration=1.0,
                 before_step=lambda k, loop: loop.set_values(NmpcParameters(
                     disturbance_estimation=k >= 10)))
    assert all(d is None for d in seen[:10]) and all(d is not None for d in seen[10:])
