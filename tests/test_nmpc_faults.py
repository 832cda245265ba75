"""nmpc_controller as a real process off the happy path: parameters through the SetParameters
service, waiting for odometry, a long path in real time (commands keep flowing, active_goal),
odometry at 10x the control rate (mpc_pkg/README.md, Failure behaviour)."""
import math
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

R, W, CLIMB, DT = 3.0, 0.4, 0.1, 0.05


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def set_parameters(ros_node, name, value):
    """SetParameters on /nmpc_controller: (successful, reason)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from ros_processes import spin_until

    client = ros_node.create_client(SetParameters, '/nmpc_controller/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert spin_until(ros_node, future.done, timeout=10.0)
    result = future.result().results[0]
    ros_node.destroy_client(client)
    return result.successful, result.reason


def test_set_parameters_refuses_bad_values_and_applies_a_live_v_max(ros_node, procs):
    from msgs_pkg.msg import MpcStatus
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 2.0], 'obstacles_rate': 0.0})
    odom, mpc = {}, {}
    ros_node.create_subscription(Odometry, 'odom',
                                 lambda m: odom.setdefault(round(stamp_s(m) / DT), m), 50)
    ros_node.create_subscription(MpcStatus, 'mpc_status',
                                 lambda m: mpc.setdefault(round(stamp_s(m) / DT), m), 50)
    assert spin_until(ros_node, lambda: 0 in odom, timeout=20.0), sim.output()
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'mode': 'spiral', 'use_sim_time': True, 'compiled': False, 'spiral_radius': R,
        'spiral_angular_speed': W, 'spiral_climb_rate': CLIMB, 'spiral_duration': 120.0})
    assert spin_until(ros_node, lambda: len(odom) > 300, timeout=90.0), nmpc.output()
    for name, value in (('d_safe', -1.0), ('v_max', 1e6), ('horizon', 0), ('dt', -0.05)):
        ok, why = set_parameters(ros_node, name, value)
        print(f'{name} := {value}: successful {ok}, reason {why!r}')
        assert not ok and name in why, (name, why)     # rclpy's range or read-only check
    ok, why = set_parameters(ros_node, 'v_cruise', 6.0)  # the schema's consistency rule
    assert not ok and 'v_cruise (6.0) must be <= v_max (5.0)' in why, why
    assert set_parameters(ros_node, 'v_cruise', 0.5) == (True, '')
    changed = max(odom)
    assert set_parameters(ros_node, 'v_max', 0.5) == (True, '')
    assert spin_until(ros_node, lambda: max(odom) > changed + 400, timeout=120.0), nmpc.output()

    def speed(k):
        lin = odom[k].twist.twist.linear
        return math.hypot(lin.x, lin.y)
    before = np.median([speed(k) for k in range(200, changed - 10) if k in odom])
    after = np.median([speed(k) for k in range(changed + 100, changed + 400) if k in odom])
    print(f'horizontal speed median: {before:.3f} m/s before, {after:.3f} m/s after '
          'v_max 5.0 -> 0.5 (soft, per body axis)')
    assert before > 1.1                                  # the helix: R W = 1.2 m/s
    assert after < 0.75                                  # <= sqrt(2) v_max, slowed down
    assert any(mpc[k].status == MpcStatus.SLACK_ACTIVE for k in mpc if k > changed)
    assert 'v_max = 0.5' in nmpc.output()


def test_before_the_first_odometry_it_says_waiting(ros_node, procs):
    from msgs_pkg.msg import MpcStatus
    from ros_processes import spin_until

    status = []
    ros_node.create_subscription(MpcStatus, 'mpc_status', status.append, 10)
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'compiled': False})
    assert spin_until(ros_node, lambda: len(status) >= 3, timeout=30.0), nmpc.output()
    assert all(s.status == MpcStatus.STALE_INPUT and s.message == 'waiting for odometry'
               for s in status)
    assert 'waiting for odometry' in nmpc.output()
    assert 'no odometry for' not in nmpc.output()


def test_a_long_path_never_stops_the_commands_and_sets_the_active_goal(ros_node, procs):
    """A 10,000-pose planned_path in real time: commands keep coming every period while it is
    smoothed (the old path or hover is flown meanwhile), and active_goal names its end."""
    from geometry_msgs.msg import PoseStamped
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    arrivals, goals = [], []
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts',
                                 lambda m: arrivals.append(time.monotonic()), 50)
    ros_node.create_subscription(PoseStamped, 'active_goal', goals.append, latched)
    path_pub = ros_node.create_publisher(Path, 'planned_path', latched)
    procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'real_time', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 1.0], 'obstacles_rate': 0.0})
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'compiled': False})
    assert spin_until(ros_node, lambda: len(arrivals) > 40, timeout=60.0), nmpc.output()
    t = np.linspace(0.0, 1.0, 10_000)
    pts = np.column_stack([40.0 * t, 5.0 * np.sin(20.0 * t), 1.0 + 0.5 * t])
    msg = Path()
    msg.header.frame_id = 'map'
    for p in pts:
        pose = PoseStamped()
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    start = len(arrivals)
    path_pub.publish(msg)
    assert spin_until(ros_node, lambda: goals, timeout=60.0), nmpc.output()
    spin_until(ros_node, lambda: False, timeout=1.0)
    gaps = np.diff(arrivals[start:])
    print(f'{len(gaps)} command gaps while the path was smoothed and after: max '
          f'{1e3 * gaps.max():.0f} ms, median {1e3 * np.median(gaps):.0f} ms')
    assert 'smoothing' in nmpc.output()
    goal = goals[-1].pose.position
    assert (goal.x, goal.y, goal.z) == pytest.approx(tuple(pts[-1]))
    # correctness check with a generous bound for a shared machine (the requirement, no gap
    # over 100 ms, is measured and reported: benchmarks/README.md)
    assert gaps.max() < 0.5


def test_odometry_at_ten_times_the_control_rate_tracks_as_at_the_control_rate(ros_node, procs):
    """Real time, simulator stepping (and publishing odometry) at 200 Hz: the NMPC still
    controls at 1 / dt = 20 Hz, so the reference runs at the real pace."""
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until

    from msgs_pkg.msg import MpcStatus

    odom, mpc = [], []
    ros_node.create_subscription(Odometry, 'odom', odom.append, 100)
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, 100)
    procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'real_time', 'dt': 0.005, 'substeps': 1,
        'start_from_world': False, 'initial_position': [0.0, 0.0, 2.0], 'obstacles_rate': 0.0})
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'mode': 'spiral', 'compiled': False, 'spiral_radius': R, 'spiral_angular_speed': W,
        'spiral_climb_rate': CLIMB, 'spiral_duration': 120.0})
    # 10 s of control from the NMPC's first status (it starts on the helix, phase 0); the last
    # 5 s are checked
    assert spin_until(ros_node, lambda: mpc, timeout=90.0), nmpc.output()
    n0 = len(odom)
    assert spin_until(ros_node, lambda: len(odom) > n0 + 200 * 10, timeout=90.0), nmpc.output()
    pos = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                    for m in odom[-200 * 5:]])
    # on the helix about (-R, 0): radius R and climbing at CLIMB, whatever its phase
    radius = np.linalg.norm(pos[:, :2] - [-R, 0.0], axis=1)
    speed = np.linalg.norm(np.diff(pos[::20, :2], axis=0), axis=1) / (20 * 0.005)
    print(f'radius {radius.min():.2f} .. {radius.max():.2f} m, horizontal speed median '
          f'{np.median(speed):.2f} m/s (helix: {R * W:.2f} m/s)')
    err = [math.sqrt(m.tracking_error.x ** 2 + m.tracking_error.y ** 2 + m.tracking_error.z ** 2)
           for m in mpc[-100:]]
    print(f'tracking error over the last {len(err)} steps: max {max(err):.3f} m')
    assert np.abs(radius - R).max() < 0.5
    assert abs(np.median(speed) - R * W) < 0.3
    assert max(err) < 0.5
    assert not np.isnan(pos).any()


def test_lockstep_waits_for_the_planners_ack_and_path_and_times_out_on_a_dead_planner(
        ros_node, procs):
    """Lockstep sync with the test as the planner: it acknowledges every step; at step
    20 the ack counts a path that is published 0.3 s (wall) later. The NMPC flies step k by the
    ack of step k-1 (docs/lockstep.md), so step 21 waits for that path and is solved with it
    (deterministic, whatever the delay), step 20 still hovers. It stops acknowledging after
    step 40: the NMPC waits sync_timeout once, counts it and goes on without the planner."""
    from geometry_msgs.msg import PoseStamped
    from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    path_pub = ros_node.create_publisher(Path, 'planned_path', latched)
    ack_pub = ros_node.create_publisher(PlannerStatus, 'planner_status', 50)
    mpc, steps, timers = {}, [], []

    def publish_path():
        msg = Path()
        msg.header.frame_id = 'map'
        for p in ([0.0, 0.0, 1.0], [3.0, 0.0, 1.0]):
            pose = PoseStamped()
            pose.header.frame_id = 'map'
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p
            msg.poses.append(pose)
        path_pub.publish(msg)
        timers[0].cancel()

    def on_status(msg):
        k = round(stamp_s(msg) / DT)
        steps.append(k)
        if k == 20 and not timers:
            timers.append(ros_node.create_timer(0.3, publish_path))
        if k <= 40:
            ack_pub.publish(PlannerStatus(header=msg.header, step_ack=True,
                                          path_count=1 if k >= 20 else 0))

    ros_node.create_subscription(SimStatus, 'sim_status', on_status, 50)
    ros_node.create_subscription(MpcStatus, 'mpc_status',
                                 lambda m: mpc.setdefault(round(stamp_s(m) / DT), m), 50)
    procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 1.0], 'obstacles_rate': 0.0,
        'lockstep_timeout': 5.0})
    assert spin_until(ros_node, lambda: steps, timeout=20.0)
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'use_sim_time': True, 'compiled': False, 'sync_timeout': 1.0})
    assert spin_until(ros_node, lambda: max(mpc, default=0) >= 80, timeout=90.0), nmpc.output()
    assert all(mpc[k].status == MpcStatus.NO_REFERENCE for k in range(1, 21) if k in mpc)
    assert mpc[21].status == MpcStatus.OK, mpc[21]           # the path acked at 20, from 21
    assert all(mpc[k].sync_timeouts == 0 for k in range(1, 41) if k in mpc)
    assert mpc[80].sync_timeouts == 1                        # the dead planner, once
    assert 'planner step_ack' in nmpc.output()


def test_compiled_mode_without_gcc_starts_uncompiled_with_one_warning(ros_node, procs, tmp_path,
                                                                     monkeypatch):
    from ros_processes import publishes, spin_until

    empty = tmp_path / 'no_compiler'
    empty.mkdir()
    monkeypatch.setenv('PATH', str(empty))               # no gcc (the node needs no other tool)
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'compiled': True, 'cache_dir': str(tmp_path / 'cache')})
    assert spin_until(ros_node, lambda: publishes(ros_node, '/rotor_thrusts', 'nmpc_controller'),
                      timeout=60.0), nmpc.output()
    out = nmpc.output()
    assert out.count('compiled NMPC unavailable') == 1, out
    assert '(uncompiled)' in out and 'Traceback' not in out and nmpc.proc.poll() is None


@pytest.mark.parametrize('name, value', [('horizon', 0), ('dt', -0.05), ('d_safe', -1.0),
                                         ('v_max', 1e6), ('v_cruise', 9.0)])
def test_a_bad_parameter_at_start_is_one_fatal_line_and_exit_1(procs, name, value):
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'compiled': False, name: value})
    assert nmpc.proc.wait(timeout=30) == 1, nmpc.output()
    out = nmpc.output()
    assert out.count('[FATAL]') == 1 and name in out and 'Traceback' not in out, out


def test_odometry_of_an_answered_stamp_gets_the_same_command_again(ros_node, procs):
    """The simulator re-announces a step (same stamp): the answer must not change."""
    from msgs_pkg.msg import RotorThrust
    from ros_processes import publishes, spin_until
    from core_pkg.ros_io.odometry import odometry_msg
    from builtin_interfaces.msg import Time

    got = []
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts', got.append, 10)
    odom_pub = ros_node.create_publisher(type(odometry_msg(np.zeros(12), Time())), 'odom', 10)
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'compiled': False, 'use_sim_time': True, 'lockstep_sync': False})
    assert spin_until(ros_node, lambda: odom_pub.get_subscription_count() > 0 and
                      publishes(ros_node, '/rotor_thrusts', 'nmpc_controller'), 30.0), \
        nmpc.output()
    x = np.zeros(12)
    x[2], x[5] = -1.0, 0.3            # 1 m up, sinking at 0.3 m/s: the answer is not hover
    for k, repeat in ((1, 1), (1, 2), (2, 3)):
        msg = odometry_msg(x, Time(sec=0, nanosec=50_000_000 * k))
        odom_pub.publish(msg)
        assert spin_until(ros_node, lambda: len(got) >= repeat, 10.0), nmpc.output()
        x[2] -= 0.015 * k
    assert [m.header.stamp.nanosec for m in got] == [50_000_000, 50_000_000, 100_000_000]
    assert list(got[0].thrust) == list(got[1].thrust)
    assert list(got[2].thrust) != list(got[0].thrust)


@pytest.mark.parametrize('named', [True, False])
def test_lockstep_waits_for_the_map_its_sim_status_names(ros_node, procs, named):
    """The known map enters the NMPC's obstacle memory: in lockstep a step whose sim_status
    names a map_cloud (map_count 1) is solved only once that map is in, whenever it arrives
    (a late map on a loaded machine must not change the answer); one that names none is
    solved at once."""
    from builtin_interfaces.msg import Time
    from msgs_pkg.msg import RotorThrust, SimStatus
    from ros_processes import publishes, spin_until
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    from core_pkg.ros_io.odometry import odometry_msg
    from core_pkg.ros_io.point_cloud import xyz_to_cloud
    from std_msgs.msg import Header

    got = []
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts', got.append, 10)
    odom_pub = ros_node.create_publisher(type(odometry_msg(np.zeros(12), Time())), 'odom', 10)
    status_pub = ros_node.create_publisher(SimStatus, 'sim_status', 10)
    map_pub = ros_node.create_publisher(PointCloud2, 'map_cloud', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'compiled': False, 'use_sim_time': True, 'mode': 'spiral', 'sync_timeout': 60.0})
    assert spin_until(ros_node, lambda: all(p.get_subscription_count() > 0 for p in (
        odom_pub, status_pub, map_pub)) and publishes(ros_node, '/rotor_thrusts',
                                                      'nmpc_controller'), 30.0), nmpc.output()
    spin_until(ros_node, lambda: False, 0.3)
    x = np.zeros(12)
    x[2] = -1.0                                        # 1 m up (NED), at rest
    odom_pub.publish(odometry_msg(x, Time()))
    status_pub.publish(SimStatus(header=Header(frame_id='map'), map_count=int(named)))
    spin_until(ros_node, lambda: bool(got), 2.0)
    if not named:
        assert len(got) == 1 and got[0].header.stamp == Time(), nmpc.output()
        return
    assert got == [], 'step 0 was solved without the map its sim_status names'
    map_pub.publish(xyz_to_cloud(np.array([[5.0, 0.0, 1.0]]), Header(frame_id='map')))
    assert spin_until(ros_node, lambda: bool(got), 10.0), nmpc.output()
    assert got[0].header.stamp == Time() and 'sync timeouts' not in nmpc.output()
