"""The simulated vehicle's own physics (no ROS): Eq. (5) with the plant's parameters, rotor
thrust gains, first-order motors, rotor thrust limits and aerodynamic drag in the wind. The
controller's model stays Eq. (5) with Table 1; the defaults of ``PlantParams.ideal`` make the
plant exactly that model (bit for bit). Equations and sources: sim_pkg/README.md, "The plant".

Frames: the model's (world NED, body FRD, see ``core_pkg.model.quadrotor_model``); the wind
comes in map ENU and is converted here. Per rotor i, with the command c_i [N] already clamped
to [0, F_max]:
  motor:  f_i' = (c_i - f_i) / tau_m   (f_i = c_i when tau_m = 0)
  rotor:  F_i = clip(k_i f_i, 0, F_max)  (gain k_i; a rotor cannot pull)
  drag:   a = v - R w (airspeed, body FRD), D = -c_p o |a| o a - c_r o a  (body FRD) [N]
  Eq. (5) with m, J, L, gamma of the plant, F_1..4 and the external force R^T D (world NED).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import (QuadrotorParams, rk4_step,
                                           rotation_world_to_body, state_derivative)
from core_pkg.model.state import EULER, INPUT_SIZE, RATES, VELOCITY

_TABLE1 = QuadrotorParams()


@dataclass(frozen=True)
class PlantParams:
    """The simulated vehicle (SI units). Body axes: x forward, y right, z down (FRD); drag
    coefficients per body axis. Defaults: Table 1, unit gains, instant motors, no drag."""

    mass: float = _TABLE1.mass                    # m [kg], payload included
    gravity: float = _TABLE1.gravity              # g [m/s^2]
    jx: float = _TABLE1.jx                        # J_x [kg m^2]
    jy: float = _TABLE1.jy                        # J_y [kg m^2]
    jz: float = _TABLE1.jz                        # J_z [kg m^2]
    arm_length: float = _TABLE1.arm_length        # L [m]
    gamma: float = _TABLE1.gamma                  # yaw moment per thrust [m]
    thrust_gain: tuple = (1.0, 1.0, 1.0, 1.0)     # k_i: rotor thrust per commanded thrust [-]
    motor_time_constant: float = 0.0              # tau_m of each rotor's thrust [s]; 0 = instant
    thrust_max: float = _TABLE1.thrust_max        # F_max per rotor [N]; a rotor gives >= 0
    drag_parasitic: tuple = (0.0, 0.0, 0.0)       # c_p per body axis [N s^2/m^2]
    drag_rotor: tuple = (0.0, 0.0, 0.0)           # c_r (rotor H-force) per body axis [N s/m]

    def __post_init__(self) -> None:
        for name in ('mass', 'gravity', 'jx', 'jy', 'jz', 'arm_length', 'gamma', 'thrust_max'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'plant parameter {name} must be finite and > 0, got {value}')
        checks = (('thrust_gain', 4), ('drag_parasitic', 3), ('drag_rotor', 3))
        for name, size in checks:
            value = getattr(self, name)
            if len(value) != size or not all(math.isfinite(v) and v >= 0.0 for v in value):
                raise ValueError(f'plant parameter {name} must be {size} finite numbers >= 0, '
                                 f'got {value}')
        if not (math.isfinite(self.motor_time_constant) and self.motor_time_constant >= 0.0):
            raise ValueError(f'motor_time_constant must be >= 0, got {self.motor_time_constant}')

    @classmethod
    def ideal(cls, model: QuadrotorParams, **changes) -> 'PlantParams':
        """The plant equal to the controller's `model` (its F_max too), with `changes`."""
        values = {f.name: getattr(model, f.name) for f in fields(cls) if hasattr(model, f.name)}
        values['thrust_max'] = model.thrust_max
        values.update(changes)
        return cls(**values)

    def model(self) -> QuadrotorParams:
        """The rigid body as Eq. (5) takes it (du_max is not used by the dynamics)."""
        return QuadrotorParams(mass=self.mass, gravity=self.gravity, jx=self.jx, jy=self.jy,
                               jz=self.jz, arm_length=self.arm_length, gamma=self.gamma,
                               du_max=_TABLE1.du_max)

    @property
    def has_drag(self) -> bool:
        return any(self.drag_parasitic) or any(self.drag_rotor)


