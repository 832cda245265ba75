"""Noise of the obstacle cloud: range noise along each ray, missing returns and stray points.

For a return p sensed from the origin o (map, ENU, m) at range r = |p - o| along u = (p - o) / r:
- dropout: the return is missing with probability ``dropout``;
- outlier: a kept return is replaced, with probability ``outlier_fraction``, by a point drawn
  uniformly in the ball of radius r_det about o (a stray return: dust, a reflection);
- range noise: every other return moves along its ray to o + max(r + sigma n, 0) u, n ~ N(0, 1)
  (the Gaussian range error of a LiDAR or a depth camera's depth, Gazebo's ray-sensor model).
The noise of a cloud is a function of (seed, vehicle, step) only: ``np.random.default_rng((seed,
vehicle, SEED_STREAM, step))``, the draws made in a fixed order for all returns whatever the
parameters (the seed is ``disturbance_seed``, shared with the wind, odometry and IMU streams
1-3; the cloud's stream is 4).
Pure numpy (no rclpy).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SEED_STREAM = 4     # the cloud's stream in np.random.default_rng((seed, vehicle, stream, step))


@dataclass(frozen=True)
class CloudNoise:
    """``range_sigma`` [m] >= 0, ``dropout`` and ``outlier_fraction`` probabilities in [0, 1],
    ``seed`` >= 0. All zero: no noise, the cloud is returned unchanged."""

    range_sigma: float = 0.0
    dropout: float = 0.0
    outlier_fraction: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.range_sigma >= 0.0 and 0.0 <= self.dropout <= 1.0
                and 0.0 <= self.outlier_fraction <= 1.0 and self.seed >= 0):
            raise ValueError(f'bad cloud noise {self}: need range_sigma >= 0, dropout and '
                             'outlier_fraction in [0, 1], seed >= 0')

    @property
    def active(self) -> bool:
        return bool(self.range_sigma or self.dropout or self.outlier_fraction)

    def apply(self, points: np.ndarray, origin: np.ndarray, r_det: float, step: int,
              vehicle: int = 0) -> np.ndarray:
        """The noisy cloud (K', 3) [m, map] of the exact returns ``points`` (K, 3) sensed from
        ``origin`` (3,) at simulator step ``step`` by vehicle ``vehicle``."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not self.active or not len(pts):
            return pts
        n = len(pts)
        rng = np.random.default_rng((self.seed, int(vehicle), SEED_STREAM, int(step)))
        keep = rng.random(n) >= self.dropout
        gauss = rng.standard_normal(n)
        outlier = rng.random(n) < self.outlier_fraction
        stray_dir = rng.standard_normal((n, 3))
        stray_radius = r_det * np.cbrt(rng.random(n))
        rel = pts - origin
        r = np.linalg.norm(rel, axis=1)
        unit = np.divide(rel, r[:, None], out=np.zeros_like(rel), where=r[:, None] > 0.0)
        noisy = origin + np.maximum(r + self.range_sigma * gauss, 0.0)[:, None] * unit
        stray = origin + (stray_radius / np.linalg.norm(stray_dir, axis=1))[:, None] * stray_dir
        return np.where(outlier[:, None], stray, noisy)[keep]
