"""hlt_planner as a real process, off the happy path: bad parameters through SetParameters and a
live d_safe, no map_cloud, a planner killed and restarted mid-flight (active_goal), and lockstep
runs whose result does not depend on the order in which the inputs arrive."""
import signal

import numpy as np
import pytest

pytestmark = pytest.mark.ros

START = (0.0, 0.0, 2.0)


def latched():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def listen(ros_node):
    from msgs_pkg.msg import PlannerStatus
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    paths, status = [], []
    ros_node.create_subscription(Path, 'planned_path', paths.append, latched())
    ros_node.create_subscription(PlannerStatus, 'planner_status', status.append, QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))       # also what came before we joined
    return paths, status


def planner_fed_by_us(ros_node, procs):
    """A planner whose odom, goal_pose and map_cloud come from the test node (matched):
    (process, paths, statuses, odom, goal and map publishers)."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import PointCloud2
    planner = procs('planner_pkg', 'hlt_planner')
    paths, status = listen(ros_node)
    odom_pub = ros_node.create_publisher(Odometry, 'odom', 10)
    goal_pub = ros_node.create_publisher(PoseStamped, 'goal_pose', 10)
    map_pub = ros_node.create_publisher(PointCloud2, 'map_cloud', latched())
    wait_matched(ros_node, [odom_pub, goal_pub, map_pub])
    return planner, paths, status, odom_pub, goal_pub, map_pub


def map_updated(status):
    """The planner has taken in a map_cloud (its MAP_UPDATED status)."""
    from msgs_pkg.msg import PlannerStatus
    return any(s.result == PlannerStatus.MAP_UPDATED for s in status)


def points_of(path):
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                     for p in path.poses])


def stamp(ns):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(ns=0):
    from std_msgs.msg import Header
    return Header(stamp=stamp(ns), frame_id='map')


def odom(position, ns=0):
    from core_pkg.ros_io.odometry import odometry_msg
    from core_pkg.model import frames
    x = frames.ros_to_model_state(position, [0.0, 0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
    return odometry_msg(x, stamp(ns))


def pose(xyz, ns=0):
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped(header=header(ns))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in xyz)
    msg.pose.orientation.w = 1.0
    return msg


def paper_cloud():
    from core_pkg.ros_io.point_cloud import xyz_to_cloud
    from sim_pkg.sim.worlds import load_world
    return xyz_to_cloud(load_world('paper_obstacles').surface_points(0.25), header())


def wait_matched(ros_node, pubs, timeout=10.0):
    from ros_processes import spin_until
    assert spin_until(ros_node, lambda: all(p.get_subscription_count() > 0 for p in pubs),
                      timeout), 'the planner did not subscribe'
    spin_until(ros_node, lambda: False, timeout=0.3)


def set_parameters(ros_node, values):
    """SetParameters on /hlt_planner through an rclpy client: [(successful, reason)]."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = ros_node.create_client(SetParameters, '/hlt_planner/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]))
    import rclpy
    rclpy.spin_until_future_complete(ros_node, future, timeout_sec=10.0)
    return [(r.successful, r.reason) for r in future.result().results]


def test_set_parameters_refuses_bad_values_and_applies_d_safe_live(ros_node, procs):
    from geometry_msgs.msg import PoseStamped
    from ros_processes import spin_until
    from sim_pkg.sim.worlds import load_world
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                                    'clock_mode': 'real_time'})
    planner = procs('planner_pkg', 'hlt_planner')
    paths, status = listen(ros_node)
    assert spin_until(ros_node, lambda: map_updated(status), 30.0), \
        sim.output() + planner.output()
    for values, reason in [({'d_safe': -1.0}, 'd_safe'),             # out of range
                           ({'d_safe': float('nan')}, 'd_safe'),
                           ({'algorithm': 'bogus'}, 'algorithm must be one of'),
                           ({'time_limit': 0.0}, 'time_limit must be > 0'),
                           ({'resolution': 0.0}, 'resolution'),       # read-only
                           ({'bounds_min': [0.0, 0.0, 9.0]}, 'bounds_min')]:
        [(ok, why)] = set_parameters(ros_node, values)
        assert not ok and reason in why, (values, why)
    goal_pub = ros_node.create_publisher(PoseStamped, 'goal_pose', 10)
    wait_matched(ros_node, [goal_pub])
    goal_pub.publish(pose([20.0, 15.0, 6.0]))
    assert spin_until(ros_node, lambda: len(paths) == 1, 10.0), planner.output()
    [(ok, why)] = set_parameters(ros_node, {'d_safe': 1.6})
    assert ok, why
    assert spin_until(ros_node, lambda: len(paths) == 2, 10.0), planner.output()
    world = load_world('paper_obstacles')
    clearance = []
    for path in paths:
        pts = points_of(path)
        dense = np.vstack([a + np.linspace(0, 1, 200)[:, None] * (b - a)
                           for a, b in zip(pts[:-1], pts[1:])])
        clearance.append(world.signed_distance(dense).min())
    assert clearance[1] > 1.6 - 0.25 * np.sqrt(3) > clearance[0], clearance
    assert planner.proc.poll() is None


