"""The FlyTo action (planner_pkg/hlt_planner `fly_to`) and compute_path_to_pose, driven with an
rclpy ActionClient against the whole lockstep stack (simulator, planner, NMPC as processes):
bad goals rejected at acceptance, a goal reached, a goal preempted by a newer one, a goal
cancelled mid-flight (the vehicle hovers where it was cancelled), a path computed without
flying."""
import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def pose(xyz, frame='map'):
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in xyz)
    msg.pose.orientation.w = 1.0
    return msg


def best_effort(depth=100):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def xyz(odom_msg):
    p = odom_msg.pose.pose.position
    return np.array([p.x, p.y, p.z])


class Pilot:
    """An ActionClient on fly_to and the topics the test reads."""

    def __init__(self, node):
        from msgs_pkg.action import FlyTo
        from msgs_pkg.msg import PlannerStatus
        from nav_msgs.msg import Odometry, Path
        from rclpy.action import ActionClient
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        self.node = node
        self.client = ActionClient(node, FlyTo, 'fly_to')
        self.odom, self.paths, self.status = [], [], []
        # best effort: the test never holds the simulator's reliable writer back
        node.create_subscription(Odometry, 'odom', self.odom.append, best_effort())
        node.create_subscription(Path, 'planned_path', self.paths.append, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        node.create_subscription(PlannerStatus, 'planner_status', self.status.append, QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def send(self, goal_pose, **options):
        """(goal handle or None if rejected, feedback list)."""
        from msgs_pkg.action import FlyTo
        from ros_processes import spin_until
        assert self.client.wait_for_server(timeout_sec=30.0)
        feedback = []
        future = self.client.send_goal_async(FlyTo.Goal(pose=goal_pose, **options),
                                             feedback_callback=lambda m: feedback.append(
                                                 m.feedback))
        assert spin_until(self.node, future.done, 30.0)
        handle = future.result()
        return (handle if handle.accepted else None), feedback

    def result(self, handle, timeout):
        from ros_processes import spin_until
        future = handle.get_result_async()
        assert spin_until(self.node, future.done, timeout), 'no result'
        return future.result().status, future.result().result

    def here(self):
        return xyz(self.odom[-1])


def test_fly_to_rejects_reaches_preempts_cancels_and_computes_paths(ros_node, procs):
    from action_msgs.msg import GoalStatus
    from msgs_pkg.action import FlyTo
    from msgs_pkg.msg import MpcStatus, PlannerStatus
    from msgs_pkg.srv import ComputePathToPose
    from ros_processes import spin_until
    pilot = Pilot(ros_node)
    # one after the other, each once the previous one is heard (a simulator that started with
    # both beside it stopped publishing twice on the loaded machine, in DDS; not understood)
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                                    'clock_mode': 'lockstep'})
    assert spin_until(ros_node, lambda: pilot.odom, 30.0), sim.output()
    planner = procs('planner_pkg', 'hlt_planner', params={'use_sim_time': True})
    assert spin_until(ros_node, lambda: any(s.result == PlannerStatus.MAP_UPDATED
                                            for s in pilot.status), 30.0), planner.output()
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': True})
    logs = lambda: planner.output() + nmpc.output()  # noqa: E731
    mpc = []
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, best_effort())
    assert spin_until(ros_node, lambda: pilot.odom and mpc and any(
        s.result == PlannerStatus.MAP_UPDATED for s in pilot.status), 60.0), logs()

    # 1. bad goals: rejected at acceptance, the reason on planner_status
    for bad, options, why in ((pose([10.0, 0.0, 3.0], 'base_link'), {}, "frame 'base_link'"),
                              (pose([float('nan'), 0.0, 3.0]), {}, 'non-finite'),
                              (pose([5000.0, 0.0, 3.0]), {}, 'max_extent'),
                              (pose([10.0, 0.0, 3.0]), {'planner_algorithm': 'dijkstra'},
                               "'dijkstra'"),
                              (pose([10.0, 0.0, 3.0]), {'cruise_speed': 50.0}, 'v_cruise')):
        n = len(pilot.status)
        handle, _ = pilot.send(bad, **options)
        assert handle is None, why
        assert spin_until(ros_node, lambda: any(why in s.message for s in pilot.status[n:]),
                          10.0), (why, [s.message for s in pilot.status[n:]])

    # 2. reached, with feedback along the way (a cruise speed and an algorithm of its own)
    goal = np.array([12.0, 3.0, 4.0])
    handle, feedback = pilot.send(pose(goal), cruise_speed=1.5, planner_algorithm='a_star')
    assert handle is not None, logs()
    status, result = pilot.result(handle, 120.0)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.code == FlyTo.Result.REACHED, \
        (result, logs())
    assert result.position_error <= 0.35
    assert np.linalg.norm(pilot.here() - goal) <= 0.35
    flying = [f for f in feedback if f.status == FlyTo.Feedback.FLYING]
    assert flying, feedback
    remaining = [f.distance_remaining for f in flying]
    assert remaining[0] > 8.0 and remaining[-1] < 1.0
    assert all(b <= a + 0.3 for a, b in zip(remaining, remaining[1:]))   # never goes back
    # the time left comes from the controller's reference_trajectory of this path (unknown,
    # -1, until the planner has it: it may arrive after active_goal)
    eta = [f.estimated_time_remaining for f in flying]
    known = [t for t in eta if t != -1.0]
    assert len(known) >= len(eta) - 5 and all(t >= 0.0 for t in known), eta[:10]
    assert known[0] > remaining[0] / 1.5 - 2.0, (known[:5], remaining[:5])
    assert 'v_cruise = 1.5' in nmpc.output()
    assert any(s.algorithm == 'hlt_star' and s.result == PlannerStatus.SUCCESS and
               not s.step_ack for s in pilot.status)   # the parameter stays hlt_star

    # 3. compute_path_to_pose: a path and a code, nothing published, nothing flown
    client = ros_node.create_client(ComputePathToPose, 'compute_path_to_pose')
    assert client.wait_for_service(timeout_sec=10.0)
    paths_before = len(pilot.paths)
    future = client.call_async(ComputePathToPose.Request(goal=pose([20.0, 15.0, 6.0]),
                                                         planner_id='lazy_theta_star'))
    assert spin_until(ros_node, future.done, 30.0)
    answer = future.result()
    assert answer.result == PlannerStatus.SUCCESS, answer.message
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in answer.path.poses])
    assert np.linalg.norm(pts[0] - pilot.here()) < 0.3 and np.allclose(pts[-1], [20, 15, 6])
    assert answer.path_length == pytest.approx(np.linalg.norm(np.diff(pts, axis=0),
                                                              axis=1).sum())
    future = client.call_async(ComputePathToPose.Request(goal=pose([20.0, 15.0, 6.0], 'odom')))
    assert spin_until(ros_node, future.done, 30.0)
    assert future.result().result == PlannerStatus.INVALID_INPUT
    spin_until(ros_node, lambda: False, 1.0)
    assert len(pilot.paths) == paths_before                     # not flown
    assert np.linalg.norm(pilot.here() - goal) <= 0.35

    # 4. preempted by a newer goal once it flies
    first, first_feedback = pilot.send(pose([20.0, 15.0, 6.0]))
    assert first is not None
    start = pilot.here()
    assert spin_until(ros_node, lambda: np.linalg.norm(pilot.here() - start) > 1.5, 60.0)
    second, second_feedback = pilot.send(pose([4.0, 0.0, 2.0]))
    assert second is not None
    status, result = pilot.result(first, 30.0)
    assert status == GoalStatus.STATUS_ABORTED and result.code == FlyTo.Result.PREEMPTED, result

    # 5. the newer goal cancelled mid-flight: the vehicle hovers where it was cancelled
    assert spin_until(ros_node, lambda: any(f.status == FlyTo.Feedback.FLYING and
                                            f.distance_remaining > 3.0
                                            for f in second_feedback), 60.0), logs()
    cancel_future = second.cancel_goal_async()
    asked = stamp_ns(pilot.odom[-1])
    assert spin_until(ros_node, cancel_future.done, 30.0)
    assert len(cancel_future.result().goals_canceling) == 1
    status, result = pilot.result(second, 30.0)
    assert status == GoalStatus.STATUS_CANCELED and result.code == FlyTo.Result.CANCELLED
    assert spin_until(ros_node, lambda: len(pilot.paths[-1].poses) == 1, 10.0)
    hold = pilot.paths[-1].poses[0].pose.position
    hold = np.array([hold.x, hold.y, hold.z])
    # where it was cancelled: the odometry of the step the cancel took effect at, after the
    # request was sent (lockstep: the planner applies it at its next step)
    nearest = min(pilot.odom, key=lambda m: np.linalg.norm(xyz(m) - hold))
    assert np.linalg.norm(xyz(nearest) - hold) < 0.1        # (best effort: a step may be lost)
    assert -100_000_000 <= stamp_ns(nearest) - asked <= 1_000_000_000, (nearest, asked)
    n = len(pilot.odom)
    assert spin_until(ros_node, lambda: len(pilot.odom) > n + 200, 60.0)   # 10 s of sim time
    late = np.array([xyz(m) for m in pilot.odom[-60:]])
    assert np.max(np.linalg.norm(late - hold, axis=1)) <= 0.3, (hold, late[-1])
    assert planner.proc.poll() is None and nmpc.proc.poll() is None


