"""Odometry as a state estimator gives it (no ROS): the true state with white noise and slowly
drifting (random-walk) biases, a latency in steps, a rate and an outage window.

Per step k (model frames, see ``core_pkg.model.state``; the noise is isotropic, so it is the
same in NED/FRD as in ENU/FLU): b_k = b_k-1 + sigma_b sqrt(dt) n_k (b_0 = 0) and the odometry
published at step k measures the true state of step m = max(k - latency, 0) (before step
`latency` the start state, the vehicle rested there), x_m + b_k + sigma n'_k, and carries the
stamp of step m. Groups: position [m], velocity (body) [m/s], attitude (each ZYX Euler angle)
[rad], omega = body rates [rad/s]. Published on steps k with k mod round(1 / (rate dt)) = 0 (rate 0:
every step) outside the outage [outage_start, outage_start + outage_duration) [s]. The noise
of step k comes from np.random.default_rng((seed, vehicle, stream)) drawn once per step: a
deterministic function of the seed and the step.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from core_pkg.model.state import EULER, PHI, POSITION, PSI, RATES, STATE_SIZE, VELOCITY
from sim_pkg.sim.simulator import wrap_angle

SEED_STREAM = 2


@dataclass(frozen=True)
class OdometryNoise:
    """White noise sigmas, bias random-walk sigmas [unit / sqrt(s)] per group, latency
    [steps], rate [Hz] (0 = every step) and the outage [s]. Defaults: perfect odometry."""

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    attitude_noise: float = 0.0
    omega_noise: float = 0.0
    position_bias_walk: float = 0.0
    velocity_bias_walk: float = 0.0
    attitude_bias_walk: float = 0.0
    omega_bias_walk: float = 0.0
    latency: int = 0
    rate: float = 0.0
    outage_start: float = 0.0
    outage_duration: float = 0.0

    def __post_init__(self) -> None:
        for name in ('position_noise', 'velocity_noise', 'attitude_noise', 'omega_noise',
                     'position_bias_walk', 'velocity_bias_walk', 'attitude_bias_walk',
                     'omega_bias_walk', 'rate', 'outage_start', 'outage_duration'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'odometry {name} must be finite and >= 0, got {value}')
        if self.latency < 0:
            raise ValueError(f'odometry latency must be >= 0 steps, got {self.latency}')

    def sigmas(self) -> tuple[np.ndarray, np.ndarray]:
        """(white, bias walk) sigma of each of the 12 state components."""
        def per_state(p, v, a, r):
            out = np.zeros(STATE_SIZE)
            out[POSITION], out[VELOCITY], out[EULER], out[RATES] = p, v, a, r
            return out
        return (per_state(self.position_noise, self.velocity_noise, self.attitude_noise,
                          self.omega_noise),
                per_state(self.position_bias_walk, self.velocity_bias_walk,
                          self.attitude_bias_walk, self.omega_bias_walk))


class OdometrySensor:
    """``measure(k, x, stamp)`` once per step k = 0, 1, ... (again for the same k: the same
    answer): (measured state, stamp of the measured step) or None when nothing is published."""

    def __init__(self, noise: OdometryNoise, dt: float, seed: int = 0, vehicle: int = 0) -> None:
        if noise.rate > 1.0 / dt + 1e-9:
            raise ValueError(f'odometry rate {noise.rate} Hz is above the step rate {1 / dt} Hz')
        self.noise, self.dt = noise, dt
        self.white, walk = noise.sigmas()
        self.walk = walk * math.sqrt(dt)
        self.every = max(1, int(round(1.0 / (noise.rate * dt)))) if noise.rate > 0.0 else 1
        self.rng = np.random.default_rng((seed, vehicle, SEED_STREAM))
        self.bias = np.zeros(STATE_SIZE)
        self.history: deque = deque(maxlen=noise.latency + 1)   # (state, stamp) of past steps
        self.last: tuple[int, object] | None = None

    def published(self, k: int) -> bool:
        """Whether step k publishes odometry (rate and outage)."""
        t = k * self.dt
        n = self.noise
        in_outage = n.outage_duration > 0.0 and n.outage_start <= t < (
            n.outage_start + n.outage_duration)
        return k % self.every == 0 and not in_outage

    def measure(self, k: int, x: np.ndarray, stamp):
        if self.last is not None and self.last[0] == k:
            return self.last[1]
        self.history.append((np.array(x, dtype=float), stamp))
        draws = self.rng.standard_normal(2 * STATE_SIZE)    # the same draws on every step
        if k > 0:
            self.bias = self.bias + self.walk * draws[:STATE_SIZE]
        state, measured_stamp = self.history[0]
        out = None
        if self.published(k):
            z = state + self.bias + self.white * draws[STATE_SIZE:]
            z[PHI], z[PSI] = wrap_angle(z[PHI]), wrap_angle(z[PSI])
            out = (z, measured_stamp)
        self.last = (k, out)
        return out
