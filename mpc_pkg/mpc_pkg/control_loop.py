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
  prediction is not returned;
- disturbance estimation (offset-free NMPC): every step the ``DisturbanceEstimator`` (an EKF on
  Eq. (5) with an external force and torque) is propagated with the thrusts commanded at the
  last step and corrected with the odometry; with ``disturbance_estimation`` its estimate is
  the NMPC's prediction-model parameter. Reset at an odometry jump (state re-initialised, the
  disturbance kept: the jump is not learned) and when the failsafe takes over (zeroed);
- odometry loss (``step_lost``, the node calls it while the odometry is stale): the estimator
  dead-reckons the state with the model from the commanded thrusts, corrected by the IMU's
  attitude, rates and specific force, and ``HoverHold`` levels the vehicle and holds the
  position and altitude of the last odometry (STALE_INPUT); when the odometry returns
  the path is re-joined from there, through the ODOM_JUMP hold when the estimate drifted
  further than a jump.

Frames: inputs and outputs in map (ENU) except the model state x (NED/FRD).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from mpc_pkg.disturbance_estimator import DisturbanceEstimator, ImuSample, equilibrium_tilt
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

    def thrust(self, x: np.ndarray, target_ned: np.ndarray, psi_target: float,
               force: Optional[np.ndarray] = None) -> np.ndarray:
        """Rotor thrusts F1..F4 [N] holding `target_ned` [m] and heading psi_target [rad];
        `force`: an estimated external force (world NED [N]) the thrust compensates."""
        prm = self.params
        hover = np.full(4, prm.hover_thrust)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(target_ned))):
            return hover
        phi, theta, psi = x[EULER]
        r_bw = np.array(rotation_world_to_body(phi, theta, psi))
        v_world = r_bw.T @ x[VELOCITY]
        acc = self.kp * (target_ned - x[POSITION]) - self.kd * v_world    # wanted, NED
        acc = np.clip(acc, -3.0, 3.0)
        if force is not None and np.all(np.isfinite(force)):
            acc = acc - np.asarray(force, dtype=float) / prm.mass     # what the thrust adds
        forward = acc[0] * math.cos(psi) + acc[1] * math.sin(psi)
        right = -acc[0] * math.sin(psi) + acc[1] * math.cos(psi)
        theta_d = float(np.clip(-forward / prm.gravity, -self.tilt_max, self.tilt_max))
        phi_d = float(np.clip(right / prm.gravity, -self.tilt_max, self.tilt_max))
        total = prm.mass * (prm.gravity - acc[2]) / max(math.cos(phi) * math.cos(theta), 0.5)
        yaw_err = (psi_target - psi + math.pi) % (2.0 * math.pi) - math.pi
        err = np.array([phi_d - phi, theta_d - theta, yaw_err])
        j = np.array([prm.jx, prm.jy, prm.jz])
        tau = j * (self.kp_att * err - self.kd_att * x[RATES])
        # the yaw authority is small (gamma = 2.17 mm): a yaw torque of gamma du_max already
        # moves every rotor by du_max / 4, so more would saturate the rotors and take the roll
        # and pitch authority (measured: a 0.05 rad heading error in turbulence flipped it)
        tau[2] = float(np.clip(tau[2], -prm.gamma * prm.du_max, prm.gamma * prm.du_max))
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
        cfg = nmpc.config
        self.estimator = DisturbanceEstimator(
            self.params, values.dt, cache_dir=cfg.cache_path if nmpc.compiled else None,
            flags=cfg.compiler_flags)
        self.thrust_applied: Optional[np.ndarray] = None   # commanded at the last step [N]
        self.lost_target: Optional[np.ndarray] = None   # held while the odometry is lost (map)
        self.lost_psi = 0.0                             # heading held then (model psi) [rad]
        self.lost_steps = 0                             # steps without odometry so far
        self.measured_position: Optional[np.ndarray] = None   # of the last odometry (map)
        self.state_time: Optional[float] = None         # time of the estimator's state [s]
        self.measured_ns: Optional[int] = None          # odometry stamp the last step used
        self._psi: Optional[tuple] = None               # (yaw_enu, its model heading psi)
        self.estimator_ms = 0.0                         # the estimator's share of a step [ms]

    def set_values(self, values) -> None:
        """Live parameters (already validated by the schema)."""
        old, self.values = self.values, values
        if values.disturbance_estimation != old.disturbance_estimation:
            self.nmpc.reset()          # the warm start was planned with the other model
        if (old.v_max, old.d_safe) != (values.v_max, values.d_safe):
            self.nmpc.set_bounds(v_max=values.v_max, d_safe=max(values.d_safe, 1e-6))
        self.reference.set_values(values)

    def adopt(self, prepared: PreparedPath) -> None:
        self.reference.adopt(prepared)
        self.nmpc.reset()

    def path_preparer(self, position: np.ndarray,
                      velocity: np.ndarray) -> Callable[[np.ndarray], PreparedPath]:
        """A pure function of waypoints (n, 3) [m, map] that smooths and times them from the
        vehicle at `position` [m] / `velocity` [m/s] (map), checked against the obstacles known
        now: the node runs it in its smoothing worker, the headless runner inline."""
        memory, reference, limits = self.obstacles, self.reference, self.reference.limits
        d_safe, corner = self.values.d_safe, self.values.corner_distance

        def prepare(waypoints: np.ndarray) -> PreparedPath:
            test = memory.segment_test(np.vstack([position, waypoints]), d_safe, corner)
            return reference.prepare_path(waypoints, position, velocity, test, limits)
        return prepare

    def take_up(self, prepared: PreparedPath) -> bool:
        """Fly a prepared path from the next step on; True when it is a hold
        (``PreparedPath.is_hold`` within goal_tolerance: a planner's hold, e.g. a FlyTo
        cancel): hover at that point (as at deactivation), not a reversed path from where the
        vehicle is now. The node's and the headless runner's."""
        hold = prepared.is_hold(self.values.goal_tolerance)
        if hold:
            self.reference.hold(prepared.waypoints[-1])
            self.nmpc.reset()
        else:
            self.adopt(prepared)
        return hold

    def _jumped(self, position: np.ndarray) -> Optional[np.ndarray]:
        """The offset of an odometry jump, or None: the new position is further from the last
        plan's prediction of this step than jump_distance + v_max dt."""
        if self.predicted is None or len(self.predicted) < 2:
            return None
        offset = position - self.predicted[1]
        bound = self.values.jump_distance + self.values.v_max * self.values.dt
        return offset if float(np.linalg.norm(offset)) > bound else None

    def _drifted(self, position: np.ndarray,
                 interval: Optional[float]) -> Optional[np.ndarray]:
        """After an odometry loss: the offset of the returned odometry from the dead-reckoned
        estimate when it is beyond a jump (jump_distance + v_max dt), else None."""
        predicted = self.estimator.predicted_position(self.thrust_applied, interval)
        if predicted is None:
            return None
        offset = position - frames.ned_to_enu(predicted)
        bound = self.values.jump_distance + self.values.v_max * self.values.dt
        return offset if float(np.linalg.norm(offset)) > bound else None

    def disturbance(self) -> Optional[np.ndarray]:
        """The NMPC's disturbance parameters (6: force NED [N], torque FRD [N m]), None when
        disturbance_estimation is off (exactly Eq. (5), today's controller)."""
        if not self.values.disturbance_estimation:
            return None
        return self.estimator.disturbance

    def _interval(self, stamp: Optional[float]) -> Optional[float]:
        """Seconds from the estimator's state to `stamp` (None: one dt, the control period),
        and `stamp` becomes the state's time."""
        if stamp is None:
            return None
        last, self.state_time = self.state_time, stamp
        return None if last is None else stamp - last

    def step(self, x: np.ndarray, position: np.ndarray, velocity: np.ndarray,
             yaw: float, new_measurement: bool = True,
             stamp: Optional[float] = None) -> StepOutput:
        """One control step from the estimate: x (12, NED/FRD) and its position, velocity
        (map, ENU) and heading (about map z) [m, m/s, rad]. new_measurement False: the same
        odometry as at the last step (a slower odometry, or lost but not yet for
        odom_timeout), which the estimator does not take again: it predicts, and the step runs
        from its prediction (the model from the thrusts commanded since), not from the old
        odometry (no jump test on it either). stamp: the time of x [s] (the measurement's
        stamp; the step's time when new_measurement is False), so the estimator propagates over
        the real interval (a real-time loop's period varies); None: one dt."""
        if self.yaw_enu is None:
            self.yaw_enu = yaw
        event = ''
        t0 = time.perf_counter()
        returned = self.lost_target is not None and new_measurement
        offset = None
        interval = self._interval(stamp)
        if not new_measurement:
            self.estimator.predict(self.thrust_applied, interval)
            if self.estimator.started:
                x, position, velocity = self._estimated()
        else:
            offset = (self._drifted(position, interval) if returned
                      else self._jumped(position))
            if offset is not None:
                self.estimator.reset(x, keep_disturbance=True)   # not learned from the jump
            else:
                self.estimator.update_odometry(x, self.thrust_applied, interval)
            self.measured_position = np.asarray(position, dtype=float).copy()
        self.estimator_ms = 1e3 * (time.perf_counter() - t0)
        if returned:
            lost, self.lost_target, self.lost_steps = self.lost_steps, None, 0
            if offset is None:
                self._resume(position, velocity)
                event = (f'odometry back after {lost} steps: re-joining the path from the '
                         'estimate')
        if offset is not None:
            self.jump_hold = SETTLE_STEPS
            self.reference.hold(position)
            self.reference.shift_spiral(offset)
            self.nmpc.reset()
            event = (f'odometry jumped {np.linalg.norm(offset):.2f} m ({offset[0]:+.2f}, '
                     f'{offset[1]:+.2f}, {offset[2]:+.2f}) from the prediction'
                     f"{' (after an odometry loss)' if returned else ''}: ODOM_JUMP, "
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
        disturbance = self.disturbance()
        x_ref = model_reference(ref.positions[1:], ref.velocities[1:], self.yaw_enu,
                                self._tilt(disturbance))
        near = self.obstacles.nearest(position[None] if self.predicted is None
                                      else self.predicted, self.nmpc.config.n_obstacles)
        result = self.nmpc.solve(x, x_ref, frames.enu_to_ned(near) if len(near) else None,
                                 disturbance)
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
                self.estimator.reset(x)     # it may be what made the NMPC fail
            target = frames.enu_to_ned(self.failsafe_target)
            thrust = self.failsafe.thrust(x, target, x_ref[0, PSI], self._force())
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
        self.thrust_applied = np.asarray(thrust, dtype=float)
        return StepOutput(self.thrust_applied, int(status), message,
                          ref.positions[0], self.predicted, result, event)

    def step_odometry(self, odom, now_ns: int,
                      imu: Optional[ImuSample] | Callable[[], Optional[ImuSample]] = None,
                      age: Optional[float] = None) -> StepOutput:
        """The step of the node (and of the headless runner) at `now_ns` [ns] from the newest
        odometry `odom` (``core_pkg.ros_io.odometry.OdometryState``), `age` [s] old (None,
        lockstep: t_k minus its stamp): beyond odom_timeout the odometry-loss failsafe
        (``step_lost`` with the step's `imu`, None: none; a function giving it: called only
        then), else ``step`` from it, a new measurement when its stamp is not the one the last
        step used (else run at now_ns)."""
        if age is None:
            age = max(0.0, (now_ns - odom.stamp_ns) * 1e-9)
        if age > self.values.odom_timeout:
            return self.step_lost(imu() if callable(imu) else imu, age, now_ns * 1e-9)
        new = odom.stamp_ns != self.measured_ns
        out = self.step(odom.x, odom.position, odom.velocity, odom.yaw, new,
                        (odom.stamp_ns if new else now_ns) * 1e-9)
        self.measured_ns = odom.stamp_ns
        return out

    def _tilt(self, disturbance: Optional[np.ndarray]) -> tuple[float, float]:
        """The reference attitude: level, or with estimation the equilibrium tilt against the
        estimated force (the offset-free target: the NMPC's attitude and body-velocity costs
        then do not pull against the tilt the force needs)."""
        if disturbance is None:
            return 0.0, 0.0
        if self._psi is None or self._psi[0] != self.yaw_enu:    # the heading held: once
            self._psi = (self.yaw_enu, model_reference(np.zeros((1, 3)), np.zeros((1, 3)),
                                                       self.yaw_enu)[0, PSI])
        return equilibrium_tilt(disturbance[:3], self._psi[1], self.params)

    def _estimated(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The estimator's state (NED/FRD) and its position and velocity in map (ENU)."""
        x = self.estimator.state
        position, quaternion, linear, _ = frames.model_state_to_ros(x)
        return x, position, frames.quaternion_to_matrix(quaternion) @ linear

    def _force(self) -> Optional[np.ndarray]:
        d = self.disturbance()
        return None if d is None else d[:3]

    def step_lost(self, imu: Optional[ImuSample], age: float,
                  stamp: Optional[float] = None) -> StepOutput:
        """A control step without new odometry (the last one is `age` s old, beyond
        odom_timeout): the failsafe mode of the module docstring. STALE_INPUT; the NMPC does
        not run (result None). Before any odometry: hover thrust. stamp: the step's time [s]
        (None: one dt after the last step)."""
        est = self.estimator
        if not est.started:
            return StepOutput(self.hover.copy(), int(NmpcStatus.STALE_INPUT),
                              'no odometry yet: hover thrust', np.zeros(3), None, None)
        event = ''
        interval = self._interval(stamp)
        if self.thrust_applied is not None:
            est.predict(self.thrust_applied, interval)
        if imu is not None:
            est.update_imu(imu)
        x = est.state
        if self.lost_target is None:
            # hold where the odometry was lost (its last position), not below the ground
            p = (self.measured_position if self.measured_position is not None
                 else frames.ned_to_enu(x[POSITION]))
            self.lost_target = np.array([p[0], p[1], max(p[2], 0.0)])
            self.lost_psi = float(x[PSI])
            self.reference.hold(self.lost_target)     # the path is re-joined on its return
            self.nmpc.reset()
            self.jump_hold = 0
            event = (f'odometry lost ({age:.2f} s): STALE_INPUT, holding level at '
                     f'{self.lost_target[2]:.2f} m on the model and the '
                     f"{'IMU' if imu is not None else 'commanded thrusts alone (no IMU)'}")
        self.lost_steps += 1
        thrust = self.failsafe.thrust(x, frames.enu_to_ned(self.lost_target), self.lost_psi,
                                      self._force())
        if thrust.shape != (4,) or not np.all(np.isfinite(thrust)):
            thrust = self.hover.copy()
        self.thrust_applied = thrust
        self.predicted = None
        source = 'model + IMU' if imu is not None else 'model only, no IMU'
        return StepOutput(thrust, int(NmpcStatus.STALE_INPUT),
                          f'odometry lost for {age:.1f} s: holding level at the altitude '
                          f'where it was lost ({source})', self.lost_target.copy(), None,
                          None, event)

    def _resume(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """After a jump: re-join the path being flown from here, or continue the helix."""
        manager = self.reference
        if manager.prepared is not None and self.values.mode == 'path':
            waypoints = manager.prepared.waypoints
            if self.rejoin is not None:
                self.rejoin(waypoints, position, velocity)     # held until adopted
                return
            self.adopt(self.path_preparer(position, velocity)(waypoints))
        elif self.values.mode == 'spiral':
            manager.hold_position = None
        self.nmpc.reset()

