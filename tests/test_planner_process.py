"""quadrotor_sim (paper_obstacles) + hlt_planner as real processes: a goal on goal_pose gives a
collision-free Path quickly; bad goals give a status, not a crash."""
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def start_stack(ros_node, procs, planner_params=None):
    from msgs_pkg.msg import PlannerStatus
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until

    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                                    'clock_mode': 'real_time'})
    planner = procs('planner_pkg', 'hlt_planner', params=planner_params or {})
    paths, status = [], []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ros_node.create_subscription(Path, 'planned_path', paths.append, latched)
    ros_node.create_subscription(PlannerStatus, 'planner_status', status.append, QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))       # also what came before we joined
    ok = spin_until(ros_node, lambda: any(s.result == PlannerStatus.MAP_UPDATED
                                          for s in status), timeout=30.0)
    assert ok, sim.output() + planner.output()
    return sim, planner, paths, status


def send_goal(ros_node, xyz, frame='map'):
    from geometry_msgs.msg import PoseStamped
    pub = ros_node.create_publisher(PoseStamped, 'goal_pose', 10)
    from ros_processes import spin_until
    spin_until(ros_node, lambda: pub.get_subscription_count() > 0, timeout=10.0)
    spin_until(ros_node, lambda: False, timeout=0.5)   # let the planner's side match us too
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in xyz)
    msg.pose.orientation.w = 1.0
    pub.publish(msg)
    return time.monotonic()


def test_goal_gives_collision_free_path_within_2_s(ros_node, procs):
    from ros_processes import spin_until
    from sim_pkg.sim.worlds import load_world
    sim, planner, paths, status = start_stack(ros_node, procs)
    t0 = send_goal(ros_node, [20.0, 15.0, 6.0])
    assert spin_until(ros_node, lambda: paths, timeout=10.0), planner.output()
    elapsed = time.monotonic() - t0
    assert elapsed < 2.0, f'path after {elapsed:.2f} s'
    path = paths[-1]
    assert path.header.frame_id == 'map'
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses])
    assert np.linalg.norm(pts[0] - [0.0, 0.0, 2.0]) < 0.05            # from the vehicle
    assert np.linalg.norm(pts[-1] - [20.0, 15.0, 6.0]) < 0.2          # to the goal
    # collision-free against the TRUE geometry, densely sampled: clearance close to d_safe
    world = load_world('paper_obstacles')
    dense = np.vstack([a + np.linspace(0, 1, 200)[:, None] * (b - a)
                       for a, b in zip(pts[:-1], pts[1:])])
    assert world.signed_distance(dense).min() > 1.0 - 0.25 * np.sqrt(3)
    straight = np.linalg.norm(pts[-1] - pts[0])
    length = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))
    assert straight < length < 1.3 * straight          # it goes around, but not far around
    assert spin_until(ros_node, lambda: status and status[-1].result in (0, 1), timeout=5.0)
    assert status[-1].path_length == pytest.approx(length, rel=1e-6)
    assert status[-1].algorithm == 'hlt_star' and status[-1].expansions > 0


def test_bad_goals_give_a_status_not_a_crash(ros_node, procs):
    from msgs_pkg.msg import PlannerStatus
    from ros_processes import spin_until
    sim, planner, paths, status = start_stack(ros_node, procs, {'snap_radius': 0.0})
    # within d_safe of the sphere; beyond max_extent; NaN; another frame
    cases = [([5.0, 3.75, 5.5], 'map', PlannerStatus.GOAL_INVALID),
             ([5000.0, 0.0, 3.0], 'map', PlannerStatus.GOAL_INVALID),     # beyond max_extent
             ([float('nan'), 0.0, 3.0], 'map', PlannerStatus.INVALID_INPUT),
             ([10.0, 0.0, 3.0], 'base_link', PlannerStatus.INVALID_INPUT)]
    for goal, frame, expected in cases:
        n = len(status)
        send_goal(ros_node, goal, frame)
        assert spin_until(ros_node, lambda: len(status) > n, timeout=10.0), planner.output()
        assert status[-1].result == expected, (goal, frame, status[-1].message)
    assert not paths
    assert planner.proc.poll() is None                     # still running
