"""The lockstep messages as ``core_pkg.lockstep`` data: a SimStatus as the step it announces, a
PlannerStatus step_ack as an ``Ack`` (duck-typed: no message package is imported here)."""
from __future__ import annotations

from core_pkg.lockstep import Ack, Announcement
from core_pkg.ros_io.odometry import stamp_ns


def announcement(msg) -> Announcement:
    """What a msgs_pkg/SimStatus names (docs/lockstep.md)."""
    o = msg.sensor_origin
    return Announcement.of(
        stamp_ns(msg.header.stamp), (stamp_ns(msg.odom_stamp), msg.odom_count),
        (stamp_ns(msg.obstacles_stamp), msg.obstacles_count),
        (stamp_ns(msg.map_stamp), msg.map_count), (stamp_ns(msg.imu_stamp), msg.imu_count),
        (o.x, o.y, o.z))


def ack(msg) -> Ack:
    """A msgs_pkg/PlannerStatus with step_ack set."""
    return Ack.of(stamp_ns(msg.header.stamp), msg.path_count, stamp_ns(msg.path_stamp))
