"""The failsafe of the modelled flight controller when rotor_thrusts stop (offboard loss).

As PX4 does on offboard loss (its Hold mode), the vehicle brakes to a stop, levels and holds the
altitude it had when the loss was detected: a cascaded PD law on the Eq. (5) model (horizontal
velocity -> tilt, tilt -> body torques, altitude -> collective thrust) whose thrust and torques
become rotor thrusts through the inverse of the Eq. (3) mixer (``QuadrotorParams.mixer``).
Model frames throughout (world NED, body FRD, ZYX Euler); no ROS.
"""
from __future__ import annotations

import math

import numpy as np

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import EULER, PHI, POSITION, RATES, THETA, VELOCITY

# Gains (time constants of the cascade, slow to fast): the loops stay well inside the 20 Hz
# zero-order hold of the simulator's step.
BRAKE_GAIN = 1.0           # horizontal acceleration per horizontal speed [1/s]
TILT_MAX = 0.35            # tilt used for braking [rad] (20 deg)
ALTITUDE_OMEGA = 1.5       # altitude loop natural frequency [rad/s], critically damped
ATTITUDE_OMEGA = 6.0       # roll/pitch loop natural frequency [rad/s]
ATTITUDE_ZETA = 0.9        # roll/pitch damping ratio [-]
YAW_RATE_GAIN = 4.0        # yaw rate damping [1/s]


class Failsafe:
    """Rotor thrusts F1..F4 [N] that bring the vehicle to a level hover at the altitude it had
    when ``engage`` was called."""

    def __init__(self, params: QuadrotorParams) -> None:
        self.params = params
        self.mixer_inverse = np.linalg.inv(params.mixer())
        self.altitude_ned = 0.0    # held p_z (NED, down) [m]

    def engage(self, x) -> None:
        """Remember the altitude of state x (12, NED/FRD) as the one to hold."""
        self.altitude_ned = float(np.asarray(x, dtype=float)[POSITION][2])

    def thrust(self, x) -> np.ndarray:
        """Rotor thrusts [N] for state x, within Table 1's m g / 4 +- du_max (the range the
        NMPC keeps too; the rotor's own [0, F_max] is wider below)."""
        x = np.asarray(x, dtype=float)
        p = self.params
        phi, theta, psi = x[EULER]
        rotation = frames.euler_zyx_to_matrix(phi, theta, psi)     # body FRD -> world NED
        v_world = rotation @ x[VELOCITY]
        # Horizontal braking as a tilt in the heading frame: a_forward = -g theta,
        # a_right = g phi for small angles (Eq. (5) with T = m g).
        a_north, a_east = -BRAKE_GAIN * v_world[0], -BRAKE_GAIN * v_world[1]
        a_forward = math.cos(psi) * a_north + math.sin(psi) * a_east
        a_right = -math.sin(psi) * a_north + math.cos(psi) * a_east
        theta_ref = float(np.clip(-a_forward / p.gravity, -TILT_MAX, TILT_MAX))
        phi_ref = float(np.clip(a_right / p.gravity, -TILT_MAX, TILT_MAX))
        # Altitude: desired downward acceleration, then the collective thrust that gives it.
        a_down = (ALTITUDE_OMEGA ** 2 * (self.altitude_ned - x[POSITION][2])
                  - 2.0 * ALTITUDE_OMEGA * v_world[2])
        tilt = max(math.cos(phi) * math.cos(theta), 0.5)
        collective = p.mass * max(p.gravity - a_down, 0.0) / tilt
        # Attitude PD (omega ~ eta_dot near level); the heading is not held, its rate damped.
        kp, kd = ATTITUDE_OMEGA ** 2, 2.0 * ATTITUDE_ZETA * ATTITUDE_OMEGA
        rates = x[RATES]
        tau = np.array([p.jx * (kp * (phi_ref - x[PHI]) - kd * rates[0]),
                        p.jy * (kp * (theta_ref - x[THETA]) - kd * rates[1]),
                        -p.jz * YAW_RATE_GAIN * rates[2]])
        thrusts = self.mixer_inverse @ np.concatenate([[-collective], tau])
        return np.clip(thrusts, max(0.0, p.hover_thrust - p.du_max), p.thrust_max)
