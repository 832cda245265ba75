"""Offset-free NMPC: an extended Kalman filter on Eq. (5) augmented with an external force and
torque, the disturbance the prediction model then adds (ocp.DISTURBANCE_SIZE parameters).

Filter state z (18) = [x (12, the model state, NED/FRD); f (3) external force, world NED [N];
tau (3) external torque, body FRD [N m]]. Process model over an interval h (the control
interval dt, or the time between two measurements' stamps) with the rotor thrusts F applied
then (zero-order hold):
    x+ = rk4_step(x, F, h, force=f, torque=tau)    (Eq. (5) plus f, tau: the model's hook)
    f+ = f + w_f,  tau+ = tau + w_tau              (random walks, w ~ N(0, q^2 h))
Measurements: odometry, the whole state x (H = [I 0], the angle residuals wrapped); while the
odometry is lost, the IMU: the attitude (ZYX Euler), the body rates and the specific force
a_s = (-(F1 + .. + F4) e_z + R(eta) f) / m (body FRD, what an accelerometer reads), which keeps
the force observable and the dead-reckoned velocity honest. Jacobians of both models come from
the same CasADi expressions (compiled into the NMPC's cache when a compiler is there).

Bounds: |f_i| <= force_max (default m g / 2), |tau_i| within the mixer's authority
(2 L du_max roll/pitch, 4 gamma du_max yaw). Resets (``reset``): the state re-initialised at a
measurement with the disturbance either kept (an odometry jump: the jump is the estimator's, not
a force, so it is not learned) or zeroed (the failsafe, a restart). No ROS here.
"""
from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass
from typing import Optional

import casadi as ca
import numpy as np

from mpc_pkg import codegen
from mpc_pkg.buffered_call import BufferedCall
from mpc_pkg.ocp import DISTURBANCE_SIZE
from core_pkg.model import frames, quadrotor_model
from core_pkg.model.quadrotor_model import QuadrotorParams, casadi_backend, rk4_step
from core_pkg.model.state import EULER, INPUT_SIZE, PHI, POSITION, PSI, RATES, STATE_SIZE

_log = logging.getLogger(__name__)
NZ = STATE_SIZE + DISTURBANCE_SIZE
FORCE = slice(STATE_SIZE, STATE_SIZE + 3)        # in z
TORQUE = slice(STATE_SIZE + 3, NZ)
IMU_SIZE = 9                                     # euler (3), rates (3), specific force (3)
NO_MEASUREMENT = 1.0e12                          # variance of a row that is not measured
FUNCTIONS = ('ekf_predict', 'ekf_odom', 'ekf_imu')     # build_functions' names
MAX_INTERVAL = 1.0          # longest propagation in one call [s] (a stalled clock, a pause)
_WRAPPED = (PHI, PSI)                            # angles the simulator wraps to [-pi, pi)


@dataclass(frozen=True)
class EstimatorSettings:
    """Noise model of the filter (standard deviations), SI units, model frames."""

    odom_position: float = 0.05        # odometry position noise [m]
    odom_velocity: float = 0.05        # odometry body velocity noise [m/s]
    odom_angle: float = 0.01           # odometry Euler angle noise [rad]
    odom_rate: float = 0.02            # odometry body rate noise [rad/s]
    imu_angle: float = 0.01            # IMU attitude noise [rad]
    imu_rate: float = 0.01             # IMU rate noise [rad/s]
    imu_accel: float = 0.2             # IMU specific force noise [m/s^2]
    process_position: float = 0.005    # model error per interval, position [m]
    process_velocity: float = 0.02     # model error per interval, velocity [m/s]
    process_angle: float = 0.005       # model error per interval, angles [rad]
    process_rate: float = 0.05         # model error per interval, rates [rad/s]
    force_walk: float = 1.0            # random walk of the force [N / sqrt(s)]
    torque_walk: float = 0.01          # random walk of the torque [N m / sqrt(s)]
    force_initial: float = 0.5         # prior standard deviation of the force [N]
    torque_initial: float = 0.005      # prior standard deviation of the torque [N m]
    force_max: float = 0.0             # |f_i| bound [N]; 0 = m g / 2

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'estimator setting {name} must be finite and >= 0, '
                                 f'got {value}')