def test_no_map_cloud_is_waiting_for_map_not_a_straight_line(ros_node, procs):
    from msgs_pkg.msg import PlannerStatus
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    planner, paths, status, odom_pub, goal_pub, map_pub = planner_fed_by_us(ros_node, procs)
    malformed = PointCloud2(header=header(), width=10, height=1, point_step=12, row_step=120)
    map_pub.publish(malformed)                 # no fields, no data: not a map
    assert spin_until(ros_node, lambda: any(s.result == PlannerStatus.INVALID_INPUT
                                            for s in status), 10.0), planner.output()
    assert 'malformed map_cloud' in planner.output()
    odom_pub.publish(odom(START))
    spin_until(ros_node, lambda: False, 0.3)
    n = len(status)
    goal_pub.publish(pose([20.0, 15.0, 6.0]))
    assert spin_until(ros_node, lambda: len(status) > n, 10.0), planner.output()
    assert status[-1].result == PlannerStatus.WAITING_FOR_MAP and not paths
    spin_until(ros_node, lambda: False, 0.5)
    assert not paths
    map_pub.publish(paper_cloud())
    assert spin_until(ros_node, lambda: paths and status[-1].result == PlannerStatus.SUCCESS,
                      10.0), planner.output()
    pts = points_of(paths[-1])
    assert len(pts) > 2                       # around the obstacles, not the straight line


def test_restarted_planner_adopts_the_active_goal(ros_node, procs):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    paths, status = listen(ros_node)
    odom_pub = ros_node.create_publisher(Odometry, 'odom', 10)
    map_pub = ros_node.create_publisher(PointCloud2, 'map_cloud', latched())
    active_pub = ros_node.create_publisher(PoseStamped, 'active_goal', latched())
    map_pub.publish(paper_cloud())
    goal = [20.0, 15.0, 6.0]
    active_pub.publish(pose(goal))               # the controller flies to this goal
    position = (3.1, 0.6, 2.6)                   # mid-flight
    for attempt in range(2):
        planner = procs('planner_pkg', 'hlt_planner')
        wait_matched(ros_node, [odom_pub, map_pub, active_pub])
        n = len(paths)

        def got_path():
            odom_pub.publish(odom(position))
            return len(paths) > n
        assert spin_until(ros_node, got_path, 15.0), planner.output()
        pts = points_of(paths[-1])
        assert np.linalg.norm(pts[0] - position) < 0.05 and np.linalg.norm(pts[-1] - goal) < 0.2
        assert 'active_goal' in planner.output()
        planner.stop(signal.SIGKILL)               # killed right after publishing


def test_far_outlier_in_map_cloud_keeps_the_planner_small(ros_node, procs):
    from ros_processes import spin_until
    from core_pkg.ros_io.point_cloud import xyz_to_cloud
    from sim_pkg.sim.worlds import load_world
    planner, paths, status, odom_pub, goal_pub, map_pub = planner_fed_by_us(ros_node, procs)
    points = np.vstack([load_world('paper_obstacles').surface_points(0.25), [[1e6, 0.0, 3.0]]])
    map_pub.publish(xyz_to_cloud(points, header()))
    odom_pub.publish(odom(START))
    assert spin_until(ros_node, lambda: map_updated(status), 10.0), planner.output()
    goal_pub.publish(pose([20.0, 15.0, 6.0]))
    assert spin_until(ros_node, lambda: paths, 20.0), planner.output()
    status_file = f'/proc/{planner.proc.pid}/status'
    peak_kb = int([line for line in open(status_file) if line.startswith('VmHWM')][0].split()[1])
    print(f'hlt_planner peak RSS with a 1e6 m outlier: {peak_kb / 1024:.0f} MB')
    assert peak_kb < 1_000_000, f'peak RSS {peak_kb / 1024:.0f} MB'
    assert 'farther than max_extent' in planner.output()


