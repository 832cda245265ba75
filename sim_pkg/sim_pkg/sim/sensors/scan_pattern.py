"""Ray directions of the simulated range sensors, in the sensor frame.

Sensor frame (like base_link, FLU): x along the boresight (the camera's optical axis, the LiDAR's
azimuth 0), y left, z up. Angles in radians. Every row is a unit vector; all rays of one scan are
taken at one instant (no motion distortion of a spinning LiDAR).
"""
from __future__ import annotations

import math

import numpy as np


def lidar_directions(channels: int, vertical_fov: float, horizontal_samples: int) -> np.ndarray:
    """(channels * horizontal_samples, 3) rays of a spinning LiDAR, channel-major (ray
    c * horizontal_samples + j): channel c at elevation -fov/2 + c fov / (channels - 1) (one
    channel: 0), evenly spaced like a Velodyne VLP-16's 16 rings over +-15 deg; azimuth
    2 pi j / horizontal_samples counter-clockwise from x about z."""
    if channels < 1 or horizontal_samples < 1 or not 0.0 <= vertical_fov <= math.pi:
        raise ValueError('need channels >= 1, horizontal_samples >= 1, 0 <= vertical_fov <= pi')
    elevation = (np.linspace(-0.5 * vertical_fov, 0.5 * vertical_fov, channels)
                 if channels > 1 else np.zeros(1))
    azimuth = 2.0 * math.pi * np.arange(horizontal_samples) / horizontal_samples
    el, az = np.meshgrid(elevation, azimuth, indexing='ij')
    return np.column_stack([(np.cos(el) * np.cos(az)).ravel(), (np.cos(el) * np.sin(az)).ravel(),
                            np.sin(el).ravel()])


def depth_camera_directions(fov_h: float, fov_v: float, width: int, height: int) -> np.ndarray:
    """(height * width, 3) unit rays through the pixel centres of a pinhole camera, row-major
    (ray v * width + u; u to the image's right = -y, v down = -z). The image plane x = 1 spans
    tan(fov_h / 2) and tan(fov_v / 2) to its edges, so the outer pixel edges are the field of
    view exactly (e.g. an Intel RealSense D435's 87 x 58 deg)."""
    if width < 1 or height < 1 or not (0.0 < fov_h < math.pi and 0.0 < fov_v < math.pi):
        raise ValueError('need width, height >= 1 and 0 < fov < pi')
    y = -math.tan(0.5 * fov_h) * ((np.arange(width) + 0.5) / width * 2.0 - 1.0)
    z = -math.tan(0.5 * fov_v) * ((np.arange(height) + 0.5) / height * 2.0 - 1.0)
    zz, yy = np.meshgrid(z, y, indexing='ij')
    rays = np.column_stack([np.ones(zz.size), yy.ravel(), zz.ravel()])
    return rays / np.linalg.norm(rays, axis=1)[:, None]
