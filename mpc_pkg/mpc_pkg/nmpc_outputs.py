"""What ``nmpc_controller`` publishes (node side: ROS messages, no policy; the messages are
built by ``nmpc_messages``): mpc_status, the health of its inputs and outputs (/diagnostics) and
the markers in every lifecycle state; from configure on the owned rotor_thrusts,
predicted_path, disturbance_estimate and, when a path is taken up, reference_trajectory,
reference_path and active_goal. It keeps the last answer (command and status) so a step asked
again gets the same one. Frames: map (ENU), base_link (FLU) for the thrusts.
"""
from __future__ import annotations

import time
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Vector3, Wrench, WrenchStamped
from msgs_pkg.msg import MpcStatus, RotorThrust
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from core_pkg import marker_geometry
from core_pkg.health import Health, Report
from core_pkg.model import frames
from core_pkg.model.state import EULER
from core_pkg.ros_io import markers
from core_pkg.ros_io.odometry import stamp_ns
from core_pkg.ros_io.path_msg import path_from_points
from mpc_pkg import nmpc_health
from mpc_pkg import nmpc_messages as messages
from mpc_pkg.control_loop import StepOutput
from mpc_pkg.disturbance_estimator import body_torque_to_world
from mpc_pkg.nmpc_params import NmpcParameters
from mpc_pkg.tracking import PreparedPath

HORIZON_MARKER_PERIOD = 0.1   # wall seconds between two ~/markers/horizon (publish cost)


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