def _wrap_rows(residual, rows):
    """The residual with the angle entries `rows` wrapped to [-pi, pi) (CasADi)."""
    out = [residual[i] for i in range(residual.shape[0])]
    for i in rows:
        out[i] = out[i] - 2.0 * math.pi * ca.floor((out[i] + math.pi) / (2.0 * math.pi))
    return ca.vertcat(*out)


def _correct(z, p, h_jac, residual, r):
    """The Kalman update z + K res, P - K H P (symmetrised), K = P H' (H P H' + diag r)^-1."""
    pht = ca.mtimes(p, h_jac.T)
    s = ca.mtimes(h_jac, pht) + ca.diag(r)
    gain = ca.solve(s, pht.T, 'qr').T
    p_new = p - ca.mtimes(gain, pht.T)
    return z + ca.mtimes(gain, residual), 0.5 * (p_new + p_new.T)


def build_functions(params: QuadrotorParams) -> dict[str, ca.Function]:
    """The filter's steps as CasADi functions, from Eq. (5)'s one definition
    (quadrotor_model): ekf_predict(z, P, F, q, h) -> (z, P) over an interval h [s] with the
    thrusts F and the process variances q (18) of that interval; ekf_odom(z, P, F, q, h, y, r)
    -> (z_pred, z, P): the same prediction, then the correction with a measured state y (12)
    of variances r (one call per control step); ekf_imu(z, P, F, y, r) -> (z, P) with an IMU
    reading y = (Euler, rates, specific force) (9) of variances r."""
    lib = casadi_backend()
    x, u = ca.SX.sym('x', STATE_SIZE), ca.SX.sym('F', INPUT_SIZE)
    d, hs = ca.SX.sym('d', DISTURBANCE_SIZE), ca.SX.sym('h')
    zs = ca.vertcat(x, d)
    x_next = rk4_step(x, u, hs, params, 1, lib, d[0:3], d[3:6])
    r = ca.vertcat(*[ca.horzcat(*row) for row in quadrotor_model.rotation_world_to_body(
        x[PHI], x[PHI + 1], x[PSI], lib)])
    specific = (ca.vertcat(0.0, 0.0, -ca.sum1(u)) + ca.mtimes(r, d[0:3])) / params.mass
    h_imu = ca.vertcat(x[EULER], x[RATES], specific)
    process = ca.Function('process', [x, u, d, hs], [x_next, ca.jacobian(x_next, zs)])
    imu_model = ca.Function('imu_model', [x, u, d], [h_imu, ca.jacobian(h_imu, zs)])

    z, p = ca.MX.sym('z', NZ), ca.MX.sym('P', NZ, NZ)
    um, q, h = ca.MX.sym('F', INPUT_SIZE), ca.MX.sym('q', NZ), ca.MX.sym('h')
    xz, dz = z[:STATE_SIZE], z[STATE_SIZE:]
    xn, a = process(xz, um, dz, h)
    phi = ca.vertcat(a, ca.horzcat(ca.MX.zeros(DISTURBANCE_SIZE, STATE_SIZE),
                                   ca.MX.eye(DISTURBANCE_SIZE)))
    p_pred = ca.mtimes(ca.mtimes(phi, p), phi.T) + ca.diag(q)
    z_pred = _wrap_rows(ca.vertcat(xn, dz), _WRAPPED)
    predict = ca.Function('ekf_predict', [z, p, um, q, h], [z_pred, 0.5 * (p_pred + p_pred.T)],
                          ['z', 'P', 'F', 'q', 'h'], ['z_next', 'P_next'])

    y, ro = ca.MX.sym('y', STATE_SIZE), ca.MX.sym('r', STATE_SIZE)
    h_odom = ca.horzcat(ca.MX.eye(STATE_SIZE), ca.MX.zeros(STATE_SIZE, DISTURBANCE_SIZE))
    p_pred = 0.5 * (p_pred + p_pred.T)
    zo, po = _correct(z_pred, p_pred, h_odom, _wrap_rows(y - z_pred[:STATE_SIZE], _WRAPPED),
                      ro)
    odom = ca.Function('ekf_odom', [z, p, um, q, h, y, ro],
                       [z_pred, _wrap_rows(zo, _WRAPPED), po],
                       ['z', 'P', 'F', 'q', 'h', 'y', 'r'], ['z_pred', 'z_next', 'P_next'])

    yi, ri = ca.MX.sym('y', IMU_SIZE), ca.MX.sym('r', IMU_SIZE)
    h, h_jac = imu_model(xz, um, dz)
    zi, pi = _correct(z, p, h_jac, _wrap_rows(yi - h, (0, 2)), ri)
    imu = ca.Function('ekf_imu', [z, p, um, yi, ri], [_wrap_rows(zi, _WRAPPED), pi],
                      ['z', 'P', 'F', 'y', 'r'], ['z_next', 'P_next'])
    return {f.name(): f for f in (predict, odom, imu)}


