"""The FlyTo action in real time (no simulated time): a cancel takes effect at once, not at a
step, and the vehicle hovers where it was. Apart from tests/test_fly_to_action.py, whose
lockstep stack runs for the whole of that module."""
import numpy as np
import pytest

from test_fly_to_action import Pilot, best_effort, pose, xyz

pytestmark = [pytest.mark.ros, pytest.mark.slow]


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