class Plant:
    """The plant's integration and its instantaneous accelerations; holds the rotors' thrust
    states f_i [N] (before the gains)."""

    def __init__(self, params: PlantParams, dt: float, substeps: int, thrust0) -> None:
        self.params = params
        self.body = params.model()
        self.dt, self.h = dt, dt / substeps
        self.substeps = substeps
        self.rotor = np.asarray(thrust0, dtype=float).reshape(INPUT_SIZE).copy()
        self.gain = np.asarray(params.thrust_gain, dtype=float)
        self.unit_gain = bool(np.all(self.gain == 1.0))
        tau = params.motor_time_constant
        self.decay = math.exp(-self.h / tau) if tau > 0.0 else 0.0
        # mean of the exponential approach over a substep, as a fraction of (f0 - c)
        self.mean_decay = tau / self.h * (1.0 - self.decay) if tau > 0.0 else 0.0

    def rotor_thrusts(self, f: np.ndarray | None = None) -> np.ndarray:
        """F_i = clip(k_i f_i, 0, F_max) [N] of rotor states f (default: the current ones)."""
        f = self.rotor if f is None else f
        if self.unit_gain:
            return np.clip(f, 0.0, self.params.thrust_max)
        return np.clip(self.gain * f, 0.0, self.params.thrust_max)

    def aero_force(self, x: np.ndarray, wind_enu: np.ndarray) -> np.ndarray | None:
        """Drag in world NED [N] at state x in the wind (map ENU) [m/s]; None without drag."""
        if not self.params.has_drag:
            return None
        r = np.array(rotation_world_to_body(*x[EULER]))
        air = x[VELOCITY] - r @ frames.enu_to_ned(wind_enu)          # airspeed, body FRD
        drag = (-np.asarray(self.params.drag_parasitic) * np.abs(air) * air
                - np.asarray(self.params.drag_rotor) * air)
        return r.T @ drag

    def step(self, x: np.ndarray, command: np.ndarray, wind_enu: np.ndarray) -> np.ndarray:
        """x after one step dt with `command` [N] held and the wind (map ENU) [m/s] held; the
        motors follow exactly (each substep integrates their mean thrust), drag is held over a
        substep (evaluated at its start)."""
        if self.decay == 0.0 and not self.params.has_drag:
            # the thrusts held over the whole step: the substeps in one RK4 call (the same
            # h = dt / substeps, the same operations: bit for bit)
            self.rotor = command
            return rk4_step(x, self.rotor_thrusts(), self.dt, self.body, self.substeps)
        for _ in range(self.substeps):
            if self.decay == 0.0:
                self.rotor = command
                thrust = self.rotor_thrusts()
            else:
                mean = command + (self.rotor - command) * self.mean_decay
                self.rotor = command + (self.rotor - command) * self.decay
                thrust = self.rotor_thrusts(mean)
            x = rk4_step(x, thrust, self.h, self.body, 1, force=self.aero_force(x, wind_enu))
        return x

    def derivative(self, x: np.ndarray, wind_enu: np.ndarray) -> np.ndarray:
        """The plant's true x_dot at state x with the current rotor thrusts, in the wind."""
        return state_derivative(x, self.rotor_thrusts(), self.body,
                                force=self.aero_force(x, wind_enu))


def true_wrench(x: np.ndarray, x_dot: np.ndarray, command: np.ndarray,
                model: QuadrotorParams) -> tuple[np.ndarray, np.ndarray]:
    """The external force (world NED) [N] and torque (body FRD) [N m] that, added to Eq. (5)
    with `model` and the rotor thrusts `command`, give the accelerations of x_dot at x."""
    nominal = state_derivative(x, command, model)
    r = np.array(rotation_world_to_body(*x[EULER]))
    force = model.mass * (r.T @ (x_dot[VELOCITY] - nominal[VELOCITY]))
    torque = np.array([model.jx, model.jy, model.jz]) * (x_dot[RATES] - nominal[RATES])
    return force, torque


def specific_force(x: np.ndarray, x_dot: np.ndarray, gravity: float) -> np.ndarray:
    """What an accelerometer at the centre reads, body FRD [m/s^2]: the inertial acceleration
    v_dot + omega x v minus gravity g (NED z) in the body frame."""
    r = np.array(rotation_world_to_body(*x[EULER]))
    v, w = x[VELOCITY], x[RATES]
    return x_dot[VELOCITY] + np.cross(w, v) - gravity * r[:, 2]
