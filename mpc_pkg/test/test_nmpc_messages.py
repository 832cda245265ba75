"""The NMPC node's messages of a path taken up (nmpc_messages.taken_up): the reference
trajectory samples the timed path from rest to rest, reference_path follows the smoothed path
to its end, active_goal is the last waypoint; a hold is one sample at rest at the point."""
import numpy as np
import pytest

pytest.importorskip('msgs_pkg')


def test_taken_up_path_and_hold():
    from std_msgs.msg import Header

    from mpc_pkg import nmpc_messages
    from mpc_pkg.nmpc_params import NmpcParameters
    from mpc_pkg.tracking import ReferenceManager
    manager = ReferenceManager(NmpcParameters())
    waypoints = np.array([[0.0, 0.0, 1.0], [6.0, 0.0, 1.0], [6.0, 4.0, 1.0]])
    prepared = manager.prepare_path(waypoints, waypoints[0], np.zeros(3))
    header = Header(frame_id='map')
    trajectory, reference, shown, goal = nmpc_messages.taken_up(prepared, False, 0.0, 0.05,
                                                                header)
    first, last = trajectory.points[0], trajectory.points[-1]
    assert first.time_from_start.sec == 0 and first.time_from_start.nanosec == 0
    end = last.time_from_start.sec + 1e-9 * last.time_from_start.nanosec
    assert end == pytest.approx(prepared.timed.duration, abs=0.05)
    for point, at in ((first, waypoints[0]), (last, waypoints[-1])):
        t = point.transforms[0].translation
        np.testing.assert_allclose([t.x, t.y, t.z], at, atol=1e-6)
        v = point.velocities[0].linear
        assert np.linalg.norm([v.x, v.y, v.z]) < 1e-6           # from rest, to rest
    assert len(reference.poses) == len(shown)
    np.testing.assert_allclose(shown[-1], waypoints[-1], atol=1e-9)
    assert (goal.pose.position.x, goal.pose.position.y, goal.pose.position.z) == (6.0, 4.0, 1.0)
    hold = manager.prepare_path(waypoints[:1], waypoints[0], np.zeros(3))
    trajectory, _reference, _shown, goal = nmpc_messages.taken_up(hold, True, 0.0, 0.05, header)
    assert len(trajectory.points) == 1 and goal.pose.position.x == 0.0
