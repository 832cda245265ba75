"""trajectory_msgs/MultiDOFJointTrajectory of a timed reference (the NMPC's
``reference_trajectory``) and back (the planner's FlyTo feedback reads the time remaining).

One joint, ``base_link``, in the header's frame (map, ENU): positions [m], velocities [m/s] and
accelerations [m/s^2] in that frame too, time_from_start [s]; the heading held along the flight.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Quaternion, Transform, Twist, Vector3
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from core_pkg.model import frames


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def trajectory_msg(times, positions, velocities, accelerations, yaw: float,
                   header: Header) -> MultiDOFJointTrajectory:
    """The samples (times (n,) s; positions, velocities, accelerations (n, 3)) at ENU heading
    `yaw` [rad]."""
    q = frames.enu_yaw_to_quaternion(yaw)          # (x, y, z, w)
    rotation = Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))
    msg = MultiDOFJointTrajectory(header=header, joint_names=['base_link'])
    for t, p, v, a in zip(times, positions, velocities, accelerations):
        sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[Transform(translation=_vector(p), rotation=rotation)],
            velocities=[Twist(linear=_vector(v))], accelerations=[Twist(linear=_vector(a))],
            time_from_start=Duration(sec=sec, nanosec=nanosec)))
    return msg


def trajectory_points(msg: MultiDOFJointTrajectory) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """(times (n,) s, positions (n, 3) m) of the first joint; None when a point lacks it."""
    times = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                      for p in msg.points])
    points = np.array([[p.transforms[0].translation.x, p.transforms[0].translation.y,
                        p.transforms[0].translation.z] for p in msg.points
                       if p.transforms]).reshape(-1, 3)
    return (times, points) if len(points) == len(times) else None