def test_fly_to_cancel_in_real_time_hovers_where_it_was(ros_node, procs):
    """Without simulated time the cancel takes effect at once (not at a step)."""
    import time

    from action_msgs.msg import GoalStatus
    from msgs_pkg.action import FlyTo
    from msgs_pkg.msg import MpcStatus
    from ros_processes import spin_until
    pilot = Pilot(ros_node)
    mpc = []
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, best_effort())
    procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                              'clock_mode': 'real_time'})
    planner = procs('planner_pkg', 'hlt_planner')
    nmpc = procs('mpc_pkg', 'nmpc_controller')
    logs = lambda: planner.output() + nmpc.output()  # noqa: E731
    assert spin_until(ros_node, lambda: pilot.odom and mpc, 60.0), logs()
    handle, _ = pilot.send(pose([12.0, 3.0, 4.0]))
    assert handle is not None, logs()
    start = pilot.here()
    assert spin_until(ros_node, lambda: np.linalg.norm(pilot.here() - start) > 2.0, 60.0), logs()
    cancel = handle.cancel_goal_async()
    at_cancel = pilot.here()
    assert spin_until(ros_node, cancel.done, 30.0)
    status, result = pilot.result(handle, 30.0)
    assert status == GoalStatus.STATUS_CANCELED and result.code == FlyTo.Result.CANCELLED
    hold = pilot.paths[-1].poses
    assert len(hold) == 1
    hold = np.array([hold[0].pose.position.x, hold[0].pose.position.y, hold[0].pose.position.z])
    assert np.linalg.norm(hold - at_cancel) < 0.5
    t_end = time.monotonic() + 8.0
    spin_until(ros_node, lambda: time.monotonic() > t_end, 20.0)
    late = np.array([xyz(m) for m in pilot.odom[-40:]])
    assert np.max(np.linalg.norm(late - hold, axis=1)) <= 0.3, (hold, late[-1])
