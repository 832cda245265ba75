"""Quadrotor simulator core (no ROS): Eq. (5) integrated with RK4, commands validated and clamped,
clearance and collisions measured against the true world geometry (and the ground plane z = 0).

The state is kept in the model frames (NED/FRD, see ``quadrotor_model``); positions handed to
the world (ENU, ``map``) go through ``frames``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams, rk4_step
from core_pkg.model.state import EULER, INPUT_SIZE, PHI, POSITION, PSI, STATE_SIZE, VELOCITY


@dataclass
class SimCounters:
    """Running totals reported in sim_pkg's status message."""

    steps: int = 0
    collisions: int = 0
    rejected_commands: int = 0
    clamped_commands: int = 0
    integration_faults: int = 0


def wrap_angle(a: float) -> float:
    """Angle [rad] wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class QuadrotorSimulator:
    """Holds the vehicle state and advances it by dt with a zero-order-hold thrust command."""

    def __init__(self, params: QuadrotorParams, world, x0: np.ndarray, dt: float = 0.05,
                 substeps: int = 10, vehicle_radius: float = 0.25,
                 ground_is_obstacle: bool = True) -> None:
        if not (dt > 0.0 and substeps >= 1 and vehicle_radius >= 0.0):
            raise ValueError('need dt > 0, substeps >= 1, vehicle_radius >= 0')
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (STATE_SIZE,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'initial state must be {STATE_SIZE} finite numbers, got {x0}')
        self.params = params
        self.world = world
        self.dt = dt
        self.substeps = substeps
        self.thrust_max = params.thrust_max      # F_max [N] per rotor
        self.vehicle_radius = vehicle_radius
        self.ground_is_obstacle = ground_is_obstacle
        self.state = x0.copy()
        self.command = np.full(INPUT_SIZE, params.hover_thrust)     # held until a valid command
        self.counters = SimCounters()
        self.clearance = self._clearance()
        self.in_collision = self.clearance < vehicle_radius

    def validate(self, thrust) -> np.ndarray | None:
        """A rotor thrust command F1..F4 [N] clamped to [0, F_max] (clamps counted), or None
        (counted as rejected) when it is non-finite or wrongly sized."""
        f = np.asarray(thrust, dtype=float).reshape(-1)
        if f.shape != (INPUT_SIZE,) or not np.all(np.isfinite(f)):
            self.counters.rejected_commands += 1
            return None
        clamped = np.clip(f, 0.0, self.thrust_max)
        if np.any(clamped != f):
            self.counters.clamped_commands += 1
        return clamped

    def set_command(self, thrust) -> bool:
        """Validate and hold a command (see ``validate``); a rejected one leaves the last valid
        command held. Returns False when rejected."""
        f = self.validate(thrust)
        if f is None:
            return False
        self.command = f
        return True

    def step(self) -> None:
        """Advance the state by dt with the held command and update clearance and collisions."""
        x = rk4_step(self.state, self.command, self.dt, self.params, self.substeps)
        if np.all(np.isfinite(x)):
            x[PHI] = wrap_angle(x[PHI])
            x[PSI] = wrap_angle(x[PSI])
            self.state = x
        else:  # e.g. theta reached +-pi/2, where the Euler-rate matrix W is singular
            self.counters.integration_faults += 1
        self.counters.steps += 1
        self.clearance = self._clearance()
        self.in_collision = self.clearance < self.vehicle_radius
        if self.in_collision:
            self.counters.collisions += 1

    @property
    def time(self) -> float:
        """Simulated time since the start [s]."""
        return self.counters.steps * self.dt

    @property
    def position_enu(self) -> np.ndarray:
        """Vehicle centre in map (ENU) [m]."""
        return frames.ned_to_enu(self.state[POSITION])

    @property
    def velocity_enu(self) -> np.ndarray:
        """Vehicle velocity in map (ENU) [m/s] (the model's is in the body frame, FRD)."""
        phi, theta, psi = self.state[EULER]
        return frames.ned_to_enu(frames.euler_zyx_to_matrix(phi, theta, psi)
                                 @ self.state[VELOCITY])

    def _clearance(self) -> float:
        """Distance [m] to the nearest obstacle surface, or to the ground z = 0 when that is
        nearer and counts (negative below it)."""
        position = self.position_enu
        clearance = float(self.world.distance(position))
        return min(clearance, float(position[2])) if self.ground_is_obstacle else clearance
