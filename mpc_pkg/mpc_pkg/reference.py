"""Time-parametrised references for the NMPC: the smoothed path, or the paper's spiral.

Positions and velocities are produced in map (ENU) and turned into the model's 12-state
reference (NED/FRD, see core_pkg.model.quadrotor_model) by ``model_reference``, through
core_pkg.model.frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mpc_pkg.bezier import SmoothPath
from core_pkg.model import frames


@dataclass(frozen=True)
class SpeedLimits:
    """Speed profile limits along the path (m/s, m/s^2)."""

    v_cruise: float = 2.0      # wanted speed on straight pieces
    v_max: float = 5.0         # Table 1's velocity bound, never exceeded
    a_max: float = 1.0         # tangential acceleration / braking
    a_lat_max: float = 1.5     # lateral acceleration in corners: v <= sqrt(a_lat / curvature)

    def __post_init__(self) -> None:
        for name in ('v_cruise', 'v_max', 'a_max', 'a_lat_max'):
            if not (getattr(self, name) > 0.0 and math.isfinite(getattr(self, name))):
                raise ValueError(f'{name} must be positive and finite')


class TimedPath:
    """A SmoothPath with a speed profile: starts at v_start, respects the limits, stops at the
    end."""

    def __init__(self, path: SmoothPath, limits: SpeedLimits, v_start: float = 0.0) -> None:
        self.path = path
        v_top = min(limits.v_cruise, limits.v_max)
        kappa = path.curvature()
        with np.errstate(divide='ignore'):
            v_lim = np.minimum(v_top, np.sqrt(limits.a_lat_max / np.maximum(kappa, 1e-12)))
        ds = np.diff(path.s)
        v = v_lim.copy()
        v[0] = min(max(v_start, 0.0), v_top)
        for i in range(len(ds)):                        # acceleration limit, forwards
            v[i + 1] = min(v[i + 1], math.sqrt(v[i] ** 2 + 2.0 * limits.a_max * ds[i]))
        v[-1] = 0.0
        for i in range(len(ds) - 1, -1, -1):            # braking limit, backwards
            v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * limits.a_max * ds[i]))
        self.v = v                                      # speed at each path sample [m/s]
        with np.errstate(divide='ignore', invalid='ignore'):
            dt = np.where(v[1:] + v[:-1] > 0.0, 2.0 * ds / (v[1:] + v[:-1]), 0.0)
        self.t = np.concatenate([[0.0], np.cumsum(dt)])  # time at each sample [s]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def s_at(self, t) -> np.ndarray:
        """Arc length [m] reached at time(s) t [s]; held at the end after the duration."""
        return np.interp(np.asarray(t, dtype=float), self.t, self.path.s)

    def t_at(self, s: float) -> float:
        """Time [s] at which arc length s [m] is reached."""
        return float(np.interp(s, self.path.s, self.t))

    def sample(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (n, 3) at times t [s], in the path's frame."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = self.s_at(t)
        speed = np.interp(s, self.path.s, self.v)
        return self.path.position(s), self.path.tangent(s) * speed[:, None]


def helix(t, center, radius: float, angular_speed: float, climb_rate: float,
          phase: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The paper's Section 4.1 spiral in map (ENU): circle of `radius` [m] about `center`,
    `angular_speed` [rad/s] counter-clockwise seen from above, climbing at `climb_rate` [m/s]."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    a = phase + angular_speed * t
    c = np.asarray(center, dtype=float)
    pos = np.stack([c[0] + radius * np.cos(a), c[1] + radius * np.sin(a),
                    c[2] + climb_rate * t], -1)
    vel = np.stack([-radius * angular_speed * np.sin(a), radius * angular_speed * np.cos(a),
                    np.full_like(a, climb_rate)], -1)
    return pos, vel


def model_reference(positions_enu: np.ndarray, velocities_enu: np.ndarray,
                    yaw_enu: float, tilt: tuple = (0.0, 0.0)) -> np.ndarray:
    """(n, 12) model-frame reference states: attitude (phi, theta) = tilt [rad] (level by
    default; the offset-free NMPC's equilibrium tilt against an estimated force) with heading
    yaw_enu [rad, about map z], velocity rotated into that body frame FRD, zero body rates."""
    _, _, psi = frames.quaternion_enu_flu_to_euler_ned_frd(
        frames.enu_yaw_to_quaternion(yaw_enu))
    phi, theta = float(tilt[0]), float(tilt[1])
    rot_body_from_ned = frames.euler_zyx_to_matrix(phi, theta, psi).T
    p = frames.enu_to_ned(positions_enu)
    v_body = frames.enu_to_ned(velocities_enu) @ rot_body_from_ned.T
    n = len(p)
    return np.hstack([p, v_body, np.tile([phi, theta, psi], (n, 1)), np.zeros((n, 3))])


class PathFollower:
    """Advances the reference time along a TimedPath without letting it run away.

    Each control step the reference time grows by dt, unless the vehicle has fallen more than
    `max_lead` metres (of arc length) behind the reference, in which case it waits: the
    reference never drifts beyond the NMPC's |p - p_ref| bound because of a slow vehicle.
    """

    def __init__(self, timed: TimedPath, dt: float, max_lead: float = 1.5) -> None:
        self.timed = timed
        self.dt = dt
        self.max_lead = max_lead
        self.t_ref = 0.0
        self.s_vehicle = 0.0

    def step(self, position: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
        """Advance one control step; positions and velocities (horizon + 1, 3) of stages
        0..horizon, stage 0 being the reference now."""
        path = self.timed.path
        s_ref = float(self.timed.s_at(self.t_ref))
        self.s_vehicle = path.nearest_s(position, self.s_vehicle - 0.5, s_ref + self.max_lead + 0.5)
        if s_ref - self.s_vehicle <= self.max_lead:
            self.t_ref = min(self.t_ref + self.dt, self.timed.duration)
        return self.timed.sample(self.t_ref + self.dt * np.arange(horizon + 1))

    @property
    def finished(self) -> bool:
        return self.t_ref >= self.timed.duration
