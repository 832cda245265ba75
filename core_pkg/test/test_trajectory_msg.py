"""reference_trajectory as the NMPC builds it and the planner reads it (ros_io.trajectory_msg)."""
import numpy as np
import pytest

pytest.importorskip('trajectory_msgs')


def test_samples_heading_and_times_survive_the_message():
    from std_msgs.msg import Header

    from core_pkg.ros_io.trajectory_msg import trajectory_msg, trajectory_points
    t = np.array([0.0, 0.05, 1.234567891])
    p = np.arange(9.0).reshape(3, 3)
    v, a = p + 10.0, p - 10.0
    msg = trajectory_msg(t, p, v, a, np.pi / 2, Header(frame_id='map'))
    assert msg.joint_names == ['base_link'] and msg.header.frame_id == 'map'
    q = msg.points[0].transforms[0].rotation          # yaw 90 deg about map z
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)],
                               atol=1e-12)
    last = msg.points[2]
    assert (last.time_from_start.sec, last.time_from_start.nanosec) == (1, 234567891)
    assert last.velocities[0].linear.y == 17.0 and last.accelerations[0].linear.z == -2.0
    times, points = trajectory_points(msg)
    np.testing.assert_allclose(times, t, atol=1e-9)
    np.testing.assert_array_equal(points, p)
    msg.points[1].transforms = []
    assert trajectory_points(msg) is None
