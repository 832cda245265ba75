"""The NMPC node's messages, built from the control loop's numbers (node side: ROS messages,
no policy). Frames: map (ENU) for every pose and vector, base_link for the rotor thrusts."""
from __future__ import annotations

from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped, Vector3
from msgs_pkg.msg import MpcStatus
from nav_msgs.msg import Path
from sensor_msgs.msg import Imu
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory

from core_pkg.ros_io.path_msg import path_from_points
from core_pkg.ros_io.trajectory_msg import trajectory_msg
from mpc_pkg.control_loop import StepOutput
from mpc_pkg.disturbance_estimator import ImuSample
from mpc_pkg.tracking import PreparedPath
from mpc_pkg.trajectory import at_rest, sample_reference

REFERENCE_POSES = 1000     # reference_path / _trajectory are thinned to about this many poses


def idle_status(header: Header, status: int, message: str, sync_timeouts: int) -> MpcStatus:
    """A status without a solve (waiting, inactive, stale)."""
    return MpcStatus(header=header, status=status, message=message,
                     nearest_obstacle_distance=float('inf'), sync_timeouts=sync_timeouts)


def step_status(header: Header, out: StepOutput, position: np.ndarray, nearest: float,
                sync_timeouts: int) -> MpcStatus:
    """The status of a step: the solver's numbers (zero when the NMPC did not run: the
    odometry-loss failsafe) and the tracking error [m, map]."""
    result = out.result
    err = np.asarray(position) - out.reference_position
    solved = result is not None
    return MpcStatus(
        header=header, status=int(out.status), message=out.message,
        solve_time_ms=float(result.solve_time_ms) if solved else 0.0,
        sqp_iterations=int(result.sqp_iterations) if solved else 0,
        cost=float(result.cost) if solved else 0.0,
        max_slack=float(result.max_slack) if solved else 0.0,
        nearest_obstacle_distance=nearest,
        tracking_error=Vector3(x=float(err[0]), y=float(err[1]), z=float(err[2])),
        sync_timeouts=sync_timeouts)


def taken_up(prepared: PreparedPath, hold: bool, yaw: float, dt: float, header: Header
             ) -> tuple[MultiDOFJointTrajectory, Path, np.ndarray, PoseStamped]:
    """A path taken up: reference_trajectory (at rest at the point for a hold), reference_path
    and its points (for the marker), active_goal."""
    sampled = (at_rest(prepared.waypoints[-1]) if hold else
               sample_reference(prepared.timed, dt, REFERENCE_POSES))
    trajectory = trajectory_msg(sampled.times, sampled.positions, sampled.velocities,
                                sampled.accelerations, yaw, header)
    pts = prepared.path.points
    every = max(4, int(np.ceil(len(pts) / REFERENCE_POSES)))
    shown = np.vstack([pts[::every], pts[-1:]])
    goal = PoseStamped(header=header)
    goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = (
        float(c) for c in prepared.waypoints[-1])
    goal.pose.orientation.w = 1.0
    return trajectory, path_from_points(shown, header), shown, goal


def imu_sample(msg: Imu) -> Optional[ImuSample]:
    """sensor_msgs/Imu (orientation of base_link in map ENU, rates and specific force in
    base_link FLU) in the model frames (``ImuSample.of_fields``: None when unusable)."""
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return ImuSample.of_fields(
        [o.x, o.y, o.z, o.w], [w.x, w.y, w.z], [a.x, a.y, a.z],
        msg.orientation_covariance[0] != -1.0 and msg.angular_velocity_covariance[0] != -1.0,
        msg.linear_acceleration_covariance[0] != -1.0)