def fake_steps(k_steps, cloud_every=4):
    """A simulator's lockstep publications: per step (stamp, cloud or None, position)."""
    from sim_pkg.sim.worlds import load_world
    world = load_world('paper_obstacles')
    out = []
    for k in range(k_steps):
        position = np.array(START) + [0.3 * k, 0.2 * k, 0.0]
        cloud = world.points_within(position, 10.0, 0.25) if k % cloud_every == 0 else None
        out.append(((k + 1) * 50_000_000, cloud, position))
    return out


def run_lockstep(ros_node, procs, order):
    """Feed the planner (use_sim_time, lockstep_sync) the same steps in another order: 'normal'
    (cloud, odom, sim_status) or 'late_cloud' (odom, sim_status, then the cloud) or 'status_first'
    (sim_status, odom, cloud). Returns [(stamp, points)] of the planned paths and the acks."""
    from msgs_pkg.msg import SimStatus
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    from geometry_msgs.msg import PoseStamped
    from core_pkg.ros_io.point_cloud import xyz_to_cloud
    planner = procs('planner_pkg', 'hlt_planner', params={'use_sim_time': True})
    paths, status = listen(ros_node)
    reliable = 100
    clock_pub = ros_node.create_publisher(Clock, '/clock', reliable)
    odom_pub = ros_node.create_publisher(Odometry, 'odom', reliable)
    cloud_pub = ros_node.create_publisher(PointCloud2, 'obstacles', reliable)
    status_pub = ros_node.create_publisher(SimStatus, 'sim_status', reliable)
    map_pub = ros_node.create_publisher(PointCloud2, 'map_cloud', latched())
    goal_pub = ros_node.create_publisher(PoseStamped, 'goal_pose', reliable)
    wait_matched(ros_node, [odom_pub, cloud_pub, status_pub, map_pub, goal_pub])
    map_pub.publish(xyz_to_cloud(np.zeros((0, 3)), header()))   # empty: the sensor finds all
    assert spin_until(ros_node, lambda: map_updated(status), 10.0), planner.output()
    steps = fake_steps(24)
    goal_pub.publish(pose([20.0, 15.0, 6.0], ns=steps[2][0]))    # applied at step 3
    newest_cloud = 0
    for ns, cloud, position in steps:
        clock_pub.publish(Clock(clock=stamp(ns)))
        if cloud is not None:
            newest_cloud = ns
        msgs = {'odom': (odom_pub, odom(position, ns)),
                'status': (status_pub, SimStatus(header=header(ns), obstacles_stamp=stamp(
                    newest_cloud), obstacles_count=int(newest_cloud > 0)))}
        if cloud is not None:
            msgs['cloud'] = (cloud_pub, xyz_to_cloud(cloud, header(ns)))
        sequence = {'normal': ['cloud', 'odom', 'status'],
                    'late_cloud': ['odom', 'status', 'cloud'],
                    'status_first': ['status', 'cloud', 'odom']}[order]
        for name in sequence:
            if name in msgs:
                pub, msg = msgs[name]
                pub.publish(msg)
                if order != 'normal':
                    spin_until(ros_node, lambda: False, 0.05)

        def acked(ns=ns):
            return any(s.step_ack and s.header.stamp == stamp(ns) for s in status)
        assert spin_until(ros_node, acked, 10.0), planner.output()
    planner.stop()
    acks = [s for s in status if s.step_ack]
    assert [a.header.stamp.nanosec + a.header.stamp.sec * 10 ** 9 for a in acks] == \
        [ns for ns, _c, _p in steps]
    return [(p.header.stamp.sec * 10 ** 9 + p.header.stamp.nanosec, points_of(p).round(9))
            for p in paths], [(a.path_count, a.result) for a in acks], status


