"""The paper's scenarios end to end: the README's main job (tools/demo.py: simulator, planner,
NMPC and recorder as separate processes) flies them, and the recorded bag is checked here
against the Table 1 bounds, the true clearance and the goal, independently of the demo's own
summary."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parent.parent
HOVER = 0.8 * 9.81 / 4


def fly(tmp_path, *args, timeout=600):
    bag = tmp_path / 'bag'
    cmd = [sys.executable, str(REPO / 'tools' / 'demo.py'), '--no-figures',     # compiled NMPC
           '--out', str(bag), *args]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=os.environ.copy())
    return run, bag


def recorded(bag, ns=''):
    from sim_pkg.analysis.plot_run import read_run
    return read_run(bag, ns)


def check_flight(run, goal, clearance_min, check_bounds=True):
    odom, sim, mpc = run['odom'], run['sim_status'], run['mpc_status']
    p = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z] for m in odom])
    assert np.linalg.norm(p[-1] - goal) <= 0.5, f'ended {p[-1]}, goal {goal}'
    assert min(s.clearance for s in sim) >= clearance_min
    assert sim[-1].collision_count == 0
    if check_bounds:
        du = max(np.abs(np.array(s.applied_thrust) - HOVER).max() for s in sim)
        v = max(max(abs(m.twist.twist.linear.x), abs(m.twist.twist.linear.y),
                    abs(m.twist.twist.linear.z)) for m in odom)
        w = max(max(abs(m.twist.twist.angular.x), abs(m.twist.twist.angular.y),
                    abs(m.twist.twist.angular.z)) for m in odom)
        assert du <= 1.96 + 1e-9 and v <= 5.0 and w <= 2.0, (du, v, w)
        for m in mpc:        # tracking bound, or the slack that relaxed it is reported
            e = max(abs(m.tracking_error.x), abs(m.tracking_error.y), abs(m.tracking_error.z))
            assert e <= 2.5 or m.status == 1, (e, m.status)


@pytest.fixture(scope='module')
def paper_flight(tmp_path_factory):
    run, bag = fly(tmp_path_factory.mktemp('paper'), '--world', 'paper_obstacles')
    assert run.returncode == 0, run.stdout + run.stderr
    return run, recorded(bag), bag


def test_section_4_2_paper_obstacles(paper_flight):
    run, data, _ = paper_flight
    assert 'goal reached          yes' in run.stdout
    check_flight(data, np.array([20.0, 15.0, 6.0]), clearance_min=1.0 - 0.05)


@pytest.mark.parametrize('world', ['forest', 'city'])
def test_forest_and_city_reach_the_goal_without_collision(tmp_path, world):
    from sim_pkg.sim.worlds import load_world
    run, bag = fly(tmp_path, '--world', world, '--duration', '120')
    assert run.returncode == 0, run.stdout + run.stderr
    check_flight(recorded(bag), np.asarray(load_world(world).goal), clearance_min=0.25,
                 check_bounds=False)


def test_the_stack_works_the_same_under_a_namespace(tmp_path):
    run, bag = fly(tmp_path, '--world', 'paper_obstacles', '--namespace', '/drone1')
    assert run.returncode == 0, run.stdout + run.stderr
    data = recorded(bag, '/drone1')
    check_flight(data, np.array([20.0, 15.0, 6.0]), clearance_min=1.0 - 0.05)
    # (the planner replans asynchronously when sensed obstacles block its path, so two runs
    # are not compared step for step; the replay test below checks determinism of the NMPC)


def test_replay_into_a_fresh_controller_reproduces_the_thrusts(paper_flight, ros_node, procs):
    """Feed the recorded odom, obstacles, map_cloud and planned_path, step by step in recorded
    order, into a new nmpc_controller: it must command the recorded rotor_thrusts (1e-6 N)."""
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Odometry, Path as PathMsg
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2

    _, data, _ = paper_flight
    key = lambda m: (m.header.stamp.sec, m.header.stamp.nanosec)   # noqa: E731
    recorded_thrust = {key(m): np.array(m.thrust) for m in data['rotor_thrusts']}
    # each planned path was taken up at the odometry step its reference_path is stamped with
    paths = {key(r): p for r, p in zip(data['reference_path'], data['planned_path'])}
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    odom_pub = ros_node.create_publisher(Odometry, 'odom', 10)
    cloud_pub = ros_node.create_publisher(PointCloud2, 'obstacles', 10)
    map_pub = ros_node.create_publisher(PointCloud2, 'map_cloud', latched)
    path_pub = ros_node.create_publisher(PathMsg, 'planned_path', latched)
    got = {}
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts',
                                 lambda m: got.setdefault(key(m), np.array(m.thrust)), 10)
    map_pub.publish(data['map_cloud'][-1])
    # the flight's solver (compiled), one step per odometry stamp as in the flight (sim time,
    # no lockstep sync: the replay has no sim_status)
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': True,
                                                       'lockstep_sync': False})
    assert spin_until(ros_node, lambda: odom_pub.get_subscription_count() > 0 and
                      'NMPC ready' in nmpc.output(), 30.0), nmpc.output()
    spin_until(ros_node, lambda: False, 1.0)
    clouds = sorted(data['obstacles'], key=key)
    odoms = sorted({key(m): m for m in data['odom']}.values(), key=key)
    if key(odoms[0]) in paths:          # the first path was there before the first step
        path_pub.publish(paths.pop(key(odoms[0])))
        spin_until(ros_node, lambda: False, 1.0)
    worst, compared = 0.0, 0
    for odom in odoms:
        while clouds and key(clouds[0]) <= key(odom):
            cloud_pub.publish(clouds.pop(0))
        spin_until(ros_node, lambda: False, 0.01)
        odom_pub.publish(odom)
        assert spin_until(ros_node, lambda: key(odom) in got, 10.0), nmpc.output()
        if key(odom) in paths:
            n = nmpc.output().count('new path')
            path_pub.publish(paths.pop(key(odom)))
            assert spin_until(ros_node, lambda: nmpc.output().count('new path') > n, 10.0), nmpc.output()
        if key(odom) in recorded_thrust:
            worst = max(worst, float(np.abs(got[key(odom)] - recorded_thrust[key(odom)]).max()))
            compared += 1
    assert compared > 250
    assert worst < 1e-6, worst