class NmpcOutputs:
    """The NMPC node's publishers and its health (``nmpc_health``)."""

    def __init__(self, node, v: NmpcParameters, lockstep: bool) -> None:
        self.node, self.frame_id = node, v.frame_id
        self.status_pub = node.create_publisher(       # a plain publisher: every state
            MpcStatus, 'mpc_status', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.health = Health(node.get_fully_qualified_name(), node.get_namespace(),
                             nmpc_health.inputs(v.odom_timeout, lockstep), nmpc_health.OUTPUTS)
        self.nmpc_health = nmpc_health.NmpcHealth(v.dt)
        self.horizon_marker_sent = 0.0
        self.horizon_markers_pub = node.create_publisher(MarkerArray, '~/markers/horizon',
                                                         markers.QOS)
        self.reference_markers_pub = node.create_publisher(MarkerArray, '~/markers/reference',
                                                           markers.LATCHED)
        self.last_status: Optional[MpcStatus] = None      # of the step answered last
        self.hover = self.last_command = np.zeros(4)

    def configure(self, frame_id: str, hover: np.ndarray) -> None:
        """The owned publishers; the last answer is hover, no status."""
        node = self.node
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.thrust_pub = node.owned_publisher(RotorThrust, 'rotor_thrusts', reliable)
        self.reference_pub = node.owned_publisher(Path, 'reference_path', latched)
        self.predicted_pub = node.owned_publisher(Path, 'predicted_path', reliable)
        self.goal_pub = node.owned_publisher(PoseStamped, 'active_goal', latched)
        self.trajectory_pub = node.owned_publisher(MultiDOFJointTrajectory,
                                                   'reference_trajectory', latched)
        self.disturbance_pub = node.owned_publisher(WrenchStamped, 'disturbance_estimate',
                                                    reliable)
        self.frame_id, self.hover = frame_id, hover
        self.last_command, self.last_status = hover.copy(), None

    def heard(self, topic: str, stamp: Optional[Time]) -> None:
        """An input or output message; stamp None: an event without a readable stamp."""
        now = self.node.get_clock().now().nanoseconds
        self.health.heard(topic, now if stamp is None else stamp_ns(stamp), now)

    def _header(self, stamp: Time) -> Header:
        return Header(stamp=stamp, frame_id=self.frame_id)

    def command(self, thrust: np.ndarray, stamp: Time) -> None:
        """rotor_thrusts [N] stamped `stamp`; hover instead of a malformed or non-finite one."""
        thrust = np.asarray(thrust, dtype=float)
        if thrust.shape != (4,) or not np.all(np.isfinite(thrust)):
            thrust = self.hover
        self.last_command = thrust
        self.thrust_pub.publish(RotorThrust(header=Header(stamp=stamp, frame_id='base_link'),
                                            thrust=[float(f) for f in thrust]))
        self.heard('rotor_thrusts', stamp)

    def repeat(self, stamp: Time) -> None:
        """The last answer again (a step asked again), so a late subscriber has it too."""
        self.command(self.last_command, stamp)
        if self.last_status is not None:
            self.status_pub.publish(self.last_status)

    def step(self, out: StepOutput, stamp: Time, measured: np.ndarray, loop,
             timeouts: int) -> None:
        """A step's answer of the ``ControlLoop`` `loop`, in this order: the command,
        disturbance_estimate, mpc_status, predicted_path, the horizon marker. The status is at
        the odometry's position `measured` [m, map] when the NMPC ran, else (the failsafe) at
        the estimator's, with the nearest known obstacle from there."""
        self.command(out.thrust, stamp)
        estimate = loop.estimator.state
        position = (measured if out.result is not None or estimate is None
                    else frames.ned_to_enu(estimate[:3]))
        self.last_status = messages.step_status(self._header(stamp), out, position,
                                                loop.obstacles.nearest_distance(position),
                                                timeouts)
        self._disturbance(self._header(stamp), loop.estimator,
                          loop.values.disturbance_estimation)
        self.status_pub.publish(self.last_status)
        # predicted_path and the marker only while subscribed: nobody's input in the loop, and
        # built pose by pose they cost more than the rest of the step's messages
        if out.predicted is not None and self.predicted_pub.get_subscription_count():
            self.predicted_pub.publish(path_from_points(out.predicted, self._header(stamp)))
        self.heard('mpc_status', stamp)
        result = out.result
        self.nmpc_health.step(out.status, result.solve_time_ms if result is not None else 0.0,
                              result is not None)
        now = time.monotonic()
        if (out.predicted is not None and now - self.horizon_marker_sent >= HORIZON_MARKER_PERIOD
                and self.horizon_markers_pub.get_subscription_count()):
            self.horizon_marker_sent = now
            self.horizon_markers_pub.publish(markers.marker_array([markers.line_strip(
                self._header(stamp), 'horizon', out.predicted, 0.05, marker_geometry.HORIZON)]))

    def _disturbance(self, header: Header, est, estimation: bool) -> None:
        """disturbance_estimate: the estimator's external force and torque, both in map ENU
        (the model's torque is in the body frame: rotated with the estimated attitude); zero
        before the filter started. Published with estimation off too (estimated, not used)."""
        d, x = est.disturbance, est.state
        force = frames.ned_to_enu(d[:3])
        torque = (frames.ned_to_enu(body_torque_to_world(d[3:], x[EULER])) if x is not None
                  else np.zeros(3))
        if self.disturbance_pub.get_subscription_count():     # nobody's input in the loop
            self.disturbance_pub.publish(WrenchStamped(header=header, wrench=Wrench(
                force=_vector(force), torque=_vector(torque))))
        self.nmpc_health.disturbance(estimation, force, torque, est.at_bound, est.resets)

    def taken_up(self, prepared: PreparedPath, hold: bool, yaw: float, dt: float,
                 v_cruise: float, stamp: Time) -> None:
        """reference_trajectory, reference_path (and its marker), active_goal of a path taken
        up (a hold: at rest at its point), and the log line."""
        header = self._header(stamp)
        trajectory, reference, shown, goal = messages.taken_up(prepared, hold, yaw, dt, header)
        self.trajectory_pub.publish(trajectory)
        self.reference_pub.publish(reference)
        self.reference_markers_pub.publish(markers.marker_array([markers.line_strip(
            header, 'reference', shown, 0.05, marker_geometry.REFERENCE)]))
        self.goal_pub.publish(goal)
        self.node.get_logger().info(
            f'new path: {len(prepared.waypoints)} waypoints, smoothed {prepared.path.length:.2f}'
            f' m, {prepared.timed.duration:.1f} s at up to {v_cruise} m/s '
            f'(smoothing {prepared.smoothing_ms:.0f} ms, in the worker)')

    def idle(self, stamp: Time, status: int, message: str, timeouts: int) -> None:
        """A status without a solve (waiting, inactive, stale)."""
        self.status_pub.publish(messages.idle_status(self._header(stamp), status, message,
                                                     timeouts))

    def report(self, timeouts: int) -> Report:
        message = self.last_status.message if self.last_status is not None else ''
        return self.health.report(self.node.get_clock().now().nanoseconds,
                                  self.nmpc_health.checks(timeouts, message),
                                  self.nmpc_health.values(timeouts))
