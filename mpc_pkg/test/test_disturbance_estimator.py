"""The disturbance estimator (EKF on Eq. (5) with an external force and torque) against the
model itself as the plant, with a known constant wrench: convergence, resets, bounds, the
IMU during an odometry loss; and the estimate as the NMPC's prediction-model parameter."""
import shutil

import numpy as np
import pytest

from mpc_pkg.control_loop import HoverHold
from mpc_pkg.disturbance_estimator import DisturbanceEstimator, ImuSample
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig
from mpc_pkg.ocp import Ocp
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams, rk4_step
from core_pkg.model.state import EULER, POSITION, RATES, STATE_SIZE, VELOCITY

PARAMS = QuadrotorParams()
DT = 0.05
FORCE = np.array([0.8, -0.5, 0.4])          # world NED [N]
TORQUE = np.array([0.01, -0.02, 0.002])     # body FRD [N m]
NOISE = np.repeat([0.05, 0.05, 0.01, 0.02], 3)   # the estimator's default odometry noise


@pytest.fixture(scope='module', params=['compiled', 'vm'])
def make(request, tmp_path_factory):
    if request.param == 'compiled' and shutil.which('gcc') is None:
        pytest.skip('needs gcc')
    cache = (str(tmp_path_factory.mktemp('ekf_cache')) if request.param == 'compiled'
             else None)
    return lambda: DisturbanceEstimator(PARAMS, DT, cache_dir=cache)


def hover_thrust_pd(x):
    """A hover PD law (small angles) keeping the plant near the origin, so it stays near
    hover while the wrench pushes it: thrusts F1..F4 [N]."""
    mixer_inv = np.linalg.inv(PARAMS.mixer())
    total = PARAMS.mass * PARAMS.gravity + 2.0 * x[2] + 2.0 * x[5]
    tau = -np.array([PARAMS.jx, PARAMS.jy, PARAMS.jz]) * (36.0 * x[EULER] + 12.0 * x[RATES])
    return mixer_inv @ np.concatenate([[-total], tau])


def fly(estimator, steps, force=FORCE, torque=TORQUE, noise=0.0, seed=0, x0=None):
    """The model with the wrench as the plant (10 RK4 substeps), odometry = state + seeded
    noise, from x0 (the estimator already started there when it is given); returns the
    plant's last state and the estimates per step."""
    x = np.zeros(STATE_SIZE) if x0 is None else x0.copy()
    thrust = None
    estimates = []
    for k in range(steps):
        rng = np.random.default_rng((seed, k))
        if k or x0 is None:
            estimator.update_odometry(x + noise * NOISE * rng.standard_normal(STATE_SIZE),
                                      thrust)
        estimates.append(estimator.disturbance)
        thrust = hover_thrust_pd(x)
        x = rk4_step(x, thrust, DT, PARAMS, 10, force=force, torque=torque)
    return x, np.array(estimates)


def test_converges_to_a_constant_force_and_torque(make):
    """Noise-free odometry: within 1 s the force is right to 0.02 N and within 3 s the torque
    to 1e-3 N m (the torque's prior is tighter: it is a small term)."""
    est = make()
    _, d = fly(est, 61)
    np.testing.assert_allclose(d[20, :3], FORCE, atol=0.02)
    np.testing.assert_allclose(d[60, :3], FORCE, atol=0.005)
    np.testing.assert_allclose(d[60, 3:], TORQUE, atol=1e-3)


def test_converges_with_noisy_odometry(make):
    """Odometry noise of 5 cm, 5 cm/s, 0.01 rad, 0.02 rad/s (seeded): the force averaged over
    the last second within 0.1 N of the truth after 4 s."""
    est = make()
    _, d = fly(est, 100, noise=1.0, seed=3)
    np.testing.assert_allclose(d[80:, :3].mean(axis=0), FORCE, atol=0.1)
    assert np.all(np.abs(d[80:, 3:].mean(axis=0) - TORQUE) < 0.01)


def test_an_odometry_jump_is_not_learned(make):
    """A 10 m estimator reset: reset(keep_disturbance=True) re-initialises the state there and
    keeps the force; updates after it stay at the force (no 10 m step in the estimate)."""
    est = make()
    x, d = fly(est, 60)
    before = est.disturbance
    x_jump = x.copy()
    x_jump[POSITION] += [10.0, 0.0, 0.0]
    est.reset(x_jump, keep_disturbance=True)
    np.testing.assert_array_equal(est.disturbance, before)
    np.testing.assert_array_equal(est.state, x_jump)
    _, d = fly(est, 20, x0=x_jump)
    assert np.abs(d[:, :3] - FORCE).max() < 0.05


def test_failsafe_reset_zeroes_and_restarts(make):
    est = make()
    fly(est, 40)
    est.reset()
    assert not est.started
    np.testing.assert_array_equal(est.disturbance, np.zeros(6))
    x = np.zeros(STATE_SIZE)
    est.update_odometry(x, np.full(4, PARAMS.hover_thrust))     # starts, learns nothing yet
    np.testing.assert_array_equal(est.disturbance, np.zeros(6))
    np.testing.assert_array_equal(est.state, x)


def test_the_estimate_is_bounded(make):
    """A force of 20 N (beyond what the thrust margin could ever compensate) is clipped at
    m g / 2 per axis."""
    est = make()
    _, d = fly(est, 30, force=np.array([20.0, 0.0, 0.0]), torque=np.zeros(3))
    bound = 0.5 * PARAMS.mass * PARAMS.gravity
    assert np.all(np.abs(d[:, :3]) <= bound + 1e-12)
    assert d[-1, 0] == pytest.approx(bound)


