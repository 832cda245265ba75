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


def config(package: str, name: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package)) / 'config' / f'{name}.yaml'


def fly(tmp_path, *args, timeout=600):
    bag = tmp_path / 'bag'
    cmd = [sys.executable, str(REPO / 'tools' / 'demo.py'), '--no-figures',     # compiled NMPC
           '--out', str(bag), *args]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                         env=os.environ.copy())
    return run, bag


def recorded(bag, ns=''):
    from sim_pkg.analysis.plot_run import read_run
    return read_run(bag, ns)


def check_flight(run, goal, clearance_min, check_bounds=True):
    """The recorded flight against the goal, the true clearance and the bounds of Table 1 as the
    model and the controller's schema define them."""
    from mpc_pkg.nmpc_params import NmpcParameters
    from core_pkg.model.quadrotor_model import QuadrotorParams
    model, limits = QuadrotorParams(), NmpcParameters()
    odom, sim, mpc = run['odom'], run['sim_status'], run['mpc_status']
    p = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                  for m in odom])
    assert np.linalg.norm(p[-1] - goal) <= 0.5, f'ended {p[-1]}, goal {goal}'
    assert min(s.clearance for s in sim) >= clearance_min
    assert sim[-1].collision_count == 0
    if check_bounds:
        du = max(np.abs(np.array(s.applied_thrust) - model.hover_thrust).max() for s in sim)
        v = max(max(abs(m.twist.twist.linear.x), abs(m.twist.twist.linear.y),
                    abs(m.twist.twist.linear.z)) for m in odom)
        w = max(max(abs(m.twist.twist.angular.x), abs(m.twist.twist.angular.y),
                    abs(m.twist.twist.angular.z)) for m in odom)
        assert du <= model.du_max + 1e-9, du
        assert v <= limits.v_max and w <= limits.omega_max, (v, w)
        for m in mpc:        # tracking bound, or the slack that relaxed it is reported
            e = max(abs(m.tracking_error.x), abs(m.tracking_error.y), abs(m.tracking_error.z))
            assert e <= limits.tracking_error_max or m.status == m.SLACK_ACTIVE, (e, m.status)


@pytest.fixture(scope='module')
def paper_flight(paper_demo):
    run, bag = paper_demo
    return run, recorded(bag), bag


def test_section_4_2_paper_obstacles(paper_flight):
    run, data, _ = paper_flight
    assert 'goal reached          yes' in run.stdout
    check_flight(data, np.array([20.0, 15.0, 6.0]), clearance_min=1.0 - 0.05)


NAMESPACE = '/drone1'


@pytest.fixture(scope='module')
def fly_to_in_a_namespace(tmp_path_factory):
    """./demo.sh --fly-to --namespace /drone1: one flight for the two tests below."""
    run, bag = fly(tmp_path_factory.mktemp('fly_to'), '--world', 'paper_obstacles', '--fly-to',
                   '--namespace', NAMESPACE)
    assert run.returncode == 0, run.stdout + run.stderr
    return run, recorded(bag, NAMESPACE)


def test_the_demo_flies_a_fly_to_action_goal(fly_to_in_a_namespace):
    """./demo.sh --fly-to: the goal goes through the planner's fly_to action (an rclpy
    ActionClient in the demo) instead of its goal parameter; the action reports feedback and
    REACHED with the vehicle at the goal, and the flight holds the paper's bounds."""
    run, data = fly_to_in_a_namespace
    assert 'FlyTo goal [20.0, 15.0, 6.0] accepted' in run.stdout
    assert 'FlyTo feedback: status' in run.stdout
    result = next(line for line in run.stdout.splitlines() if 'FlyTo result' in line)
    assert 'REACHED' in result, run.stdout
    error = float(result.split('position error ')[1].split(' m')[0])
    p = data['odom'][-1].pose.pose.position
    assert error <= 0.5 and abs(error - np.linalg.norm(
        np.array([p.x, p.y, p.z]) - [20.0, 15.0, 6.0])) < 0.5
    check_flight(data, np.array([20.0, 15.0, 6.0]), clearance_min=1.0 - 0.05)


@pytest.mark.parametrize('world', ['forest', 'city'])
def test_forest_and_city_reach_the_goal_without_collision(tmp_path, world):
    from sim_pkg.sim.worlds import load_world
    run, bag = fly(tmp_path, '--world', world, '--duration', '120')
    assert run.returncode == 0, run.stdout + run.stderr
    check_flight(recorded(bag), np.asarray(load_world(world).goal), clearance_min=0.25,
                 check_bounds=False)


def test_the_stack_works_the_same_under_a_namespace(fly_to_in_a_namespace):
    """Every node, topic and service of the stack under /drone1 (the fly_to action too): the
    bag holds the flight under /drone1, to the goal within the bounds."""
    run, data = fly_to_in_a_namespace
    check_flight(data, np.array([20.0, 15.0, 6.0]), clearance_min=1.0 - 0.05)
    # (the planner replans asynchronously when sensed obstacles block its path, so two runs
    # are not compared step for step; the replay test below checks determinism of the NMPC)


def stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def recorded_steps(bag, topics):
    """{topic: [(header stamp ns, raw CDR bytes, message)]} of a bag, in recorded order."""
    from rclpy.serialization import deserialize_message
    from sim_pkg.bag.reader import BagReader
    from sim_pkg.bag.ros import import_message_type
    out = {t: [] for t in topics}
    with BagReader(bag) as reader:
        types = {t.name: import_message_type(t.type) for t in reader.topics() if t.name in out}
        for m in reader.messages(sorted(types)):
            msg = deserialize_message(m.data, types[m.topic])
            out[m.topic].append((stamp(msg) if hasattr(msg, 'header') else 0, m.data, msg))
    return out


def test_replay_into_a_fresh_controller_reproduces_the_thrusts(paper_flight, ros_node, procs):
    """Play the recorded inputs of the NMPC (/clock, map_cloud, obstacles, odom, imu, sim_status,
    the planner's planned_path and planner_status) step by step into a new nmpc_controller on
    simulated time: in lockstep its commands depend only on those inputs, so it must command the
    recorded rotor_thrusts of every step exactly (1e-9 N), however the machine schedules it."""
    from builtin_interfaces.msg import Time
    from msgs_pkg.msg import RotorThrust
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from rosgraph_msgs.msg import Clock

    _, _, bag = paper_flight
    per_step = ('/obstacles', '/planned_path', '/planner_status', '/odom', '/imu',
                '/sim_status')
    data = recorded_steps(bag, per_step + ('/map_cloud', '/rotor_thrusts'))
    expected = {}
    for k, _raw, msg in data['/rotor_thrusts']:
        expected.setdefault(k, np.array(msg.thrust))
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    deep = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    types = {t: type(data[t][0][2]) for t in per_step if data[t]}
    # the simulator's clouds are latched (depth 2), and so is the NMPC's lockstep subscription
    clouds = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
    qos = {'/planned_path': latched, '/obstacles': clouds}
    pubs = {t: ros_node.create_publisher(types[t], t, qos.get(t, deep)) for t in types}
    map_pub = ros_node.create_publisher(type(data['/map_cloud'][0][2]), '/map_cloud', latched)
    clock_pub = ros_node.create_publisher(Clock, '/clock', deep)
    got = {}
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts',
                                 lambda m: got.setdefault(stamp(m), np.array(m.thrust)), 100)
    map_pub.publish(data['/map_cloud'][-1][1])
    nmpc = procs('mpc_pkg', 'nmpc_controller',        # as the demo runs it: compiled
                 params_file=[config('core_pkg', 'quadrotor_model'),
                              config('mpc_pkg', 'nmpc_controller')],
                 params={'use_sim_time': True})
    assert spin_until(ros_node, lambda: all(p.get_subscription_count() > 0
                                            for p in pubs.values()), 60.0), nmpc.output()
    by_step = {}
    for topic in per_step:
        for k, raw, _msg in data[topic]:
            by_step.setdefault(k, []).append((per_step.index(topic), topic, raw))
    worst, compared = 0.0, 0
    for k in sorted(by_step):
        clock_pub.publish(Clock(clock=Time(sec=k // 1_000_000_000, nanosec=k % 1_000_000_000)))
        step = []      # by topic, a topic's messages in recorded order (a re-acknowledged step!)
        for _order, topic, raw in sorted(by_step[k], key=lambda m: m[0]):
            if (topic, raw) not in step:    # re-announced while paused: once is enough
                step.append((topic, raw))
        # the step's inputs again until answered: a first message can be lost while the
        # controller's side still matches our publishers (it dedupes by stamp)
        for _attempt in range(20):
            for topic, raw in step:
                pubs[topic].publish(raw)
            if k not in expected or spin_until(ros_node, lambda: k in got, 1.0):
                break
        if k not in expected:
            continue
        assert k in got, f'no command for {k}: ' + nmpc.output()[-3000:]
        worst = max(worst, float(np.abs(got[k] - expected[k]).max()))
        compared += 1
    assert compared > 250
    assert worst <= 1e-9, worst


def test_a_run_on_a_loaded_machine_is_the_same_flight(paper_flight, tmp_path):
    """Lockstep is a deterministic function of its inputs: the same demo on a machine with a
    CPU-bound process beside it records the same planned paths and the same rotor thrusts at
    every step from step 0 (1e-9 N)."""
    _, _, bag = paper_flight
    hog = subprocess.Popen([sys.executable, '-c', 'while 1: pass'])
    try:
        run, loaded_bag = fly(tmp_path, '--world', 'paper_obstacles')
    finally:
        hog.kill()
        hog.wait()
    assert run.returncode == 0, run.stdout + run.stderr
    topics = ('/rotor_thrusts', '/planned_path')
    idle, loaded = recorded_steps(bag, topics), recorded_steps(loaded_bag, topics)

    def thrusts(data):
        out = {}
        for k, _raw, msg in data['/rotor_thrusts']:
            out.setdefault(k, np.array(msg.thrust))
        return out

    def paths(data):
        return [(k, np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z]
                              for q in msg.poses])) for k, _raw, msg in data['/planned_path']]

    a, b = thrusts(idle), thrusts(loaded)
    assert min(a) == min(b) == 0, 'both bags start at step 0'
    common = sorted(set(a) & set(b))
    assert len(common) > 250 and common == sorted(a)[:len(common)]
    assert max(float(np.abs(a[k] - b[k]).max()) for k in common) <= 1e-9
    pa, pb = paths(idle), paths(loaded)
    assert [k for k, _ in pa] == [k for k, _ in pb]
    assert all(np.array_equal(p, q) for (_, p), (_, q) in zip(pa, pb))
