"""The FlyTo action (planner_pkg/hlt_planner `fly_to`) and compute_path_to_pose, driven with an
rclpy ActionClient against one lockstep stack (simulator, planner, NMPC as processes) that the
module's tests share: bad goals rejected at acceptance, a goal reached with its feedback, a
path computed without flying, a goal preempted by a newer one, a goal cancelled mid-flight (the
vehicle hovers where it was cancelled). The flights are module fixtures, each flown once, in
this order (a later one starts where the earlier one ended); each test checks one behaviour."""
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


@pytest.fixture(scope='module')
def stack(module_ros_node, module_procs):
    """The lockstep stack, up: (pilot, mpc statuses, logs(), planner, nmpc)."""
    from msgs_pkg.msg import MpcStatus, PlannerStatus
    from ros_processes import spin_until
    node = module_ros_node
    pilot = Pilot(node)
    # one after the other, each once the previous one is heard (a simulator that started with
    # both beside it stopped publishing twice on the loaded machine, in DDS; not understood)
    sim = module_procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                                           'clock_mode': 'lockstep'})
    assert spin_until(node, lambda: pilot.odom, 30.0), sim.output()
    planner = module_procs('planner_pkg', 'hlt_planner', params={'use_sim_time': True})
    assert spin_until(node, lambda: any(s.result == PlannerStatus.MAP_UPDATED
                                        for s in pilot.status), 30.0), planner.output()
    nmpc = module_procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': True})
    logs = lambda: planner.output() + nmpc.output()  # noqa: E731
    mpc = []
    node.create_subscription(MpcStatus, 'mpc_status', mpc.append, best_effort())
    assert spin_until(node, lambda: pilot.odom and mpc, 60.0), logs()
    return pilot, mpc, logs, planner, nmpc


@pytest.fixture(scope='module')
def reached(stack):
    """A goal flown to the end, with a cruise speed and an algorithm of its own: (goal, action
    status, result, feedback, where the vehicle is after the result)."""
    pilot, _mpc, logs, _planner, _nmpc = stack
    goal = np.array([12.0, 3.0, 4.0])
    handle, feedback = pilot.send(pose(goal), cruise_speed=1.5, planner_algorithm='a_star')
    assert handle is not None, logs()
    status, result = pilot.result(handle, 120.0)
    return goal, status, result, feedback, pilot.here()


@pytest.mark.parametrize('bad, options, why', [
    (('base_link', [10.0, 0.0, 3.0]), {}, "frame 'base_link'"),
    (('map', [float('nan'), 0.0, 3.0]), {}, 'non-finite'),
    (('map', [5000.0, 0.0, 3.0]), {}, 'max_extent'),
    (('map', [10.0, 0.0, 3.0]), {'planner_algorithm': 'dijkstra'}, "'dijkstra'"),
    (('map', [10.0, 0.0, 3.0]), {'cruise_speed': 50.0}, 'v_cruise')])
def test_a_bad_goal_is_rejected_at_acceptance_with_the_reason(stack, module_ros_node, bad,
                                                               options, why):
    from ros_processes import spin_until
    pilot = stack[0]
    frame, position = bad
    n = len(pilot.status)
    handle, _ = pilot.send(pose(position, frame), **options)
    assert handle is None, why
    assert spin_until(module_ros_node, lambda: any(why in s.message for s in pilot.status[n:]),
                      10.0), (why, [s.message for s in pilot.status[n:]])


def test_a_goal_is_reached(stack, reached):
    from action_msgs.msg import GoalStatus
    from msgs_pkg.action import FlyTo
    goal, status, result, _feedback, here = reached
    assert status == GoalStatus.STATUS_SUCCEEDED and result.code == FlyTo.Result.REACHED, \
        (result, stack[2]())
    assert result.position_error <= 0.35
    assert np.linalg.norm(here - goal) <= 0.35


def test_the_distance_remaining_falls_to_the_goal(reached):
    from msgs_pkg.action import FlyTo
    remaining = [f.distance_remaining for f in reached[3] if f.status == FlyTo.Feedback.FLYING]
    assert remaining, reached[3]
    assert remaining[0] > 8.0 and remaining[-1] < 1.0
    assert all(b <= a + 0.3 for a, b in zip(remaining, remaining[1:]))   # never goes back


def test_the_time_remaining_comes_from_the_reference_trajectory(reached):
    """Unknown (-1) until the planner has the controller's reference_trajectory of this path
    (it may arrive after active_goal), then at least the distance at the cruise speed."""
    from msgs_pkg.action import FlyTo
    flying = [f for f in reached[3] if f.status == FlyTo.Feedback.FLYING]
    eta = [f.estimated_time_remaining for f in flying]
    known = [t for t in eta if t != -1.0]
    assert len(known) >= len(eta) - 5 and all(t >= 0.0 for t in known), eta[:10]
    assert known[0] > flying[0].distance_remaining / 1.5 - 2.0, (known[:5], flying[0])


def test_the_goal_options_hold_for_that_goal_only(stack, reached):
    """The cruise speed reaches the controller; the goal's algorithm leaves the planner's
    parameter (hlt_star) as it was."""
    from msgs_pkg.msg import PlannerStatus
    pilot, _mpc, _logs, _planner, nmpc = stack
    assert 'v_cruise = 1.5' in nmpc.output()
    assert any(s.algorithm == 'hlt_star' and s.result == PlannerStatus.SUCCESS and
               not s.step_ack for s in pilot.status)


