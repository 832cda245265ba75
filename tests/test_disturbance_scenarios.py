"""The disturbed plant end to end: the `field` profile (turbulence, drag, motor lag, payload,
odometry and IMU noise, all seeded) flown twice by tools/demo.py, the second time beside a
CPU-bound process, records the same flight: every step's thrusts, odometry, IMU and ground truth
equal to 1e-9 (lockstep: nothing depends on wall time or load)."""
import subprocess
import sys

import numpy as np
import pytest
from test_scenarios import fly, recorded_steps

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FIELD_ARGS = ('--world', 'paper_obstacles', '--disturbance', 'field', '--duration', '15')
TOPICS = ('/rotor_thrusts', '/odom', '/imu', '/true_odom', '/wind', '/true_disturbance')


def values(msg) -> np.ndarray:
    """The numbers of a message of TOPICS."""
    if hasattr(msg, 'thrust'):
        return np.array(msg.thrust)
    if hasattr(msg, 'pose'):
        p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        return np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w, t.linear.x, t.linear.y,
                         t.linear.z, t.angular.x, t.angular.y, t.angular.z])
    if hasattr(msg, 'linear_acceleration'):
        q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        return np.array([q.x, q.y, q.z, q.w, w.x, w.y, w.z, a.x, a.y, a.z])
    if hasattr(msg, 'wrench'):
        f, t = msg.wrench.force, msg.wrench.torque
        return np.array([f.x, f.y, f.z, t.x, t.y, t.z])
    return np.array([msg.vector.x, msg.vector.y, msg.vector.z])


def per_step(bag) -> dict:
    data = recorded_steps(bag, TOPICS)
    out = {}
    for topic in TOPICS:
        steps = {}
        for k, _raw, msg in data[topic]:
            steps.setdefault(k, values(msg))
        out[topic] = steps
    return out


def test_the_field_profile_is_the_same_flight_twice_loaded_or_not(field_demo, tmp_path):
    idle_run, idle_bag = field_demo
    hog = subprocess.Popen([sys.executable, '-c', 'while 1: pass'])
    try:
        loaded_run, loaded_bag = fly(tmp_path / 'loaded', *FIELD_ARGS)
    finally:
        hog.kill()
        hog.wait()
    for run in (idle_run, loaded_run):          # the goal is not the point here (15 s)
        assert 'summary' in run.stdout, run.stdout + run.stderr
    a, b = per_step(idle_bag), per_step(loaded_bag)
    wind = np.array([a['/wind'][k] for k in sorted(a['/wind'])])
    assert np.linalg.norm(wind, axis=1).std() > 0.1          # the turbulence is there
    noise = [a['/odom'][k][:3] - a['/true_odom'][k][:3]
             for k in sorted(set(a['/odom']) & set(a['/true_odom']))]
    assert np.abs(noise).max() > 0.01                        # and the odometry noise
    for topic in TOPICS:
        common = sorted(set(a[topic]) & set(b[topic]))
        assert min(a[topic]) == min(b[topic]) == 0, topic    # both from step 0
        assert len(common) >= 250, (topic, len(common))
        assert common == sorted(a[topic])[:len(common)], topic
        worst = max(float(np.abs(a[topic][k] - b[topic][k]).max()) for k in common)
        assert worst <= 1e-9, (topic, worst)
