"""Lockstep off the happy path (docs/lockstep.md): a controller restarted after the planner has
replanned, at a paused step whose cloud was published steps before, joins the next step without
a single sync timeout; Ctrl-C at any moment ends every node without a traceback."""
import signal

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FIRST_GOAL = [20.0, 15.0, 6.0]
SECOND_GOAL = [12.0, -3.0, 4.0]


def stamp_ns(s):
    return s.sec * 1_000_000_000 + s.nanosec


def test_restarted_controller_after_a_replan_joins_at_once(ros_node, procs):
    """The planner has published two paths (the goal parameter, then a goal_pose); the NMPC is
    killed at a paused step that names a cloud of an earlier step, and a new one started: it gets
    the latched path (one, while the acks count two) and the latched cloud, and solves every step
    from the first one without a sync timeout or a "still lacks" warning."""
    from geometry_msgs.msg import PoseStamped
    from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import (NMPC_SIM_TIME, lockstep_stack, odom_position, set_parameters,
                               spin_until)
    odom, mpc, sim_status, acks = [], [], [], []
    ros_node.create_subscription(Odometry, 'odom', odom.append, 5)
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, 100)
    ros_node.create_subscription(SimStatus, 'sim_status', sim_status.append, 100)
    ros_node.create_subscription(PlannerStatus, 'planner_status', lambda m: m.step_ack and
                                 acks.append(m), QoSProfile(
                                     depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                     durability=DurabilityPolicy.TRANSIENT_LOCAL))
    goal_pub = ros_node.create_publisher(PoseStamped, 'goal_pose', 10)
    sim, planner, first = lockstep_stack(procs, FIRST_GOAL)
    assert spin_until(ros_node, lambda: odom and odom_position(odom[-1])[0] > 1.0, 120.0), \
        first.output() + planner.output()
    goal = PoseStamped()
    goal.header.frame_id = 'map'            # stamp 0: applied at the next step
    goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = SECOND_GOAL
    for _ in range(60):         # a goal published before the planner's side matched is lost
        goal_pub.publish(goal)
        if spin_until(ros_node, lambda: acks and acks[-1].path_count >= 2, 1.0):
            break
    assert acks and acks[-1].path_count >= 2, planner.output()

    def pause_at_a_step_without_its_own_cloud():
        for _ in range(20):
            assert all(r.successful for r in set_parameters(ros_node, '/quadrotor_sim',
                                                            {'paused': True}))
            spin_until(ros_node, lambda: False, 0.8)       # the held step, re-announced
            s = sim_status[-1]
            if s.obstacles_count and stamp_ns(s.obstacles_stamp) < stamp_ns(s.header.stamp):
                return s
            set_parameters(ros_node, '/quadrotor_sim', {'paused': False})
            spin_until(ros_node, lambda: False, 0.05)
        raise AssertionError('every pause landed on a cloud step')
    held = pause_at_a_step_without_its_own_cloud()
    first.stop(signal.SIGKILL)
    assert acks[-1].path_count >= 2 and stamp_ns(acks[-1].path_stamp) > 0
    second = procs('mpc_pkg', 'nmpc_controller', params=NMPC_SIM_TIME)
    assert spin_until(ros_node, lambda: 'active: commanding' in second.output(), 120.0), \
        second.output()
    n = len(mpc)
    assert all(r.successful for r in set_parameters(ros_node, '/quadrotor_sim', {'paused': False}))
    held_ns = stamp_ns(held.header.stamp)

    def answered(steps):
        return [m for m in mpc[n:] if stamp_ns(m.header.stamp) >= held_ns + steps * 10_000_000]
    assert spin_until(ros_node, lambda: answered(200), 120.0), second.output()
    out = second.output()
    assert 'still lacks' not in out, out
    assert all(m.sync_timeouts == 0 for m in mpc[n:]), [m.sync_timeouts for m in mpc[n:]]
    assert 'new path' in out                       # it took up the latched path
    assert sim_status[-1].collision_count == 0
    # the held step was answered by the new controller well before any timeout: no late step
    # beyond the kill itself
    late = sim_status[-1].lockstep_timeouts - held.lockstep_timeouts
    assert late <= 2, late
    assert 'Traceback' not in sim.output() + planner.output()


def test_ctrl_c_at_any_moment_ends_every_node_without_a_traceback(ros_node, procs):
    """SIGINT to the controller, the planner and the simulator of a running lockstep flight, at
    several moments (the controller three times: after start, mid-flight, at once after a
    restart): every one exits 0, and no output holds a traceback or a [FATAL] line."""
    from msgs_pkg.msg import MpcStatus
    from ros_processes import spin_until
    mpc = []
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, 100)
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                                    'clock_mode': 'lockstep'})
    planner = procs('planner_pkg', 'hlt_planner', params={
        'use_sim_time': True, 'use_goal_param': True, 'goal': FIRST_GOAL})
    outputs, codes = [], []
    for wait_steps in (1, 150, 0):
        nmpc = procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': True})
        n = len(mpc)
        if wait_steps:
            assert spin_until(ros_node, lambda: len(mpc) - n >= wait_steps, 120.0), \
                nmpc.output()
        else:
            spin_until(ros_node, lambda: 'NMPC ready' in nmpc.output(), 60.0)
        code, _took = nmpc.stop(signal.SIGINT)
        codes.append(code)
        outputs.append(nmpc.output())
    for p in (planner, sim):
        code, _took = p.stop(signal.SIGINT)
        codes.append(code)
        outputs.append(p.output())
    for out in outputs:
        assert 'Traceback' not in out and '[FATAL]' not in out, out
    assert codes == [0] * 5, codes
