"""Quadrotor simulator core (no ROS): the plant (``plant``: Eq. (5) with the plant's parameters,
motors and drag) integrated with RK4 in the wind (``wind``), commands validated and clamped,
clearance and collisions measured against the true world geometry (and the ground plane z = 0),
and the ground truth a disturbance estimator is judged by.

The state is kept in the model frames (NED/FRD, see ``quadrotor_model``); positions handed to
the world (ENU, ``map``) go through ``frames``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import EULER, INPUT_SIZE, PHI, POSITION, PSI, STATE_SIZE, VELOCITY
from sim_pkg.sim.plant import Plant, PlantParams, specific_force, true_wrench
from sim_pkg.sim.wind import WindField, WindParams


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


def initial_state(position: np.ndarray, yaw: float) -> np.ndarray:
    """The model state x (12, NED/FRD) at rest at `position` [m, map] heading `yaw` [rad]."""
    return frames.ros_to_model_state(position, frames.enu_yaw_to_quaternion(yaw), np.zeros(3),
                                     np.zeros(3))


class QuadrotorSimulator:
    """Holds the vehicle state and advances it by dt with a zero-order-hold thrust command.

    `params` is the controller's model (Table 1): the reference of ``true_disturbance``. The
    plant defaults to it (``PlantParams.ideal``) and the wind to none: then the flight is Eq. (5)
    bit for bit. `seed` and `vehicle` seed the turbulence."""

    @classmethod
    def of(cls, p, world, position: np.ndarray, yaw: float,
           vehicle: int = 0) -> 'QuadrotorSimulator':
        """Vehicle `vehicle` of the simulator node's parameters `p` (SimParameters: the model,
        the plant and wind of its disturbance profile, the seed), at rest at `position`
        [m, map] heading `yaw` [rad]."""
        from sim_pkg.sim.disturbance_params import plant_params, wind_params   # imports us
        return cls(p.quadrotor(), world, initial_state(position, yaw), dt=p.dt,
                   substeps=p.substeps, vehicle_radius=p.vehicle_radius,
                   ground_is_obstacle=p.ground_is_obstacle, plant=plant_params(p, p.quadrotor()),
                   wind=wind_params(p), seed=p.disturbance_seed, vehicle=vehicle)

    def __init__(self, params: QuadrotorParams, world, x0: np.ndarray, dt: float = 0.05,
                 substeps: int = 10, vehicle_radius: float = 0.25,
                 ground_is_obstacle: bool = True, plant: PlantParams | None = None,
                 wind: WindParams | None = None, seed: int = 0, vehicle: int = 0) -> None:
        if not (dt > 0.0 and substeps >= 1 and vehicle_radius >= 0.0):
            raise ValueError('need dt > 0, substeps >= 1, vehicle_radius >= 0')
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (STATE_SIZE,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'initial state must be {STATE_SIZE} finite numbers, got {x0}')
        self.params = params
        self.world = world
        self.dt = dt
        self.substeps = substeps
        self.plant_params = plant if plant is not None else PlantParams.ideal(params)
        self.thrust_max = self.plant_params.thrust_max      # F_max [N] per rotor
        self.vehicle_radius = vehicle_radius
        self.ground_is_obstacle = ground_is_obstacle
        self.state = x0.copy()
        self.command = np.full(INPUT_SIZE, params.hover_thrust)     # held until a valid command
        self.plant = Plant(self.plant_params, dt, substeps, self.command)
        self.wind = WindField(wind if wind is not None else WindParams(), dt, seed, vehicle)
        self.wind_enu = self.wind.at_step(0)     # the wind during the coming step [m/s, map]
        self.counters = SimCounters()
        self.x_dot = self.plant.derivative(self.state, self.wind_enu)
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
        x = self.plant.step(self.state, self.command, self.wind_enu)
        if np.all(np.isfinite(x)):
            x[PHI] = wrap_angle(x[PHI])
            x[PSI] = wrap_angle(x[PSI])
            self.state = x
        else:  # e.g. theta reached +-pi/2, where the Euler-rate matrix W is singular
            self.counters.integration_faults += 1
        self.counters.steps += 1
        self.wind_enu = self.wind.at_step(self.counters.steps)
        self.x_dot = self.plant.derivative(self.state, self.wind_enu)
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

    def true_disturbance(self) -> tuple[np.ndarray, np.ndarray]:
        """The external force [N] and torque [N m], both in map ENU, that added to Eq. (5) with
        the controller's model and the held command give the plant's accelerations now (drag,
        wind, payload, thrust gains, motor lag and thrust limits all show in it). Eq. (5)
        takes the torque in the body frame: rotate it back (``frames``)."""
        force_ned, torque_frd = true_wrench(self.state, self.x_dot, self.command, self.params)
        r_ned_frd = frames.euler_zyx_to_matrix(*self.state[EULER])
        return frames.ned_to_enu(force_ned), frames.ned_to_enu(r_ned_frd @ torque_frd)

    @property
    def specific_force(self) -> np.ndarray:
        """What an accelerometer reads now, body FRD [m/s^2] (hover: -g along FRD z)."""
        return specific_force(self.state, self.x_dot, self.plant_params.gravity)

    def _clearance(self) -> float:
        """Distance [m] to the nearest obstacle surface, or to the ground z = 0 when that is
        nearer and counts (negative below it)."""
        position = self.position_enu
        clearance = float(self.world.distance(position))
        return min(clearance, float(position[2])) if self.ground_is_obstacle else clearance
