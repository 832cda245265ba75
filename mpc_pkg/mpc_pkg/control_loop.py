"""One control step of the NMPC node without ROS: reference, obstacles, solve, safety layer.

The node (and the tests and the benchmark, with sim_pkg's simulator as the plant) call
``ControlLoop.step`` once per control period with the current estimate. The safety layer:

- odometry jump: a position further from the last plan's prediction than any feasible motion
  explains (an estimator reset) is reported as ODOM_JUMP; the warm start is dropped and the
  vehicle holds position at the new estimate (never below the ground plane) until the
  odometry has been consistent for ``SETTLE_STEPS`` steps, then re-joins its path (or helix)
  from where it is;
- solver failures: after ``failsafe_after`` consecutive ones the hover/position-hold law
  (``HoverHold``) flies and reports FAILSAFE, and the NMPC is cold-started every step until it
  solves again;
- nothing non-finite leaves: a non-finite command becomes hover thrust, a non-finite
  prediction is not returned.

Frames: inputs and outputs in map (ENU) except the model state x (NED/FRD).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from mpc_pkg.nmpc import NmpcController, NmpcResult
from mpc_pkg.nmpc_config import NmpcStatus
from mpc_pkg.reference import model_reference
from mpc_pkg.tracking import ObstacleMemory, PreparedPath, ReferenceManager
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams, rotation_world_to_body
from core_pkg.model.state import EULER, POSITION, PSI, RATES, VELOCITY

SETTLE_STEPS = 10      # consistent odometry steps after a jump before the reference resumes


class HoverHold:
    """Position hold from Eq. (5) near hover: a PD law on position gives the wanted
    acceleration, small-angle inversion the roll/pitch and the collective thrust, a PD law on
    the Euler angles the body torques, and Eq. (3)'s mixer the rotor thrusts (within
    u_eq +- du_max). Model frames (NED/FRD)."""

    def __init__(self, params: QuadrotorParams, kp: float = 1.0, kd: float = 2.0,
                 kp_att: float = 64.0, kd_att: float = 16.0, tilt_max: float = 0.3) -> None:
        self.params = params
        self.kp, self.kd, self.kp_att, self.kd_att = kp, kd, kp_att, kd_att
        self.tilt_max = tilt_max          # [rad]
        self.mixer_inv = np.linalg.inv(params.mixer())

    def thrust(self, x: np.ndarray, target_ned: np.ndarray, psi_target: float) -> np.ndarray:
        """Rotor thrusts F1..F4 [N] holding `target_ned` [m] and heading psi_target [rad]."""
        prm = self.params
        hover = np.full(4, prm.hover_thrust)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(target_ned))):
            return hover
        phi, theta, psi = x[EULER]
        r_bw = np.array(rotation_world_to_body(phi, theta, psi))
        v_world = r_bw.T @ x[VELOCITY]
        acc = self.kp * (target_ned - x[POSITION]) - self.kd * v_world    # wanted, NED
        acc = np.clip(acc, -3.0, 3.0)
        forward = acc[0] * math.cos(psi) + acc[1] * math.sin(psi)
        right = -acc[0] * math.sin(psi) + acc[1] * math.cos(psi)
        theta_d = float(np.clip(-forward / prm.gravity, -self.tilt_max, self.tilt_max))
        phi_d = float(np.clip(right / prm.gravity, -self.tilt_max, self.tilt_max))
        total = prm.mass * (prm.gravity - acc[2]) / max(math.cos(phi) * math.cos(theta), 0.5)
        yaw_err = (psi_target - psi + math.pi) % (2.0 * math.pi) - math.pi
        err = np.array([phi_d - phi, theta_d - theta, yaw_err])
        j = np.array([prm.jx, prm.jy, prm.jz])
        tau = j * (self.kp_att * err - self.kd_att * x[RATES])
        f = self.mixer_inv @ np.concatenate([[-total], tau])
        return np.clip(f, prm.hover_thrust - prm.du_max, prm.hover_thrust + prm.du_max)


@dataclass
class StepOutput:
    """What one control step hands to the node."""

    thrust: np.ndarray                    # (4,) F1..F4 [N], always finite
    status: int                           # NmpcStatus
    message: str
    reference_position: np.ndarray        # p_ref now, map [m]
    predicted: Optional[np.ndarray]       # (N + 1, 3) predicted positions, map [m], or None
    result: Optional[NmpcResult]          # the NMPC's solve (None when it did not run)
    event: str = ''                       # a one-off event to log as a warning ('' = none)


class ControlLoop:
    """The per-step policy of the node around NmpcController (see the module docstring)."""

    def __init__(self, values, nmpc: NmpcController) -> None:
        self.values = values
        self.nmpc = nmpc
        self.params = nmpc.params
        self.reference = ReferenceManager(values)
        self.obstacles = ObstacleMemory(
            values.obstacle_spacing, values.smoothing_resolution,
            values.sensor_model() if values.map_update == 'rays' else None,
            values.min_neighbours)
        self.failsafe = HoverHold(self.params)
        self.hover = np.full(4, self.params.hover_thrust)
        self.yaw_enu: Optional[float] = None            # heading held along the flight
        self.predicted: Optional[np.ndarray] = None     # last plan's positions (map)
        self.failures = 0                               # consecutive failed solves
        self.failsafe_target: Optional[np.ndarray] = None   # held by HoverHold (map) [m]
        self.jump_hold = 0          # > 0: holding after an odometry jump (steps still to settle)
        # rejoin(waypoints, position, velocity): takes the re-joining of a path after a jump
        # off the control step (the node's smoothing worker, then adopt()); None: done here
        self.rejoin: Optional[Callable[[np.ndarray, np.ndarray, np.ndarray], None]] = None

    def set_values(self, values) -> None:
        """Live parameters (already validated by the schema)."""
        old, self.values = self.values, values
        if (old.v_max, old.d_safe) != (values.v_max, values.d_safe):
            self.nmpc.set_bounds(v_max=values.v_max, d_safe=max(values.d_safe, 1e-6))
        self.reference.set_values(values)

    def adopt(self, prepared: PreparedPath) -> None:
        self.reference.adopt(prepared)
        self.nmpc.reset()

    def _jumped(self, position: np.ndarray) -> Optional[np.ndarray]:
        """The offset of an odometry jump, or None: the new position is further from the last
        plan's prediction of this step than jump_distance + v_max dt."""
        if self.predicted is None or len(self.predicted) < 2:
            return None
        offset = position - self.predicted[1]
        bound = self.values.jump_distance + self.values.v_max * self.values.dt
        return offset if float(np.linalg.norm(offset)) > bound else None

    def step(self, x: np.ndarray, position: np.ndarray, velocity: np.ndarray,
             yaw: float) -> StepOutput:
        """One control step from the estimate: x (12, NED/FRD) and its position, velocity
        (map, ENU) and heading (about map z) [m, m/s, rad]."""
        if self.yaw_enu is None:
            self.yaw_enu = yaw
        event = ''
        offset = self._jumped(position)
        if offset is not None:
            self.jump_hold = SETTLE_STEPS
            self.reference.hold(position)
            self.reference.shift_spiral(offset)
            self.nmpc.reset()
            event = (f'odometry jumped {np.linalg.norm(offset):.2f} m ({offset[0]:+.2f}, '
                     f'{offset[1]:+.2f}, {offset[2]:+.2f}) from the prediction: ODOM_JUMP, '
                     'holding position at the new estimate')
        elif self.jump_hold > 0:
            self.jump_hold -= 1
            if self.jump_hold == 0:
                self._resume(position, velocity)
                event = 'odometry consistent again: re-joining the reference'
        ref = self.reference.step(position)
        status, message = ref.status, ref.message
        if self.jump_hold > 0:
            status, message = NmpcStatus.ODOM_JUMP, 'odometry jump: holding position'
        x_ref = model_reference(ref.positions[1:], ref.velocities[1:], self.yaw_enu)
        near = self.obstacles.nearest(position[None] if self.predicted is None
                                      else self.predicted, self.nmpc.config.n_obstacles)
        result = self.nmpc.solve(x, x_ref, frames.enu_to_ned(near) if len(near) else None)
        thrust = result.thrust
        if result.status == NmpcStatus.SOLVER_FAILED_FALLBACK:
            self.failures += 1
        else:
            self.failures, self.failsafe_target = 0, None
        if self.failures >= self.values.failsafe_after:
            if self.failures == self.values.failsafe_after or self.failsafe_target is None:
                # hold where the failsafe took over (not below the ground plane)
                self.failsafe_target = np.array([position[0], position[1],
                                                 max(position[2], 0.0)])
            target = frames.enu_to_ned(self.failsafe_target)
            thrust = self.failsafe.thrust(x, target, x_ref[0, PSI])
            self.nmpc.reset()                           # cold start at the next step
            if self.failures == self.values.failsafe_after:
                event = f'{self.failures} solver failures in a row: FAILSAFE (hover hold)'
            status = NmpcStatus.FAILSAFE
            message = f'{result.message}; hover-hold law flying ({self.failures} failures)'
        elif result.status == NmpcStatus.SOLVER_FAILED_FALLBACK or (
                result.status != NmpcStatus.OK and status != NmpcStatus.ODOM_JUMP) \
                or status == NmpcStatus.OK:
            status, message = result.status, result.message or message
        if thrust.shape != (4,) or not np.all(np.isfinite(thrust)):
            thrust = self.hover
        predicted = frames.ned_to_enu(result.predicted_states[:, POSITION])
        self.predicted = predicted if np.all(np.isfinite(predicted)) else None
        if result.status == NmpcStatus.SOLVER_FAILED_FALLBACK:
            self.predicted = None       # a fallback plan says nothing about the next odometry
        return StepOutput(np.asarray(thrust, dtype=float), int(status), message,
                          ref.positions[0], self.predicted, result, event)

    def _resume(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """After a jump: re-join the path being flown from here, or continue the helix."""
        manager = self.reference
        if manager.prepared is not None and self.values.mode == 'path':
            waypoints = manager.prepared.waypoints
            if self.rejoin is not None:
                self.rejoin(waypoints, position, velocity)     # held until adopted
                return
            test = self.obstacles.segment_test(np.vstack([position, waypoints]),
                                               self.values.d_safe, self.values.corner_distance)
            self.adopt(manager.prepare_path(waypoints, position, velocity, test))
        elif self.values.mode == 'spiral':
            manager.hold_position = None
        self.nmpc.reset()

