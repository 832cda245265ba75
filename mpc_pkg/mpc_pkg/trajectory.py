"""The timed reference the NMPC flies, sampled for stacks with their own controller
(``reference_trajectory``, trajectory_msgs/MultiDOFJointTrajectory), without ROS.

The samples are the ``TimedPath`` the controller tracks: positions on the smoothed curve
(straight pieces and the quadratic Bézier corners of Eq. (1)), velocities along its tangent at
the profile's speed, accelerations by central differences of those samples (one-sided at the
ends: the curve is sampled in chords, so a finer difference sees only the chords' kinks).
Nominal timing: the ``PathFollower`` waits when the vehicle lags, the trajectory does not.
Map (ENU) frame, m, s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpc_pkg.reference import TimedPath

@dataclass(frozen=True)
class SampledReference:
    """(n,) times from the start [s] and (n, 3) positions, velocities, accelerations (map)."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


def at_rest(point: np.ndarray) -> SampledReference:
    """A hold: one sample at `point` (map, m), at rest."""
    zero = np.zeros((1, 3))
    return SampledReference(np.zeros(1), np.asarray(point, dtype=float).reshape(1, 3), zero,
                            zero)


def sample_reference(timed: TimedPath, dt: float, max_points: int = 1000) -> SampledReference:
    """Samples every `dt` [s] (coarser when the path would need more than `max_points`), the
    end of the path included; a path of one point (a hold) is that point at rest."""
    if timed.path.length < 1e-6:
        return at_rest(timed.path.points[-1])
    duration = timed.duration
    step = max(dt, duration / max(max_points - 1, 1))
    times = np.arange(0.0, duration, step) if duration > 0 else np.zeros(0)
    times = np.append(times, duration)
    positions, velocities = timed.sample(times)
    accelerations = np.zeros_like(velocities)
    if len(times) > 1:
        accelerations = np.gradient(velocities, times, axis=0)
    return SampledReference(times, positions, velocities, accelerations)