def test_lockstep_result_does_not_depend_on_message_order(ros_node, procs):
    runs = {}
    for order in ('normal', 'late_cloud', 'status_first'):
        runs[order] = run_lockstep(ros_node, procs, order)
    paths, acks, status = runs['normal']
    assert len(paths) >= 2                     # the first plan and a replan on sensed obstacles
    assert paths[0][0] == 3 * 50_000_000       # the goal is taken up at its stamp's step
    # path i (stamped step k) is announced by the step_ack of step k: path_count = i there,
    # and i - 1 in the ack of the step before
    ack_count = {s.header.stamp.sec * 10 ** 9 + s.header.stamp.nanosec: s.path_count
                 for s in status if s.step_ack}
    for i, (path_stamp, _pts) in enumerate(paths, start=1):
        assert ack_count[path_stamp] == i
        assert ack_count[path_stamp - 50_000_000] == i - 1
    for order in ('late_cloud', 'status_first'):
        other_paths, other_acks, _status = runs[order]
        assert len(other_paths) == len(paths), order
        for (s1, p1), (s2, p2) in zip(paths, other_paths):
            assert s1 == s2 and np.array_equal(p1, p2), order
        assert other_acks == acks, order


@pytest.mark.parametrize('named', [True, False, 'malformed'])
def test_lockstep_step_0_waits_for_the_map_its_sim_status_names(ros_node, procs, named):
    """A loaded machine can deliver the latched map_cloud after step 0's odometry and
    sim_status. When sim_status names the map (map_count 1, map_stamp 0) step 0 is processed
    with it: one acknowledgement, after the map, with the path around the obstacles. When it
    names none, the planner has nothing to wait for: step 0 is acknowledged at once as
    WAITING_FOR_MAP (what made the loaded run of the demo differ from the idle one). A named
    map that cannot be read counts as handled: step 0 goes on, WAITING_FOR_MAP, not a stall."""
    from msgs_pkg.msg import PlannerStatus, SimStatus
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    # the goal as the parameter (as the demo gives it): taken at step 0, whenever the node
    # becomes active
    planner = procs('planner_pkg', 'hlt_planner', params={
        'use_sim_time': True, 'use_goal_param': True, 'goal': [20.0, 15.0, 6.0]})
    paths, status = listen(ros_node)
    clock_pub = ros_node.create_publisher(Clock, '/clock', 10)
    odom_pub = ros_node.create_publisher(Odometry, 'odom', 10)
    status_pub = ros_node.create_publisher(SimStatus, 'sim_status', 10)
    map_pub = ros_node.create_publisher(PointCloud2, 'map_cloud', latched())
    wait_matched(ros_node, [odom_pub, status_pub, map_pub])
    assert spin_until(ros_node, lambda: 'active: accepting goals' in planner.output(), 20.0)
    clock_pub.publish(Clock(clock=stamp(0)))
    odom_pub.publish(odom(START))
    status_pub.publish(SimStatus(header=header(), map_count=int(bool(named))))

    def acks():
        return [s for s in status if s.step_ack]
    spin_until(ros_node, lambda: bool(acks()), 1.5)
    if not named:
        assert [a.result for a in acks()] == [PlannerStatus.WAITING_FOR_MAP], planner.output()
        return
    assert acks() == [] and paths == [], 'step 0 was processed without the map it names'
    assert 'steps wait for the map_cloud stamped 0 ns' in planner.output()
    if named == 'malformed':
        map_pub.publish(PointCloud2(header=header(), width=10, height=1, point_step=12,
                                    row_step=120))              # no fields, no data
        assert spin_until(ros_node, lambda: bool(acks()), 20.0), planner.output()
        assert [a.result for a in acks()] == [PlannerStatus.WAITING_FOR_MAP]
        assert any(s.result == PlannerStatus.INVALID_INPUT for s in status) and not paths
        return
    map_pub.publish(paper_cloud())
    assert spin_until(ros_node, lambda: bool(acks()), 20.0), planner.output()
    spin_until(ros_node, lambda: False, 0.3)
    assert [(a.result, a.path_count) for a in acks()] == [(PlannerStatus.SUCCESS, 1)]
    assert len(paths) == 1 and len(points_of(paths[0])) > 2   # around the obstacles
    assert not any(s.result == PlannerStatus.WAITING_FOR_MAP for s in status)



@pytest.mark.parametrize('params', [{'d_safe': -1.0}, {'algorithm': 'bogus'},
                                    {'resolution': 0.0},
                                    {'bounds_min': [0.0, 0.0, 5.0], 'bounds_max': [9.0, 9.0, 5.0]}])
def test_bad_parameter_at_start_is_one_fatal_line_and_exit_1(procs, params):
    planner = procs('planner_pkg', 'hlt_planner', params=params)
    assert planner.wait(20.0) == 1
    out = planner.output()
    assert out.count('[FATAL]') == 1 and 'Traceback' not in out, out