def test_compute_path_to_pose_answers_a_path_without_flying_it(stack, reached, module_ros_node):
    from msgs_pkg.msg import PlannerStatus
    from msgs_pkg.srv import ComputePathToPose
    from ros_processes import spin_until
    pilot = stack[0]
    client = module_ros_node.create_client(ComputePathToPose, 'compute_path_to_pose')
    assert client.wait_for_service(timeout_sec=10.0)
    paths_before = len(pilot.paths)
    future = client.call_async(ComputePathToPose.Request(goal=pose([20.0, 15.0, 6.0]),
                                                         planner_id='lazy_theta_star'))
    assert spin_until(module_ros_node, future.done, 30.0)
    answer = future.result()
    assert answer.result == PlannerStatus.SUCCESS, answer.message
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in answer.path.poses])
    assert np.linalg.norm(pts[0] - pilot.here()) < 0.3 and np.allclose(pts[-1], [20, 15, 6])
    assert answer.path_length == pytest.approx(np.linalg.norm(np.diff(pts, axis=0),
                                                              axis=1).sum())
    spin_until(module_ros_node, lambda: False, 1.0)
    assert len(pilot.paths) == paths_before                     # not flown
    assert np.linalg.norm(pilot.here() - reached[0]) <= 0.35


def test_compute_path_to_pose_refuses_a_goal_in_another_frame(stack, module_ros_node):
    from msgs_pkg.msg import PlannerStatus
    from msgs_pkg.srv import ComputePathToPose
    from ros_processes import spin_until
    client = module_ros_node.create_client(ComputePathToPose, 'compute_path_to_pose')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(ComputePathToPose.Request(goal=pose([20.0, 15.0, 6.0], 'odom')))
    assert spin_until(module_ros_node, future.done, 30.0)
    assert future.result().result == PlannerStatus.INVALID_INPUT


@pytest.fixture(scope='module')
def preempted(stack, reached, module_ros_node):
    """A goal preempted by a newer one once the vehicle flies to it: (first handle, second
    handle, the second's feedback)."""
    from ros_processes import spin_until
    pilot = stack[0]
    first, _ = pilot.send(pose([20.0, 15.0, 6.0]))
    assert first is not None
    start = pilot.here()
    assert spin_until(module_ros_node, lambda: np.linalg.norm(pilot.here() - start) > 1.5, 60.0)
    second, second_feedback = pilot.send(pose([4.0, 0.0, 2.0]))
    assert second is not None
    return first, second, second_feedback


def test_a_newer_goal_preempts_the_running_one(stack, preempted):
    from action_msgs.msg import GoalStatus
    from msgs_pkg.action import FlyTo
    status, result = stack[0].result(preempted[0], 30.0)
    assert status == GoalStatus.STATUS_ABORTED and result.code == FlyTo.Result.PREEMPTED, result


@pytest.fixture(scope='module')
def cancelled(stack, preempted, module_ros_node):
    """The newer goal cancelled mid-flight: (action status, result, the hold pose [m, map], the
    odometry stamp [ns] when the cancel was asked)."""
    from msgs_pkg.action import FlyTo
    from ros_processes import spin_until
    pilot, _mpc, logs, _planner, _nmpc = stack
    _first, second, feedback = preempted
    assert spin_until(module_ros_node, lambda: any(
        f.status == FlyTo.Feedback.FLYING and f.distance_remaining > 3.0 for f in feedback),
        60.0), logs()
    cancel_future = second.cancel_goal_async()
    asked = stamp_ns(pilot.odom[-1])
    assert spin_until(module_ros_node, cancel_future.done, 30.0)
    assert len(cancel_future.result().goals_canceling) == 1
    status, result = pilot.result(second, 30.0)
    assert spin_until(module_ros_node, lambda: len(pilot.paths[-1].poses) == 1, 10.0)
    hold = pilot.paths[-1].poses[0].pose.position
    return status, result, np.array([hold.x, hold.y, hold.z]), asked


def test_a_cancelled_goal_ends_cancelled(cancelled):
    from action_msgs.msg import GoalStatus
    from msgs_pkg.action import FlyTo
    status, result, _hold, _asked = cancelled
    assert status == GoalStatus.STATUS_CANCELED and result.code == FlyTo.Result.CANCELLED


def test_a_cancel_holds_where_the_vehicle_was_when_it_took_effect(stack, cancelled):
    """The odometry of the step the cancel took effect at, after the request was sent
    (lockstep: the planner applies it at its next step)."""
    pilot = stack[0]
    _status, _result, hold, asked = cancelled
    nearest = min(pilot.odom, key=lambda m: np.linalg.norm(xyz(m) - hold))
    assert np.linalg.norm(xyz(nearest) - hold) < 0.1        # (best effort: a step may be lost)
    assert -100_000_000 <= stamp_ns(nearest) - asked <= 1_000_000_000, (nearest, asked)


def test_after_a_cancel_the_vehicle_hovers_at_the_hold(stack, cancelled, module_ros_node):
    from ros_processes import spin_until
    pilot, _mpc, _logs, planner, nmpc = stack
    hold = cancelled[2]
    n = len(pilot.odom)
    assert spin_until(module_ros_node, lambda: len(pilot.odom) > n + 200, 60.0)   # 10 s
    late = np.array([xyz(m) for m in pilot.odom[-60:]])
    assert np.max(np.linalg.norm(late - hold, axis=1)) <= 0.3, (hold, late[-1])
    assert planner.proc.poll() is None and nmpc.proc.poll() is None
