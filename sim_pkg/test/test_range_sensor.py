"""The sensor on the vehicle: exact channel angles and fields of view, the pose follows a tilted
attitude and the mounting, the surface model is today's query bit for bit, parameters map."""
import math

import numpy as np
import pytest

from core_pkg.model import frames
from core_pkg import schema as sch
from sim_pkg.sim.sensor_params import sensor_from_params
from sim_pkg.sim.sensors.range_sensor import RangeSensor, SensorConfig
from sim_pkg.sim.sensors.scan_pattern import depth_camera_directions, lidar_directions
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.worlds import Box, World, load_world


def state(position, quaternion=(0.0, 0.0, 0.0, 1.0)):
    """Model state at `position` [m, map] with base_link's orientation `quaternion` in map."""
    return frames.ros_to_model_state(np.asarray(position, float), np.asarray(quaternion, float),
                                     np.zeros(3), np.zeros(3))


def axis_angle(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.array([*(math.sin(angle / 2) * axis), math.cos(angle / 2)])


def empty(ground_only=True):
    return World('e', [-100.0] * 3, [100.0] * 3)


def test_lidar_channels_and_azimuths_are_exact():
    d = lidar_directions(16, math.radians(30.0), 900)
    assert d.shape == (16 * 900, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
    elevation = np.degrees(np.arcsin(d[:, 2])).reshape(16, 900)
    assert np.allclose(elevation, (-15.0 + 2.0 * np.arange(16))[:, None], atol=1e-12)
    azimuth = np.arctan2(d[:, 1], d[:, 0]).reshape(16, 900) % (2 * math.pi)
    assert np.allclose(azimuth, 2 * math.pi * np.arange(900) / 900, atol=1e-12)
    assert np.allclose(lidar_directions(1, 0.5, 4), [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]],
                       atol=1e-15)


def test_depth_camera_pixels_span_the_field_of_view_exactly():
    w, h, fh, fv = 160, 120, math.radians(87.0), math.radians(58.0)
    d = depth_camera_directions(fh, fv, w, h)
    assert d.shape == (w * h, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
    img = d.reshape(h, w, 3)
    # pixel centres on the plane x = 1: the outer ones half a pixel inside the edges
    tan_y = img[..., 1] / img[..., 0]
    tan_z = img[..., 2] / img[..., 0]
    assert tan_y[0, 0] == pytest.approx(math.tan(fh / 2) * (1 - 1 / w), abs=1e-12)   # left
    assert tan_y[0, -1] == pytest.approx(-math.tan(fh / 2) * (1 - 1 / w), abs=1e-12)
    assert tan_z[0, 0] == pytest.approx(math.tan(fv / 2) * (1 - 1 / h), abs=1e-12)   # top
    assert tan_z[-1, 0] == pytest.approx(-math.tan(fv / 2) * (1 - 1 / h), abs=1e-12)
    assert np.allclose(np.diff(tan_y, axis=1), -2 * math.tan(fh / 2) / w)          # even pitch


def test_depth_camera_sees_exactly_its_frustum_of_a_wall():
    wall = Box((5.1, 0.0, 0.0), (0.2, 40.0, 40.0))     # face x = 5 in front, 5 m away
    w = World('wall', [-50.0] * 3, [50.0] * 3, (wall,))
    cfg = SensorConfig('depth_camera', r_det=30.0, camera_size=(40, 30))
    scan = RangeSensor(cfg).scan(w, state([0.0, 0.0, 0.0]), 0)
    assert len(scan.points) == 40 * 30 and np.allclose(scan.points[:, 0], 5.0, atol=1e-12)
    assert scan.points[:, 1].max() == pytest.approx(5 * math.tan(math.radians(43.5)) * (1 - 1 / 40))
    assert scan.points[:, 2].min() == pytest.approx(-5 * math.tan(math.radians(29)) * (1 - 1 / 30))
    # turned away (yaw 180 deg): nothing in front of it
    back = RangeSensor(SensorConfig('depth_camera', r_det=30.0, camera_size=(40, 30),
                                    rpy=(0.0, 0.0, math.pi)))
    assert len(back.scan(w, state([0.0, 0.0, 0.0]), 0).points) == 0


def test_sensor_pose_follows_a_tilted_attitude_and_the_mounting():
    # vehicle pitched nose-down 20 deg (about base_link y = left), level ground 3 m below
    q = axis_angle([0, 1, 0], math.radians(20.0))
    one_ray = SensorConfig('depth_camera', r_det=50.0, ground=True, camera_size=(1, 1))
    scan = RangeSensor(one_ray).scan(empty(), state([1.0, 2.0, 3.0], q), 0)
    assert scan.ranges[0] == pytest.approx(3.0 / math.sin(math.radians(20.0)), abs=1e-9)
    assert scan.directions[0] == pytest.approx([math.cos(math.radians(20)), 0,
                                                -math.sin(math.radians(20))], abs=1e-12)
    # mounted 0.2 m forward, 0.1 m up, pitched down 90 deg (looks down), vehicle rolled and yawed
    q = axis_angle([0.3, -0.2, 1.0], 1.1)
    cfg = SensorConfig('depth_camera', r_det=50.0, ground=True, camera_size=(1, 1),
                       offset=(0.2, 0.0, 0.1), rpy=(0.0, math.pi / 2, 0.0))
    sensor = RangeSensor(cfg)
    origin, r_map_sensor = sensor.pose(state([1.0, 2.0, 3.0], q))
    r_map_base = frames.quaternion_to_matrix(q)        # independent of the Euler path
    assert origin == pytest.approx(np.array([1.0, 2.0, 3.0]) + r_map_base @ [0.2, 0.0, 0.1],
                                   abs=1e-12)
    assert r_map_sensor[:, 0] == pytest.approx(-r_map_base[:, 2], abs=1e-12)   # boresight
    scan = sensor.scan(empty(), state([1.0, 2.0, 3.0], q), 0)
    assert scan.origin == pytest.approx(origin)
    assert scan.points[0, 2] == pytest.approx(0.0, abs=1e-9)                     # on the ground
    assert np.linalg.norm(scan.points[0] - origin) == pytest.approx(scan.ranges[0])


def test_lidar_scan_returns_are_on_surfaces_within_r_det():
    w = load_world('forest')
    x = state(w.start + [4.0, 5.0, 0.0], axis_angle([1, 1, 0], 0.2))
    scan = RangeSensor(SensorConfig('lidar', r_det=10.0, ground=True)).scan(w, x, 3)
    assert len(scan.ranges) == 16 * 900 and len(scan.points) == np.isfinite(scan.ranges).sum()
    dist = np.linalg.norm(scan.points - scan.origin, axis=1)
    assert len(scan.points) > 500 and dist.max() <= 10.0 + 1e-9
    on_surface = np.minimum(np.abs(w.signed_distance(scan.points)), np.abs(scan.points[:, 2]))
    assert on_surface.max() < 1e-9


def test_surface_model_is_todays_query_bit_for_bit():
    w = load_world('paper_obstacles')
    x = state([3.0, 2.0, 2.5], axis_angle([1, 0.5, 0.2], 0.4))
    position = frames.ned_to_enu(x[:3])
    scan = RangeSensor(SensorConfig()).scan(w, x, 7)
    assert np.array_equal(scan.points, w.points_within(position, 10.0, 0.25))
    assert np.array_equal(scan.origin, position)


def test_parameters_make_the_sensor():
    p = sch.build(SimParameters, {'sensor_model': 'lidar', 'lidar_vertical_fov': 40.0,
                                  'lidar_channels': 8, 'cloud_dropout': 0.2,
                                  'sensor_offset': [0.1, 0.0, 0.05], 'r_det': 7.0})
    s = sensor_from_params(p, ground=True)
    assert s.config.model == 'lidar' and s.config.ground and s.config.r_det == 7.0
    assert s.config.lidar_vertical_fov == pytest.approx(math.radians(40.0))
    assert s.config.directions.shape == (8 * 900, 3) and s.noise.dropout == 0.2
    default = sensor_from_params(sch.build(SimParameters, {}), ground=True)
    assert default.config.model == 'surface' and not default.noise.active
    for bad, reason in (({'sensor_model': 'radar'}, 'sensor_model must be one of'),
                        ({'cloud_dropout': 1.5}, 'cloud_dropout must be <= 1'),
                        ({'lidar_channels': 0}, 'lidar_channels must be >= 1'),
                        ({'depth_camera_hfov': 180.0}, 'depth_camera_hfov must be <= 179'),
                        ({'world_events': [1.0, 2.0]}, '5 numbers per event'),
                        ({'world_events': [1.0, 0.5, 0, 0, 0]}, 'must be an integer')):
        with pytest.raises(ValueError, match=reason):
            sch.build(SimParameters, bad)
