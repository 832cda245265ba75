"""The obstacle sensor's, the cloud noise's and the world events' parameters of ``quadrotor_sim``
(part of ``SimParameters``), and the rclpy-free objects they make: ``sensor_from_params``.

Frames: sensor pose in base_link (REP-103 FLU) [m, rad]; world events in map (ENU) [m]. Fields
of view in degrees (as datasheets give them), converted to radians here, once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from core_pkg.schema import param
from sim_pkg.sim.sensors.cloud_noise import CloudNoise
from sim_pkg.sim.sensors.range_sensor import SENSOR_MODELS, RangeSensor, SensorConfig
from sim_pkg.sim.worlds.events import world_event_errors


@dataclass(frozen=True)
class SensorParameters:
    """The sensor model, its pose and pattern, the cloud noise, the map and the world events
    (``r_det``, ``obstacles_rate`` and ``obstacles_spacing`` are ``SimParameters``')."""

    sensor_model: str = param('surface', "surface: every obstacle surface point within r_det "
                              "(the paper's, through walls); lidar: a spinning LiDAR; "
                              'depth_camera: a forward pinhole depth camera; the last two cast '
                              'rays and return the first surface along each', choices=SENSOR_MODELS)
    sensor_offset: tuple = param((0.0, 0.0, 0.0), 'sensor origin in base_link (FLU)', 'm',
                                 size=3)
    sensor_rpy: tuple = param((0.0, 0.0, 0.0), 'sensor orientation in base_link: roll, pitch, '
                              'yaw (R = Rz Ry Rx); the sensor looks along its x', 'rad', size=3)
    lidar_channels: int = param(16, 'lidar: rings, evenly spread over lidar_vertical_fov',
                                low=1)
    lidar_vertical_fov: float = param(30.0, 'lidar: vertical field of view, centred on the '
                                      "sensor's xy plane", 'deg', low=0.0, high=180.0)
    lidar_horizontal_samples: int = param(900, 'lidar: rays per ring over 360 deg', low=1)
    depth_camera_hfov: float = param(87.0, 'depth_camera: horizontal field of view', 'deg',
                                     low=0.0, low_open=True, high=179.0)
    depth_camera_vfov: float = param(58.0, 'depth_camera: vertical field of view', 'deg',
                                     low=0.0, low_open=True, high=179.0)
    depth_camera_width: int = param(160, 'depth_camera: pixels (rays) per row', low=1)
    depth_camera_height: int = param(120, 'depth_camera: rows', low=1)
    cloud_range_noise: float = param(0.0, 'standard deviation of the range error along each '
                                     'ray from the sensor origin', 'm', low=0.0)
    cloud_dropout: float = param(0.0, 'probability that a return is missing', low=0.0, high=1.0)
    cloud_outlier_fraction: float = param(0.0, 'probability that a return is replaced by a '
                                          'random point within r_det of the sensor', low=0.0,
                                          high=1.0)
    publish_map: bool = param(True, 'publish the whole map once on map_cloud; false: no map '
                              '(sim_status.map_count 0), the stack flies on the sensor alone')
    world_events: tuple = param((), 'obstacles that move: time [s], obstacle index, dx, dy, dz '
                                '[m, map], 5 values per event; at the first step at or after '
                                'the time the obstacle is translated', element=float)

    @staticmethod
    def sensor_errors(values: dict) -> list[str]:
        return world_event_errors(tuple(values['world_events']))


def sensor_from_params(p, ground: bool) -> RangeSensor:
    """The RangeSensor of a parameter set (``SimParameters``); ``ground``: the ground z = 0 is
    an obstacle the ray-cast models see."""
    return RangeSensor(sensor_config(p, ground), cloud_noise(p))


def sensor_config(p, ground: bool) -> SensorConfig:
    return SensorConfig(
        model=p.sensor_model, r_det=p.r_det, spacing=p.obstacles_spacing, ground=ground,
        offset=tuple(p.sensor_offset), rpy=tuple(p.sensor_rpy),
        lidar_channels=p.lidar_channels, lidar_vertical_fov=math.radians(p.lidar_vertical_fov),
        lidar_horizontal_samples=p.lidar_horizontal_samples,
        camera_fov=(math.radians(p.depth_camera_hfov), math.radians(p.depth_camera_vfov)),
        camera_size=(p.depth_camera_width, p.depth_camera_height))


def cloud_noise(p) -> CloudNoise:
    return CloudNoise(p.cloud_range_noise, p.cloud_dropout, p.cloud_outlier_fraction,
                      p.disturbance_seed)
