"""Odometry as an estimator gives it (latency, rate, outage, white noise, random-walk biases)
and the IMU's noise and frames, against the definitions in odometry_noise / imu."""
import math

import numpy as np
import pytest

from core_pkg.model import frames
from sim_pkg.sim.imu import ImuNoise, ImuSensor
from sim_pkg.sim.odometry_noise import OdometryNoise, OdometrySensor

DT = 0.05


def states(n):
    """A state whose position x is the step number, so the measured step can be read off."""
    out = np.zeros((n, 12))
    out[:, 0] = np.arange(n)
    return out


def test_latency_measures_step_k_minus_latency_with_its_stamp():
    sensor = OdometrySensor(OdometryNoise(latency=3), DT)
    xs = states(10)
    got = [sensor.measure(k, xs[k], f'stamp{k}') for k in range(10)]
    for k, (z, stamp) in enumerate(got):
        m = max(k - 3, 0)
        assert z[0] == m and stamp == f'stamp{m}'
    assert sensor.measure(9, xs[9], 'stamp9') is got[9]       # the same step again: same answer


def test_rate_and_outage():
    sensor = OdometrySensor(OdometryNoise(rate=5.0, outage_start=1.0, outage_duration=0.5), DT)
    xs = states(60)
    published = [k for k in range(60) if sensor.measure(k, xs[k], k) is not None]
    # every 4th step (5 Hz of 20 Hz), none in [1.0, 1.5) s = steps 20 .. 29
    assert published == [k for k in range(0, 60, 4) if not 20 <= k < 30]
    with pytest.raises(ValueError, match='step rate'):
        OdometrySensor(OdometryNoise(rate=30.0), DT)


def test_white_noise_and_random_walk_bias_statistics():
    """200 seeds x 400 steps: the measured error at step k has variance
    sigma^2 + sigma_b^2 k dt (bias walk from b_0 = 0) per component, within 10 %."""
    noise = OdometryNoise(position_noise=0.02, velocity_noise=0.05, attitude_noise=0.01,
                          omega_noise=0.03, position_bias_walk=0.01, velocity_bias_walk=0.02,
                          attitude_bias_walk=0.002, omega_bias_walk=0.004)
    x = np.zeros(12)
    errors = []
    for seed in range(200):
        sensor = OdometrySensor(noise, DT, seed=seed)
        errors.append([sensor.measure(k, x, k)[0] for k in range(400)])
    errors = np.array(errors)                       # (seed, step, 12)
    white = np.repeat([0.02, 0.05, 0.01, 0.03], 3)
    walk = np.repeat([0.01, 0.02, 0.002, 0.004], 3)
    for k in (1, 100, 399):
        expected = white ** 2 + walk ** 2 * k * DT
        assert errors[:, k, :].var(axis=0) == pytest.approx(expected, rel=0.25)
    pooled = errors[:, 399, :].reshape(200, 4, 3).transpose(0, 2, 1).reshape(600, 4).var(axis=0)
    assert pooled == pytest.approx(white[::3] ** 2 + walk[::3] ** 2 * 399 * DT, rel=0.10)


def test_odometry_is_a_function_of_the_seed_and_the_step():
    noise = OdometryNoise(position_noise=0.02, position_bias_walk=0.01)

    def run(seed, vehicle=0):
        s = OdometrySensor(noise, DT, seed, vehicle)
        return np.array([s.measure(k, np.zeros(12), k)[0] for k in range(50)])
    assert np.array_equal(run(5), run(5))
    assert not np.array_equal(run(5), run(6))
    assert not np.array_equal(run(5), run(5, vehicle=1))


def test_imu_frames_without_noise():
    """Rolled 0.3 rad, yawed 1 rad, rates (0.1, 0.2, 0.3) FRD: the gyro reads them in FLU, the
    orientation is odometry's quaternion, the accelerometer the specific force in FLU."""
    x = np.zeros(12)
    x[6], x[8], x[9:12] = 0.3, 1.0, [0.1, 0.2, 0.3]
    reading = ImuSensor(ImuNoise(), DT).measure(0, x, np.array([0.0, 0.0, -9.81]))
    assert reading.angular_velocity == pytest.approx([0.1, -0.2, -0.3])
    assert reading.linear_acceleration == pytest.approx([0.0, 0.0, 9.81])
    assert reading.orientation == pytest.approx(
        frames.euler_ned_frd_to_quaternion_enu_flu(0.3, 0.0, 1.0))


def test_imu_noise_and_bias_walk_statistics():
    noise = ImuNoise(accel_noise=0.05, gyro_noise=0.005, accel_bias_walk=0.01,
                     gyro_bias_walk=0.002)
    f = np.array([0.0, 0.0, -9.81])
    acc, gyro = [], []
    for seed in range(300):
        sensor = ImuSensor(noise, DT, seed=seed)
        readings = [sensor.measure(k, np.zeros(12), f) for k in range(100)]
        acc.append(readings[-1].linear_acceleration - [0.0, 0.0, 9.81])
        gyro.append(readings[-1].angular_velocity)
    t = 99 * DT
    assert np.var(acc) == pytest.approx(0.05 ** 2 + 0.01 ** 2 * t, rel=0.10)
    assert np.var(gyro) == pytest.approx(0.005 ** 2 + 0.002 ** 2 * t, rel=0.10)


def test_bad_noise_parameters_are_refused():
    with pytest.raises(ValueError, match='position_noise'):
        OdometryNoise(position_noise=-1.0)
    with pytest.raises(ValueError, match='latency'):
        OdometryNoise(latency=-1)
    with pytest.raises(ValueError, match='gyro_noise'):
        ImuNoise(gyro_noise=math.nan)


def test_imu_message_carries_the_reading_and_the_noise_variances():
    pytest.importorskip('sensor_msgs')
    from std_msgs.msg import Header

    from sim_pkg.sim.imu import ImuReading
    from sim_pkg.sim.sim_outputs import imu_msg
    reading = ImuReading(np.array([0.0, 0.0, 0.6, 0.8]), np.array([0.1, -0.2, 0.3]),
                         np.array([0.5, 0.0, 9.81]))
    msg = imu_msg(reading, ImuNoise(accel_noise=0.05, gyro_noise=0.01, attitude_noise=0.02),
                  Header(frame_id='base_link'))
    assert msg.header.frame_id == 'base_link'
    assert [msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w] == [
        0.0, 0.0, 0.6, 0.8]
    assert [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z] == [
        0.1, -0.2, 0.3]
    assert msg.linear_acceleration.z == 9.81
    assert list(msg.linear_acceleration_covariance) == pytest.approx(
        [0.0025, 0, 0, 0, 0.0025, 0, 0, 0, 0.0025])
    assert msg.angular_velocity_covariance[4] == pytest.approx(1e-4)
    assert msg.orientation_covariance[8] == pytest.approx(4e-4)
