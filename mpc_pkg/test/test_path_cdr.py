"""path_cdr reads what rclpy serializes (the raw planned_path subscription)."""
import numpy as np
import pytest
from nav_msgs.msg import Path
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from mpc_pkg.path_cdr import PathFormatError, path_points, path_stamp
from core_pkg.ros_io.path_msg import path_from_points


@pytest.mark.parametrize('n, frame', [(0, 'map'), (1, 'm'), (7, 'odom'), (2000, 'map')])
def test_positions_and_frame_as_serialized(n, frame):
    pts = np.random.default_rng(n).uniform(-50.0, 50.0, size=(n, 3))
    msg = path_from_points(pts, Header(frame_id=frame))
    for i, pose in enumerate(msg.poses):            # per-pose frames of varying length
        pose.header = Header(frame_id='x' * (i % 5))
    got_frame, got = path_points(serialize_message(msg))
    assert got_frame == frame
    np.testing.assert_array_equal(got.reshape(-1, 3), pts.reshape(-1, 3))


@pytest.mark.parametrize('data', [b'', b'\x01\x00\x00\x00', serialize_message(Path())[:6],
                                  serialize_message(path_from_points(
                                      [[1.0, 2.0, 3.0]], Header(frame_id='map')))[:-8]])
def test_malformed_bytes_raise_a_format_error(data):
    with pytest.raises(PathFormatError):
        path_points(data)


def test_the_stamp_as_serialized():
    from builtin_interfaces.msg import Time
    msg = path_from_points([[1.0, 2.0, 3.0]], Header(stamp=Time(sec=12, nanosec=340_000_000),
                                                     frame_id='map'))
    assert path_stamp(serialize_message(msg)) == 12_340_000_000
    with pytest.raises(PathFormatError):
        path_stamp(b'\x00\x01\x00\x00\x01')
