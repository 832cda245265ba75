"""A node of the stack killed mid-flight and started again, as a user's launch system would
restart it: the flight goes on to the goal without any other action (lockstep: the simulator
waits for the new controller; the planner re-acknowledges the step it is at)."""
import signal

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

GOAL = [20.0, 15.0, 6.0]


def test_controller_killed_and_restarted_mid_flight_reaches_the_goal(ros_node, procs):
    from msgs_pkg.msg import MpcStatus, SimStatus
    from nav_msgs.msg import Odometry
    from ros_processes import (NMPC_SIM_TIME, lockstep_stack, odom_position, set_parameters,
                               spin_until)
    odom, mpc, sim_status = [], [], []
    # a short queue: the lockstep run may go far ahead of this reader, x() is its newest state
    ros_node.create_subscription(Odometry, 'odom', odom.append, 5)
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, 100)
    ros_node.create_subscription(SimStatus, 'sim_status', sim_status.append, 100)
    # started paused: a lockstep flight is over in a few seconds, before a loaded test would
    # see it pass x = 2 m
    _sim, planner, first = lockstep_stack(procs, GOAL, paused=True)

    def x():
        return odom_position(odom[-1])
    assert spin_until(ros_node, lambda: odom and 'active: commanding' in first.output(), 120.0), \
        first.output()
    assert all(r.successful for r in set_parameters(ros_node, '/quadrotor_sim',
                                                    {'paused': False}))
    assert spin_until(ros_node, lambda: x()[0] > 2.0, 120.0), first.output() + planner.output()
    # the controller is frozen at once (a signal, no DDS round trip), so the lockstep run stops
    # within a step of where this test saw it, however far ahead of the test it was (a pause
    # through SetParameters came too late under load: the flight was over); the simulator is
    # held while the controller is killed, and runs again before the new controller starts, so
    # it waits for that controller as after any crash
    first.proc.send_signal(signal.SIGSTOP)
    assert all(r.successful for r in set_parameters(ros_node, '/quadrotor_sim', {'paused': True}))
    first.stop(signal.SIGKILL)                       # mid-flight, without warning
    spin_until(ros_node, lambda: False, 0.5)         # the held step's odometry
    killed_at = x()
    assert all(r.successful for r in set_parameters(ros_node, '/quadrotor_sim', {'paused': False}))
    second = procs('mpc_pkg', 'nmpc_controller', params=NMPC_SIM_TIME)
    n = len(mpc)
    assert spin_until(ros_node, lambda: any(m.status == MpcStatus.GOAL_REACHED
                                            for m in mpc[n:]), 180.0), \
        second.output() + planner.output()
    assert np.linalg.norm(x() - GOAL) <= 0.5
    # it really was mid-flight
    assert np.linalg.norm(killed_at - GOAL) > 3.0
    assert sim_status[-1].collision_count == 0
    assert 'new path' in second.output()             # it took up the planner's latched path
