"""hlt_planner and nmpc_controller as managed (lifecycle) nodes, driven through the
lifecycle_msgs services (what `ros2 lifecycle set` calls) in a lockstep flight: nothing before
configure, goals refused while inactive, the NMPC hovers when deactivated and flies on when
activated again, cleanup and shutdown."""
import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

GOAL = [20.0, 15.0, 6.0]


def test_lifecycle_transitions_refuse_hover_resume_and_shut_down(ros_node, procs):
    from action_msgs.msg import GoalStatus
    from msgs_pkg.action import FlyTo
    from msgs_pkg.msg import MpcStatus, RotorThrust
    from ros_processes import change_state, get_state, spin_until
    from test_fly_to_action import Pilot, best_effort, pose, xyz
    pilot = Pilot(ros_node)
    thrusts, mpc = [], []
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts', thrusts.append, best_effort())
    ros_node.create_subscription(MpcStatus, 'mpc_status', mpc.append, best_effort())
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                                    'clock_mode': 'lockstep'})
    assert spin_until(ros_node, lambda: pilot.odom, 30.0), sim.output()   # then the others
    planner = procs('planner_pkg', 'hlt_planner', params={'use_sim_time': True,
                                                          'autostart': False})
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': True,
                                                       'autostart': False})
    logs = lambda: planner.output() + nmpc.output()  # noqa: E731
    assert get_state(ros_node, '/hlt_planner', 30.0) == 'unconfigured'
    assert get_state(ros_node, '/nmpc_controller', 30.0) == 'unconfigured'
    assert spin_until(ros_node, lambda: pilot.odom, 30.0)
    spin_until(ros_node, lambda: False, 1.0)
    assert not thrusts and not mpc                        # unconfigured: nothing

    # configured, inactive: goals are refused; the NMPC reports but does not command
    assert change_state(ros_node, '/hlt_planner', 'configure')
    assert get_state(ros_node, '/hlt_planner') == 'inactive'
    handle, _ = pilot.send(pose(GOAL))
    assert handle is None
    assert spin_until(ros_node, lambda: any('not active' in s.message for s in pilot.status),
                      10.0)
    assert change_state(ros_node, '/nmpc_controller', 'configure')
    assert spin_until(ros_node, lambda: mpc, 30.0) and not thrusts

    # active (in order, as a lifecycle manager does): the flight starts
    assert change_state(ros_node, '/hlt_planner', 'activate')
    assert change_state(ros_node, '/nmpc_controller', 'activate')
    assert get_state(ros_node, '/nmpc_controller') == 'active'
    handle, _ = pilot.send(pose(GOAL))
    assert handle is not None, logs()
    start = pilot.here()
    assert spin_until(ros_node, lambda: np.linalg.norm(pilot.here() - start) > 3.0, 60.0), logs()

    # NMPC deactivated mid-flight: it hovers where it was (commands go on)
    n0 = len(pilot.odom)
    assert change_state(ros_node, '/nmpc_controller', 'deactivate')
    n = len(pilot.odom)
    assert spin_until(ros_node, lambda: len(pilot.odom) > n + 200, 60.0), logs()   # 10 s
    late = np.array([xyz(m) for m in pilot.odom[-60:]])
    assert np.max(np.linalg.norm(late - late[-1], axis=1)) < 0.05, late   # hovering
    # where it was: the NMPC holds its odometry at the deactivation, one of the steps around
    # the request (the lockstep run goes on while the request travels)
    around = np.array([xyz(m) for m in pilot.odom[max(n0 - 5, 0):n + 20]])
    assert np.min(np.linalg.norm(around - late[-1], axis=1)) < 0.3
    assert np.linalg.norm(late[-1] - np.array(GOAL)) > 5.0

    # planner deactivated: new goals refused, the running one goes on
    assert change_state(ros_node, '/hlt_planner', 'deactivate')
    refused, _ = pilot.send(pose([4.0, 0.0, 2.0]))
    assert refused is None
    # NMPC active again: it re-joins the path and the FlyTo goal is reached
    assert change_state(ros_node, '/nmpc_controller', 'activate')
    status, result = pilot.result(handle, 120.0)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.code == FlyTo.Result.REACHED, \
        (result, logs())
    assert np.linalg.norm(pilot.here() - np.array(GOAL)) <= 0.35

    # cleanup and shutdown: back to unconfigured, then finalized; the processes keep running
    assert change_state(ros_node, '/nmpc_controller', 'deactivate')
    for target in ('/hlt_planner', '/nmpc_controller'):
        assert change_state(ros_node, target, 'cleanup')
        assert get_state(ros_node, target) == 'unconfigured'
        assert change_state(ros_node, target, 'shutdown')
        assert get_state(ros_node, target) == 'finalized'
    assert planner.proc.poll() is None and nmpc.proc.poll() is None
    assert planner.stop()[0] == 0 and nmpc.stop()[0] == 0