def test_bad_measurements_are_not_used(make):
    """A non-finite or malformed odometry is a missed measurement: the model's prediction
    only (the disturbance, a random walk, is unchanged); a non-finite IMU reading changes
    nothing."""
    est = make()
    fly(est, 20)
    d = est.disturbance
    thrust = np.full(4, PARAMS.hover_thrust)
    x_before = est.state
    est.update_odometry(np.full(STATE_SIZE, np.nan), thrust)
    est.update_odometry(np.zeros(5), thrust)
    np.testing.assert_array_equal(est.disturbance, d)
    assert np.all(np.isfinite(est.state)) and not np.array_equal(est.state, x_before)
    z = est.z.copy()
    est.update_imu(ImuSample(np.full(3, np.inf), np.zeros(3)))
    np.testing.assert_array_equal(est.z, z)


def test_imu_dead_reckoning_holds_the_state_without_odometry(make):
    """Odometry lost for 3 s while holding the origin in the wind of FORCE (HoverHold on the
    estimate with its force): the model with the commanded thrusts and the IMU (attitude,
    rates, specific force) keeps the position estimate within 0.2 m of the truth and the
    force estimate. Without the IMU and without the force (a fresh filter) the estimate drifts
    from the truth by 0.5 f/m t^2 (hand: 0.5 * 1.02 N / 0.8 kg * (3 s)^2 = 5.7 m)."""
    hold = HoverHold(PARAMS)
    est = make()
    x = np.zeros(STATE_SIZE)
    thrust = None
    for k in range(120):
        if k < 60:
            est.update_odometry(x, thrust)
        else:
            est.predict(thrust)
            r_bw = frames.euler_zyx_to_matrix(*x[EULER]).T
            specific = (np.array([0.0, 0.0, -thrust.sum()]) + r_bw @ FORCE) / PARAMS.mass
            est.update_imu(ImuSample(x[EULER].copy(), x[RATES].copy(), specific))
        thrust = hold.thrust(est.state, np.zeros(3), 0.0, est.disturbance[:3])
        x = rk4_step(x, thrust, DT, PARAMS, 10, force=FORCE, torque=TORQUE)
    est.predict(thrust)
    assert np.linalg.norm(est.state[POSITION] - x[POSITION]) < 0.2
    assert np.linalg.norm(x[POSITION]) < 0.5            # and so the vehicle held its place
    np.testing.assert_allclose(est.state[EULER], x[EULER], atol=0.01)
    np.testing.assert_allclose(est.disturbance[:3], FORCE, atol=0.1)
    blind = make()
    blind.update_odometry(x)                 # knows the state, not the force
    for _ in range(60):
        x = rk4_step(x, thrust, DT, PARAMS, 10, force=FORCE)
        blind.predict(thrust)
    drift = np.linalg.norm(blind.state[POSITION] - x[POSITION])
    assert drift == pytest.approx(0.5 * np.linalg.norm(FORCE) / PARAMS.mass * 3.0 ** 2,
                                  rel=0.05)


def test_prediction_model_adds_the_force_as_hand_computed():
    """F(x, du = 0, d) from level hover at rest: thrust balances gravity, so the acceleration
    is f / m exactly (R = I at zero Euler angles, NED = FRD): v = f/m dt, p = f/(2m) dt^2."""
    ocp = Ocp(NmpcConfig(compiled=False), PARAMS)
    d = np.concatenate([FORCE, np.zeros(3)])
    x = ocp.dynamics(np.zeros(STATE_SIZE), np.zeros(4), d).full().ravel()
    np.testing.assert_allclose(x[VELOCITY], FORCE / PARAMS.mass * DT, rtol=1e-12)
    np.testing.assert_allclose(x[POSITION], FORCE / PARAMS.mass * DT ** 2 / 2, rtol=1e-12)
    # a torque about one body axis (no gyroscopic coupling): omega_i = tau_i / J_i dt
    j = np.array([PARAMS.jx, PARAMS.jy, PARAMS.jz])
    for axis in range(3):
        tau = np.zeros(3)
        tau[axis] = TORQUE[axis]
        x = ocp.dynamics(np.zeros(STATE_SIZE), np.zeros(4),
                         np.concatenate([np.zeros(3), tau])).full().ravel()
        np.testing.assert_allclose(x[RATES], tau / j * DT, rtol=1e-12, atol=1e-15)


def test_zero_disturbance_is_todays_controller_bit_for_bit(nmpc_config):
    """solve(..., disturbance=0) takes exactly the steps of solve(...) (Eq. (5) alone); a
    force makes the plan lean into it (the first thrust tilts against a push to the east)."""
    a, b = NmpcController(nmpc_config), NmpcController(nmpc_config)
    x0 = np.zeros(STATE_SIZE)
    x0[2] = -2.0
    x_ref = np.tile(x0, (nmpc_config.horizon, 1))
    for _ in range(3):
        ra, rb = a.solve(x0, x_ref), b.solve(x0, x_ref, None, np.zeros(6))
        np.testing.assert_array_equal(ra.thrust, rb.thrust)
        np.testing.assert_array_equal(ra.predicted_states, rb.predicted_states)
    east = NmpcController(nmpc_config).solve(x0, x_ref, None, np.array([0, 1.0, 0, 0, 0, 0]))
    # against a force along +y (east): roll left (negative phi) needs tau_1 < 0: F4 < F2
    assert east.thrust[3] < east.thrust[1]
    assert np.all(east.predicted_states[1:, 6] <= 1e-9)
