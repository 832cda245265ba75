from std_msgs.msg import Header

from core_pkg.ros_io.path_msg import path_from_points


def test_path_keeps_points_in_order_with_the_header():
    header = Header(frame_id='map')
    header.stamp.sec = 7
    msg = path_from_points([[1, 2, 3], (4.5, -1.0, 0.25)], header)
    assert msg.header.frame_id == 'map' and len(msg.poses) == 2
    got = [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
    assert got == [(1.0, 2.0, 3.0), (4.5, -1.0, 0.25)]
    assert all(p.header.frame_id == 'map' and p.header.stamp.sec == 7 for p in msg.poses)
    assert all(p.pose.orientation.w == 1.0 for p in msg.poses)
    assert path_from_points([], header).poses == []