def _load_functions(params: QuadrotorParams, cache_dir=None,
                    flags: tuple = ('-O2',)) -> dict[str, ca.Function]:
    """build_functions compiled into the NMPC's cache (one shared object, built once), or on
    CasADi's VM without a cache directory or a compiler."""
    if cache_dir is None:
        return build_functions(params)
    key = codegen.cache_key({'params': asdict(params), 'flags': flags},
                            [__file__, quadrotor_model.__file__, codegen.__file__])
    try:
        return codegen.load_or_build_many(
            'ekf', list(FUNCTIONS), key, cache_dir,
            lambda: list(build_functions(params).values()), flags)[0]
    except (RuntimeError, OSError) as exc:
        _log.warning('compiled estimator unavailable (%s): CasADi VM', exc)
        return build_functions(params)


@dataclass(frozen=True)
class ImuSample:
    """An IMU reading in the model frames: ZYX Euler angles of FRD in NED [rad], body rates
    FRD [rad/s], specific force FRD [m/s^2] (None when the IMU gives none)."""

    euler: np.ndarray
    rates: np.ndarray
    specific_force: Optional[np.ndarray] = None

    @classmethod
    def from_ros(cls, quaternion, rates_flu, specific_force_flu=None) -> 'ImuSample':
        """From the REP-103 quantities of sensor_msgs/Imu: the orientation (x, y, z, w) of
        base_link in map (ENU), the rates and the specific force in base_link (FLU)."""
        return cls(np.array(frames.quaternion_enu_flu_to_euler_ned_frd(quaternion)),
                   frames.flu_to_frd(rates_flu),
                   None if specific_force_flu is None else frames.flu_to_frd(
                       specific_force_flu))

    @classmethod
    def of_fields(cls, quaternion, rates_flu, specific_force_flu, usable: bool = True,
                  specific_given: bool = True) -> Optional['ImuSample']:
        """The sample of sensor_msgs/Imu's fields (float64 arrays, as ``from_ros``), None when
        it has no usable orientation or rates (`usable` False: a covariance of -1 says there is
        none) or non-finite ones; a specific force not given (-1) or non-finite is left out.
        The NMPC node reads its imu this way, the headless runner the simulator's readings."""
        q, w, a = (np.asarray(v, dtype=float) for v in (quaternion, rates_flu,
                                                        specific_force_flu))
        if not usable or not (np.all(np.isfinite(q)) and np.all(np.isfinite(w))) \
                or np.linalg.norm(q) < 1e-9:
            return None
        return cls.from_ros(q, w, a if specific_given and np.all(np.isfinite(a)) else None)


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class DisturbanceEstimator:
    """The EKF of the module docstring. Call ``predict(thrust)`` once per control interval with
    the thrusts applied in it, then ``update_odometry(x)`` (or ``update_imu`` while the
    odometry is lost); ``disturbance`` is the estimate the NMPC predicts with. The filter's
    algebra runs in compiled C (build_functions) when a cache directory is given."""

    def __init__(self, params: QuadrotorParams, dt: float,
                 settings: EstimatorSettings = EstimatorSettings(), cache_dir=None,
                 flags: tuple = ('-O2',)) -> None:
        self.params, self.dt, self.settings = params, float(dt), settings
        functions = _load_functions(params, cache_dir, flags)
        self._predict = BufferedCall(functions['ekf_predict'])
        self._odom = BufferedCall(functions['ekf_odom'])
        self._imu = BufferedCall(functions['ekf_imu'])
        s = settings
        # process variances per second (the model errors are given per control interval dt)
        self._q_rate = np.concatenate([
            np.full(3, s.process_position), np.full(3, s.process_velocity),
            np.full(3, s.process_angle), np.full(3, s.process_rate),
            np.full(3, s.force_walk * math.sqrt(dt)),
            np.full(3, s.torque_walk * math.sqrt(dt))]) ** 2 / dt
        self._r_odom = np.concatenate([
            np.full(3, s.odom_position), np.full(3, s.odom_velocity),
            np.full(3, s.odom_angle), np.full(3, s.odom_rate)]) ** 2
        self._r_imu = np.concatenate([
            np.full(3, s.imu_angle), np.full(3, s.imu_rate), np.full(3, s.imu_accel)]) ** 2
        self._r_imu_attitude = self._r_imu.copy()
        self._r_imu_attitude[6:] = NO_MEASUREMENT
        force_max = s.force_max or 0.5 * params.mass * params.gravity
        self.bound = np.concatenate([
            np.full(3, force_max),
            [2.0 * params.arm_length * params.du_max] * 2,
            [4.0 * params.gamma * params.du_max]])
        self._prior = np.concatenate([np.full(3, s.force_initial),
                                      np.full(3, s.torque_initial)]) ** 2
        self.z: Optional[np.ndarray] = None      # None: not started (no measurement yet)
        self.P = np.zeros((NZ, NZ))
        self._thrust = np.full(INPUT_SIZE, params.hover_thrust)
        # the disturbance and its covariance the next start takes (after reset(None))
        self._kept = (np.zeros(DISTURBANCE_SIZE), np.diag(self._prior))
        self.resets = 0

    @property
    def started(self) -> bool:
        return self.z is not None

    @property
    def disturbance(self) -> np.ndarray:
        """(6,) [force, world NED [N]; torque, body FRD [N m]]; zero before the first
        measurement."""
        return np.zeros(DISTURBANCE_SIZE) if self.z is None else self.z[STATE_SIZE:].copy()

    @property
    def at_bound(self) -> bool:
        """Some component of the disturbance sits at its bound."""
        return self.z is not None and bool(np.any(np.abs(self.z[STATE_SIZE:])
                                                  >= self.bound * (1.0 - 1e-9)))

    @property
    def state(self) -> Optional[np.ndarray]:
        """(12,) the filtered model state (NED/FRD), None before the first measurement."""
        return None if self.z is None else self.z[:STATE_SIZE].copy()

    def reset(self, x: Optional[np.ndarray] = None, keep_disturbance: bool = False) -> None:
        """Forget the state (re-initialised at x when given, else at the next odometry); the
        disturbance is kept with its covariance (keep_disturbance: an odometry jump, which
        says nothing about the force) or zeroed with the prior covariance (failsafe, restart).
        Nothing is learned from the reset itself: no update with x."""
        if keep_disturbance and self.started:
            self._kept = (self.disturbance, self.P[STATE_SIZE:, STATE_SIZE:].copy())
        elif not keep_disturbance:
            self._kept = (np.zeros(DISTURBANCE_SIZE), np.diag(self._prior))
        self.resets += 1
        self.z = None
        if x is not None:
            self.update_odometry(x)

    def _start(self, x: np.ndarray) -> None:
        d, p_dd = self._kept
        self.z = np.concatenate([x, d])
        self.P = np.zeros((NZ, NZ))
        self.P[np.diag_indices(STATE_SIZE)] = self._r_odom
        self.P[STATE_SIZE:, STATE_SIZE:] = p_dd

    def predict(self, thrust: Optional[np.ndarray], interval: Optional[float] = None) -> None:
        """Propagate z over `interval` [s] (None: dt) with the rotor thrusts [N] applied in it
        (None: the last ones)."""
        thrust = self._applied(thrust)
        if self.z is not None:
            h = self._interval(interval)
            self._accept(*self._predict(self.z, self.P.reshape(-1), thrust,
                                        self._q_rate * h, h))

    def _interval(self, interval: Optional[float]) -> float:
        """The propagation interval [s]: dt when None, else within [0, MAX_INTERVAL]."""
        if interval is None or not math.isfinite(interval):
            return self.dt
        return min(max(float(interval), 0.0), MAX_INTERVAL)

    def _applied(self, thrust: Optional[np.ndarray]) -> np.ndarray:
        """The thrusts of the interval (the last ones when None or non-finite) [N]."""
        if thrust is not None:
            thrust = np.asarray(thrust, dtype=float)
            if thrust.shape == (INPUT_SIZE,) and math.isfinite(thrust.sum()):
                self._thrust = thrust
        return self._thrust

    def predicted_position(self, thrust: Optional[np.ndarray],
                           interval: Optional[float] = None) -> Optional[np.ndarray]:
        """Where the model puts the vehicle after `interval` (None: dt) without a
        measurement (NED [m]); None before the filter started."""
        if self.z is None:
            return None
        h = self._interval(interval)
        return self._predict(self.z, self.P.reshape(-1), self._applied(thrust),
                             self._q_rate * h, h)[0][POSITION].copy()

    def update_odometry(self, x: np.ndarray, thrust: Optional[np.ndarray] = None,
                        interval: Optional[float] = None) -> None:
        """One step with odometry, `interval` [s] after the last state (None: dt; 0: the
        same instant, a correction only): predict with the thrusts applied in it (None: the
        last ones), then correct with the measured state x (12, NED/FRD). The first one (or
        the first after a reset) starts the filter at x. Non-finite x: prediction only."""
        x = np.asarray(x, dtype=float)
        measured = x.shape == (STATE_SIZE,) and math.isfinite(x.sum())
        if self.z is None:
            if measured:
                self._start(x)
            return
        if not measured:
            self.predict(thrust, interval)
            return
        h = self._interval(interval)
        self._accept(*self._odom(self.z, self.P.reshape(-1), self._applied(thrust),
                                 self._q_rate * h, h, x, self._r_odom)[1:])

    def update_imu(self, imu: ImuSample) -> None:
        """Correct with an IMU reading (without a specific force: attitude and rates only)."""
        if self.z is None:
            return
        with_force = imu.specific_force is not None
        meas = np.concatenate([imu.euler, imu.rates, imu.specific_force if with_force
                               else np.zeros(3)]).astype(float)
        if meas.shape != (IMU_SIZE,) or not np.all(np.isfinite(meas)):
            return
        self._accept(*self._imu(self.z, self.P.reshape(-1), self._thrust, meas,
                                self._r_imu if with_force else self._r_imu_attitude))

    def _accept(self, z: np.ndarray, p: np.ndarray) -> None:
        """Take a step's result (the disturbance clipped to its bounds); a non-finite one
        restarts the filter at the next odometry, with the disturbance zeroed."""
        if not math.isfinite(z.sum() + p.sum()):
            _log.warning('disturbance estimator diverged: reset')
            self.reset(None)
            return
        self.z = z.copy()
        self.P = p.reshape(NZ, NZ).copy()       # symmetric: column- = row-major
        d = self.z[STATE_SIZE:]
        np.minimum(d, self.bound, out=d)
        np.maximum(d, -self.bound, out=d)


