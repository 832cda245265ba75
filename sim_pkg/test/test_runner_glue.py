"""The pieces of the simulator node that the headless runner (campaign_pkg) shares with it: the
wire format of the clouds and the odometry as a receiver reads them, the cloud schedule, the
vehicles' starts and initial state, and what each vehicle's sensor reports in a fleet."""
import math

import numpy as np
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

from core_pkg.model import frames
from core_pkg.model.state import EULER, POSITION, VELOCITY
from core_pkg import schema
from core_pkg.ros_io.odometry import odometry_msg, odometry_state, state_of
from core_pkg.ros_io.point_cloud import as_received, cloud_to_xyz, xyz_to_cloud
from sim_pkg.sim.fleet import sensed_clouds, simulator_starts
from sim_pkg.sim.sensor_params import sensor_from_params
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.simulator import QuadrotorSimulator, initial_state
from sim_pkg.sim.worlds import load_world


def test_as_received_is_what_a_receiver_reads_from_the_cloud():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-50.0, 50.0, (500, 3)) + 1e-9       # not float32 values
    pts[7] = [np.nan, 0.0, 0.0]                            # dropped by the reader
    got = as_received(pts)
    np.testing.assert_array_equal(got, cloud_to_xyz(xyz_to_cloud(pts, Header())))
    assert len(got) == 499 and not np.array_equal(got, np.delete(pts, 7, axis=0))
    assert np.max(np.abs(got - np.delete(pts, 7, axis=0))) < 50.0 * 2.0 ** -23


def test_state_of_is_what_a_receiver_reads_from_the_odometry():
    x = np.array([1.0, -2.0, -3.5, 0.1, -0.2, 2.9, 0.5, 0.25, -0.3, 0.02, -0.04, 0.3])
    stamp = Time(sec=3, nanosec=250_000_000)
    want = odometry_state(odometry_msg(x, stamp))
    got = state_of(3_250_000_000, *frames.model_state_to_ros(x))
    assert got.stamp_ns == want.stamp_ns == 3_250_000_000
    for name in ('position', 'quaternion', 'velocity', 'x'):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    assert got.yaw == want.yaw
    np.testing.assert_allclose(got.x, x, atol=1e-12)      # the round trip of the conversion


def test_cloud_due_every_one_over_rate_dt_steps():
    p = SimParameters(obstacles_rate=5.0, dt=0.05)       # every 4 steps, from step 0
    assert [k for k in range(13) if p.cloud_due(k)] == [0, 4, 8, 12]
    assert all(SimParameters(obstacles_rate=40.0).cloud_due(k) for k in range(5))
    assert not any(SimParameters(obstacles_rate=0.0).cloud_due(k) for k in range(5))


def test_starts_and_initial_state():
    world = load_world('paper_obstacles')
    alone = simulator_starts(SimParameters(), world.start)
    assert [(n, s.tolist(), y) for n, s, y in alone] == [('', [0.0, 0.0, 2.0], 0.0)]
    p = schema.build(SimParameters, {'start_from_world': False,
                                     'initial_position': (1.0, 2.0, 3.0), 'initial_yaw': 0.5})
    assert simulator_starts(p, world.start)[0][1].tolist() == [1.0, 2.0, 3.0]
    fleet = schema.build(SimParameters, {'vehicles': ('a', 'b'),
                                         'vehicle_starts': (1.0, 2.0, 3.0, 0.0,
                                                            4.0, 5.0, 6.0, math.pi / 2)})
    got = simulator_starts(fleet, world.start)
    assert [n for n, _s, _y in got] == ['a', 'b'] and got[1][1].tolist() == [4.0, 5.0, 6.0]
    x = initial_state(np.array([4.0, 5.0, 6.0]), math.pi / 2)
    np.testing.assert_allclose(x[POSITION], [5.0, 4.0, -6.0])     # ENU -> NED
    np.testing.assert_allclose(x[EULER], [0.0, 0.0, 0.0], atol=1e-12)  # north = NED yaw 0
    np.testing.assert_array_equal(x[VELOCITY], 0.0)
    sim = QuadrotorSimulator.of(p, world, np.array([1.0, 2.0, 3.0]), 0.0)
    assert sim.dt == p.dt and sim.substeps == p.substeps
    np.testing.assert_allclose(sim.position_enu, [1.0, 2.0, 3.0])


def test_sensed_clouds_alone_and_in_a_fleet():
    world = load_world('paper_obstacles')
    p = SimParameters()
    sensor = sensor_from_params(p, p.ground_is_obstacle)
    sims = [QuadrotorSimulator.of(p, world, np.array(at), 0.0, k)
            for k, at in enumerate(([0.0, 0.0, 2.0], [3.0, 0.0, 2.0]))]
    static, sensed, origin = sensed_clouds(sensor, world, sims[:1], 0, p, 0.5, False)
    np.testing.assert_array_equal(static, sensed)
    np.testing.assert_array_equal(static, world.points_within(sims[0].position_enu, p.r_det,
                                                              p.obstacles_spacing))
    np.testing.assert_allclose(origin, [0.0, 0.0, 2.0])       # sensor_offset 0: the body
    static, sensed, _ = sensed_clouds(sensor, world, sims, 0, p, 0.5, True)
    extra = sensed[len(static):]
    np.testing.assert_array_equal(sensed[:len(static)], static)
    # the other vehicle's body seen from vehicle 0: its nearest point first (2.5, 0, 2), then
    # the six axis points of the 0.5 m sphere about (3, 0, 2)
    np.testing.assert_allclose(extra[0], [2.5, 0.0, 2.0])
    np.testing.assert_allclose(np.linalg.norm(extra - [3.0, 0.0, 2.0], axis=1), 0.5)
    assert len(extra) == 7
