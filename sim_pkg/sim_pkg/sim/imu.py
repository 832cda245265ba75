"""The IMU (no ROS): orientation, angular velocity and specific force of the true plant state,
with white noise and random-walk biases, in the REP-103 frames its message carries.

Per step k: orientation = the attitude with each ZYX Euler angle + sigma_att n (base_link FLU in
map ENU); gyro = omega + b_g + sigma_g n; accelerometer = f + b_a + sigma_a n, where f is the
specific force (``plant.specific_force``: +g up at hover, 0 in free fall), both in base_link
FLU; b_k = b_k-1 + sigma_walk sqrt(dt) n_k, b_0 = 0. Noise from
np.random.default_rng((seed, vehicle, stream)), drawn once per step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core_pkg.model import frames
from core_pkg.model.state import EULER, RATES

SEED_STREAM = 3


@dataclass(frozen=True)
class ImuNoise:
    """White noise sigmas and bias random-walk sigmas [unit / sqrt(s)]; defaults: perfect."""

    accel_noise: float = 0.0          # [m/s^2]
    gyro_noise: float = 0.0           # [rad/s]
    attitude_noise: float = 0.0       # [rad]
    accel_bias_walk: float = 0.0      # [m/s^2 / sqrt(s)]
    gyro_bias_walk: float = 0.0       # [rad/s / sqrt(s)]

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'imu {name} must be finite and >= 0, got {value}')


@dataclass(frozen=True)
class ImuReading:
    """One IMU sample in base_link (FLU), orientation of base_link in map (ENU)."""

    orientation: np.ndarray           # (x, y, z, w)
    angular_velocity: np.ndarray      # [rad/s]
    linear_acceleration: np.ndarray   # specific force [m/s^2]


class ImuSensor:
    """``measure(k, x, f_frd)`` once per step k = 0, 1, ... (again for the same k: the same
    reading)."""

    def __init__(self, noise: ImuNoise, dt: float, seed: int = 0, vehicle: int = 0) -> None:
        self.noise = noise
        self.walk = np.array([noise.accel_bias_walk] * 3 + [noise.gyro_bias_walk] * 3) \
            * math.sqrt(dt)
        self.white = np.array([noise.accel_noise] * 3 + [noise.gyro_noise] * 3
                              + [noise.attitude_noise] * 3)
        self.rng = np.random.default_rng((seed, vehicle, SEED_STREAM))
        self.bias = np.zeros(6)                     # accel, gyro (FLU)
        self.last: tuple[int, ImuReading] | None = None

    def measure(self, k: int, x: np.ndarray, specific_force_frd: np.ndarray) -> ImuReading:
        if self.last is not None and self.last[0] == k:
            return self.last[1]
        reading = self.reading(self.draw(k), x, specific_force_frd)
        self.last = (k, reading)
        return reading

    def draw(self, k: int) -> np.ndarray:
        """Step k's noise draws (15), the bias walked by them: what every step must take in
        order, whether or not its reading is wanted (the headless runner reads one only when
        the odometry is lost)."""
        draws = self.rng.standard_normal(15)
        if k > 0:
            self.bias = self.bias + self.walk * draws[:6]
        return draws

    def reading(self, draws: np.ndarray, x: np.ndarray,
                specific_force_frd: np.ndarray) -> ImuReading:
        """The reading of state x and the specific force with `draws` (``draw``) and the bias
        as they were then."""
        white = self.white * draws[6:]
        euler = np.asarray(x[EULER], dtype=float) + white[6:]
        return ImuReading(
            frames.euler_ned_frd_to_quaternion_enu_flu(*euler),
            frames.frd_to_flu(x[RATES]) + self.bias[3:] + white[3:6],
            frames.frd_to_flu(specific_force_frd) + self.bias[:3] + white[:3])