def equilibrium_tilt(force_ned: np.ndarray, psi: float,
                     params: QuadrotorParams) -> tuple[float, float]:
    """(phi, theta) [rad] at which the thrust, along -z of FRD, cancels gravity and the
    external force (world NED [N]) at heading psi: body z = (m g e_z + f) / |m g e_z + f|,
    seen in the heading frame as (sin theta cos phi, -sin phi, cos theta cos phi) (ZYX)."""
    z_b = np.array([0.0, 0.0, params.mass * params.gravity]) + np.asarray(force_ned, float)
    norm = float(np.linalg.norm(z_b))
    if not (math.isfinite(norm) and norm > 0.0 and z_b[2] > 0.0):
        return 0.0, 0.0
    z_b /= norm
    c, s = math.cos(psi), math.sin(psi)
    zx, zy = c * z_b[0] + s * z_b[1], -s * z_b[0] + c * z_b[1]
    return -math.asin(max(-1.0, min(1.0, zy))), math.atan2(zx, z_b[2])


def body_torque_to_world(torque_frd: np.ndarray, euler: np.ndarray) -> np.ndarray:
    """A body FRD torque [N m] expressed in world NED (for publishing in map)."""
    r = np.array(quadrotor_model.rotation_world_to_body(*euler))
    return r.T @ np.asarray(torque_frd, dtype=float)
