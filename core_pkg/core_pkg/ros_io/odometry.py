"""nav_msgs/Odometry <-> the model state: the one conversion between what the simulator
publishes and what the planner, the NMPC and the analysis read.

ROS side (REP-103): pose of ``child_frame_id`` (base_link, FLU) in ``header.frame_id`` (map,
ENU); twist in the child frame, as nav_msgs specifies. Model side: the 12-state of
``core_pkg.model.quadrotor_model`` (NED/FRD), converted through ``core_pkg.model.frames``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from std_msgs.msg import Header

from core_pkg.model import frames


class OdometryError(ValueError):
    """An Odometry message that cannot be used: wrong frame, non-finite values, zero quaternion."""


@dataclass(frozen=True)
class OdometryState:
    """What a consumer needs of one Odometry message."""

    stamp_ns: int                 # header stamp [ns] (node clock of the publisher)
    position: np.ndarray          # (3,) base_link origin in map, ENU [m]
    quaternion: np.ndarray        # (4,) orientation of base_link in map, (x, y, z, w)
    velocity: np.ndarray          # (3,) linear velocity in map, ENU [m/s]
    x: np.ndarray                 # (12,) model state, NED/FRD

    @property
    def yaw(self) -> float:
        """Heading of base_link's x axis about map z [rad], 0 = east."""
        r = frames.quaternion_to_matrix(self.quaternion)
        return math.atan2(r[1, 0], r[0, 0])


def stamp_ns(stamp) -> int:
    """builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def time_msg(ns: int) -> Time:
    """Integer nanoseconds as builtin_interfaces/Time (the inverse of ``stamp_ns``)."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def odometry_msg(x, stamp, frame_id: str = 'map', child_frame_id: str = 'base_link') -> Odometry:
    """The Odometry of model state x (12, NED/FRD), stamped `stamp`."""
    pos, quat, lin, ang = frames.model_state_to_ros(x)
    msg = Odometry()
    msg.header = Header(stamp=stamp, frame_id=frame_id)
    msg.child_frame_id = child_frame_id
    pose, twist = msg.pose.pose, msg.twist.twist
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in pos)
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = (float(v) for v in quat)
    twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in lin)
    twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in ang)
    return msg


def read_odometry(msg: Odometry, frame_id: str, logger) -> 'OdometryState | None':
    """The state of an Odometry message, or None (with a throttled error on `logger`) when it
    cannot be used: nodes ignore such input, never crash."""
    try:
        return odometry_state(msg, frame_id)
    except OdometryError as exc:
        logger.error(f'{exc}; ignored', throttle_duration_sec=2.0)
        return None


def odometry_state(msg: Odometry, frame_id: str = 'map') -> OdometryState:
    """The state an Odometry message carries; raises OdometryError (with the reason) for a
    message in another frame than `frame_id`, with non-finite values or a zero quaternion."""
    if msg.header.frame_id != frame_id:
        raise OdometryError(f"odom in frame '{msg.header.frame_id}', expected '{frame_id}'")
    pose, twist = msg.pose.pose, msg.twist.twist
    return state_of(stamp_ns(msg.header.stamp),
                    np.array([pose.position.x, pose.position.y, pose.position.z]),
                    np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z,
                              pose.orientation.w]),
                    np.array([twist.linear.x, twist.linear.y, twist.linear.z]),
                    np.array([twist.angular.x, twist.angular.y, twist.angular.z]))


def state_of(stamp: int, position: np.ndarray, quaternion: np.ndarray, linear: np.ndarray,
             angular: np.ndarray) -> OdometryState:
    """The state of an Odometry's fields (REP-103: pose in map, twist in base_link), what
    ``odometry_state`` reads from the message; ``state_of(t, *frames.model_state_to_ros(x))``
    is exactly what a receiver of ``odometry_msg(x, t)`` gets (float64 fields), without the
    message (the headless runner). Raises OdometryError as ``odometry_state`` does."""
    values = np.concatenate([position, quaternion, linear, angular])
    if not np.all(np.isfinite(values)):
        raise OdometryError('odom with non-finite values')
    if not np.any(quaternion):
        raise OdometryError('odom with a zero quaternion')
    x = frames.ros_to_model_state(position, quaternion, linear, angular)
    velocity = frames.quaternion_to_matrix(quaternion) @ linear
    return OdometryState(stamp, position, quaternion, velocity, x)
