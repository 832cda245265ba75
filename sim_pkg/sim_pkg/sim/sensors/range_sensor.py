"""The obstacle sensor on the vehicle: where it is, which rays it casts, what it returns.

Models (``SensorConfig.model``):
- ``surface``: the paper's idealisation, every obstacle surface point within r_det of the sensor
  origin, through walls (``World.points_within``);
- ``lidar``: a spinning LiDAR, ``scan_pattern.lidar_directions``;
- ``depth_camera``: a pinhole depth camera looking along the sensor's x,
  ``scan_pattern.depth_camera_directions``.
The ray-cast models return the first surface along each ray within r_det (the ground z = 0
too when ``ground``), exactly (``ray_cast.RayCaster``).

Frames: the sensor frame (x boresight, y left, z up) sits at ``offset`` [m] in base_link (FLU),
turned by ``rpy`` [rad] (R_base_sensor = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention);
base_link moves with the vehicle's attitude. The cloud and the origin are in map (ENU).
Pure numpy (no rclpy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from core_pkg.model import frames
from core_pkg.model.state import EULER, POSITION
from sim_pkg.sim.sensors.cloud_noise import CloudNoise
from sim_pkg.sim.sensors.ray_cast import RayCaster
from sim_pkg.sim.sensors.scan_pattern import depth_camera_directions, lidar_directions

SENSOR_MODELS = ('surface', 'lidar', 'depth_camera')


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll): a child frame's axes in its parent (URDF rpy) [rad]."""
    return frames.euler_zyx_to_matrix(roll, pitch, yaw)


def base_to_map(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position of base_link in map [m], R_map_base (3, 3) FLU -> ENU) of a model state (12,
    NED/FRD)."""
    x = np.asarray(state, dtype=float)
    r = frames.ENU_FROM_NED @ frames.euler_zyx_to_matrix(*x[EULER]) @ frames.FLU_FROM_FRD
    return frames.ned_to_enu(x[POSITION]), r


def rotate(v: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (N, 3) rotated by ``r`` (3, 3)."""
    return v @ r.T


@dataclass(frozen=True)
class SensorConfig:
    """What the sensor is; angles in radians, lengths in metres (see the module docstring)."""

    model: str = 'surface'
    r_det: float = 10.0                       # range limit [m]
    spacing: float = 0.25                     # surface model: sample spacing [m]
    ground: bool = False                      # ray-cast models: the ground z = 0 returns
    offset: tuple = (0.0, 0.0, 0.0)           # sensor origin in base_link (FLU) [m]
    rpy: tuple = (0.0, 0.0, 0.0)              # sensor orientation in base_link [rad]
    lidar_channels: int = 16
    lidar_vertical_fov: float = math.radians(30.0)
    lidar_horizontal_samples: int = 900
    camera_fov: tuple = (math.radians(87.0), math.radians(58.0))     # horizontal, vertical
    camera_size: tuple = (160, 120)                                   # width, height [pixels]

    def __post_init__(self) -> None:
        if self.model not in SENSOR_MODELS:
            raise ValueError(f"sensor model must be one of {', '.join(SENSOR_MODELS)}, "
                             f'got {self.model!r}')

    @cached_property
    def directions(self) -> np.ndarray:
        """(N, 3) unit rays in the sensor frame ((0, 3) for the surface model)."""
        if self.model == 'lidar':
            return lidar_directions(self.lidar_channels, self.lidar_vertical_fov,
                                    self.lidar_horizontal_samples)
        if self.model == 'depth_camera':
            return depth_camera_directions(*self.camera_fov, *self.camera_size)
        return np.empty((0, 3))

    @cached_property
    def r_base_sensor(self) -> np.ndarray:
        return rpy_matrix(*self.rpy)


@dataclass(frozen=True)
class Scan:
    """One cloud: ``points`` (K, 3) the returns after noise [m, map], ``origin`` (3,) the sensor
    origin [m, map]; ray-cast models also give every ray: ``directions`` (N, 3) unit in map and
    ``ranges`` (N,) the exact first-surface range [m] before noise, inf = no return within
    r_det (free space up to r_det along it)."""

    points: np.ndarray
    origin: np.ndarray
    directions: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    ranges: np.ndarray = field(default_factory=lambda: np.empty(0))


class RangeSensor:
    """A sensor (``config``) with its cloud noise (``noise``); both may be replaced between
    scans (live parameters). The ray caster is rebuilt when the world's revision changes."""

    def __init__(self, config: SensorConfig, noise: CloudNoise = CloudNoise()) -> None:
        self.config = config
        self.noise = noise
        self._caster: RayCaster | None = None
        self._caster_of: tuple = ()         # (world, its revision, ground) the caster was built for

    def pose(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sensor origin [m, map], R_map_sensor (3, 3)) for a model state (12, NED/FRD)."""
        position, r_map_base = base_to_map(state)
        offset = np.asarray(self.config.offset, dtype=float)
        origin = position + r_map_base @ offset if np.any(offset) else position
        return origin, r_map_base @ self.config.r_base_sensor

    def caster(self, world) -> RayCaster:
        """The ray caster of ``world`` as it is now (rebuilt after a world event)."""
        of = self._caster_of
        if not of or of[0] is not world or of[1:] != (world.revision, self.config.ground):
            self._caster = RayCaster(world, self.config.ground)
            self._caster_of = (world, world.revision, self.config.ground)
        return self._caster

    def scan(self, world, state: np.ndarray, step: int, vehicle: int = 0) -> Scan:
        """The cloud of step ``step`` (the noise's seed) for vehicle ``vehicle`` in ``world``."""
        c = self.config
        origin, r_map_sensor = self.pose(state)
        if c.model == 'surface':
            exact = world.points_within(origin, c.r_det, c.spacing)
            return Scan(self.noise.apply(exact, origin, c.r_det, step, vehicle), origin)
        dirs = rotate(c.directions, r_map_sensor)
        ranges = self.caster(world).cast(origin, dirs, c.r_det)
        hit = np.isfinite(ranges)
        exact = origin + ranges[hit, None] * dirs[hit]
        return Scan(self.noise.apply(exact, origin, c.r_det, step, vehicle), origin, dirs,
                    ranges)
