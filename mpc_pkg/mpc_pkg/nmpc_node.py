"""ROS 2 node `nmpc_controller`: smooths the planned path (Bézier), tracks it with the NMPC and
publishes the four rotor thrusts; or flies the paper's spiral (Section 4.1) with no planner.

Thin by design: smoothing is ``bezier``, the time law ``reference``, the controller ``nmpc``;
the node converts messages (REP-103 map/ENU, base_link/FLU <-> model NED/FRD through
``sim_pkg.model.frames``), holds parameters and the watchdog. One command per odometry message:
in lockstep with the simulator (use_sim_time) that is exactly one command per step.
"""
from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from mpc_pkg.bezier import join_from, smooth_waypoints
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from mpc_pkg.reference import PathFollower, SpeedLimits, TimedPath, helix, model_reference
from msgs_pkg.msg import MpcStatus, RotorThrust
from planner_pkg.occupancy_map import ObstacleMap
from planner_pkg.segment_check import segment_free
from sim_pkg.model import frames
from sim_pkg.ros_io.node_main import run_node
from sim_pkg.ros_io.path_msg import path_from_points
from sim_pkg.ros_io.point_cloud import read_cloud
from sim_pkg.model.quadrotor_model import QuadrotorParams

_CFG = NmpcConfig()     # the NMPC defaults live in NmpcConfig; the node only exposes them
_DEFAULTS = {
    'mode': ('path', 'path: track planned_path; spiral: fly the helix reference, no planner'),
    'horizon': (_CFG.horizon, 'N_p = N_c [-]'), 'dt': (_CFG.dt, 'sample time [s]'),
    'q_diag': (list(_CFG.q_diag), 'Q diagonal (p, v, euler, omega) [-]'),
    'r_diag': (list(_CFG.r_diag), 'R diagonal on du [1/N^2]'),
    'du_max': (_CFG.du_max, '|du| bound per rotor [N]'),
    'v_max': (_CFG.v_max, '|v| bound [m/s]'),
    'omega_max': (_CFG.omega_max, '|omega| bound [rad/s]'),
    'tracking_error_max': (_CFG.tracking_error_max, '|p - p_ref| bound per axis [m]'),
    'euler_max': (_CFG.euler_max, '|roll|, |pitch| bound [rad]'),
    'd_safe': (_CFG.d_safe, 'safe distance to obstacle points [m]'),
    'n_obstacles': (_CFG.n_obstacles, 'k nearest obstacle points in the OCP [-]'),
    'sqp_iterations': (_CFG.sqp_iterations, 'SQP iterations per step at most; 1 = real-time '
                       'iteration'),
    'sqp_step_tolerance': (_CFG.sqp_step_tolerance, 'no further SQP iteration once the step '
                           'max |dw| is below this'),
    'compiled': (_CFG.compiled, 'use the compiled, disk-cached solver (gcc on first use)'),
    'cache_dir': ('', 'compiled solver cache; empty = ~/.cache/quadrotor_nmpc'),
    'v_cruise': (2.0, 'reference cruise speed [m/s]'),
    'a_max': (1.0, 'reference tangential acceleration [m/s^2]'),
    'a_lat_max': (1.5, 'reference lateral acceleration in corners [m/s^2]'),
    'corner_distance': (1.5, 'Bezier corner size along each segment [m]'),
    'max_lead': (1.5, 'the reference waits when this far ahead of the vehicle [m]'),
    'smoothing_resolution': (0.25, 'voxel size of the map the smoothed path is checked on [m]'),
    'goal_tolerance': (0.3, 'GOAL_REACHED within this distance of the path end [m]'),
    'odom_timeout': (0.5, 'STALE_INPUT after this long without odometry [s, node clock]'),
    'obstacle_spacing': (0.3, 'obstacle points are thinned to one per voxel of this size [m]'),
    'spiral_radius': (3.0, 'helix radius [m]'), 'spiral_angular_speed': (0.4, 'helix rate [rad/s]'),
    'spiral_climb_rate': (0.1, 'helix climb rate [m/s]'),
    'spiral_duration': (60.0, 'helix length in time, then hover [s]'),
    'spiral_center': ([0.0, 0.0, 0.0], 'helix centre in map [m] (used if not from start)'),
    'spiral_center_from_start': (True, 'centre the helix so that it starts at the vehicle'),
    'mass': (0.8, 'm [kg]'), 'gravity': (9.81, 'g [m/s^2]'), 'jx': (0.0244, 'J_x [kg m^2]'),
    'jy': (0.0244, 'J_y [kg m^2]'), 'jz': (0.0436, 'J_z [kg m^2]'),
    'arm_length': (0.162, 'L [m]'), 'gamma': (2.17e-3, 'gamma [m]'),
    'frame_id': ('map', 'world frame (ENU) expected on inputs and used on outputs'),
}


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _thin(points: np.ndarray, spacing: float) -> np.ndarray:
    """One point per voxel of `spacing` m: nearby surface samples say little more."""
    if len(points) == 0 or spacing <= 0.0:
        return points
    _, first = np.unique(np.floor(points / spacing).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


class NmpcNode(Node):
    """Parameters are documented in mpc_pkg/README.md and config/nmpc_controller.yaml."""

    def __init__(self) -> None:
        super().__init__('nmpc_controller')
        self.p = {name: self.declare_parameter(name, value, ParameterDescriptor(description=doc)).value
                  for name, (value, doc) in _DEFAULTS.items()}
        p = self.p
        if p['mode'] not in ('path', 'spiral'):
            raise ValueError(f"mode must be 'path' or 'spiral', got {p['mode']!r}")
        self.params = QuadrotorParams.from_mapping(p)
        self.config = NmpcConfig(
            horizon=p['horizon'], dt=p['dt'], q_diag=tuple(p['q_diag']), r_diag=tuple(p['r_diag']),
            du_max=p['du_max'], v_max=p['v_max'], omega_max=p['omega_max'],
            tracking_error_max=p['tracking_error_max'], euler_max=p['euler_max'],
            d_safe=p['d_safe'], n_obstacles=p['n_obstacles'], sqp_iterations=p['sqp_iterations'],
            sqp_step_tolerance=p['sqp_step_tolerance'], compiled=p['compiled'],
            cache_dir=p['cache_dir'])
        self.limits = SpeedLimits(v_cruise=p['v_cruise'], v_max=p['v_max'], a_max=p['a_max'],
                                  a_lat_max=p['a_lat_max'])
        t0 = time.monotonic()
        self.nmpc = NmpcController(self.config, self.params)
        self.get_logger().info(
            f"NMPC ready in {time.monotonic() - t0:.1f} s ({'compiled' if p['compiled'] else 'uncompiled'}"
            f"{', built now' if self.nmpc.compiled_now else ''}); mode {p['mode']}, N = {p['horizon']}, "
            f"dt = {p['dt']} s, k = {p['n_obstacles']} obstacle points, d_safe = {p['d_safe']} m")

        self.frame_id = p['frame_id']
        self.hover = np.full(4, self.params.hover_thrust)
        self.follower: Optional[PathFollower] = None
        self.goal: Optional[np.ndarray] = None
        self.hold_position: Optional[np.ndarray] = None   # hover target when there is no path
        self.spiral_t = 0.0
        self.spiral_center: Optional[np.ndarray] = None
        self.yaw_enu: Optional[float] = None               # heading held along the flight
        self.obstacles_enu = np.zeros((0, 3))
        self.known_points = np.zeros((0, 3))               # all obstacle points ever received
        self.last_odom_ns: Optional[int] = None
        self.last_command = self.hover.copy()
        self.predicted: Optional[np.ndarray] = None
        self.stale_reported = False
        self.pending_path: Optional[np.ndarray] = None

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.thrust_pub = self.create_publisher(RotorThrust, 'rotor_thrusts', reliable)
        self.status_pub = self.create_publisher(MpcStatus, 'mpc_status', reliable)
        self.reference_pub = self.create_publisher(Path, 'reference_path', latched)
        self.predicted_pub = self.create_publisher(Path, 'predicted_path', reliable)
        # Creation order is the executor's order for messages ready together: inputs of a step
        # (cloud, map, path) are taken before the odometry that triggers the step.
        self.create_subscription(PointCloud2, 'obstacles', self._on_obstacles, qos_profile_sensor_data)
        self.create_subscription(PointCloud2, 'map_cloud', self._on_map_cloud, latched)
        self.create_subscription(Path, 'planned_path', self._on_path, latched)
        self.create_subscription(Odometry, 'odom', self._on_odom, qos_profile_sensor_data)
        self.create_timer(0.1, self._watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # --- inputs ------------------------------------------------------------------------------
    def _cloud_points(self, msg: PointCloud2, topic: str) -> Optional[np.ndarray]:
        return read_cloud(msg, self.frame_id, topic, self.get_logger())

    def _remember(self, pts: np.ndarray) -> None:
        self.known_points = _thin(np.vstack([self.known_points, pts]), 0.5 * self.p['smoothing_resolution'])

    def _on_obstacles(self, msg: PointCloud2) -> None:
        pts = self._cloud_points(msg, 'obstacles')
        if pts is not None:
            self.obstacles_enu = _thin(pts, self.p['obstacle_spacing'])
            self._remember(pts)

    def _on_map_cloud(self, msg: PointCloud2) -> None:
        pts = self._cloud_points(msg, 'map_cloud')
        if pts is not None:
            self._remember(pts)

    def _on_path(self, msg: Path) -> None:
        if self.p['mode'] != 'path':
            return
        if msg.header.frame_id != self.frame_id:
            self.get_logger().error(f"planned_path in frame '{msg.header.frame_id}', expected "
                                    f"'{self.frame_id}'; ignored")
            return
        pts = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z]
                        for q in msg.poses], dtype=float).reshape(-1, 3)
        if len(pts) == 0 or not np.all(np.isfinite(pts)):
            self.get_logger().error(f'planned_path with {len(pts)} poses, or non-finite ones; '
                                    'ignored (hovering)')
            return
        if self.last_odom_ns is None:
            self.pending_path = pts       # smoothed from the first odometry
            return
        self._start_path(pts)

    def _start_path(self, waypoints: np.ndarray) -> None:
        """Re-smooth from where the vehicle is now, at its current speed, joining the path ahead
        of the vehicle (not at waypoints it has already passed): no jump, no turning back."""
        position, velocity = self.position_enu, self.velocity_enu
        t0 = time.monotonic()
        free = self._segment_test(np.vstack([position, waypoints]))
        waypoints = join_from(position, waypoints, free)
        path = smooth_waypoints(waypoints, corner_distance=self.p['corner_distance'], segment_free=free)
        direction = path.tangent(0.0)[0] if path.length > 0 else np.zeros(3)
        timed = TimedPath(path, self.limits, v_start=max(0.0, float(np.dot(velocity, direction))))
        self.follower = PathFollower(timed, self.p['dt'], self.p['max_lead'])
        self.goal = waypoints[-1]
        self.hold_position = None
        self.nmpc.reset()
        self.reference_pub.publish(path_from_points(path.points[::4].tolist() + [path.points[-1].tolist()],
                                          Header(stamp=self.last_stamp, frame_id=self.frame_id)))
        self.get_logger().info(
            f'new path: {len(waypoints)} waypoints, smoothed {path.length:.2f} m, '
            f'{timed.duration:.1f} s at up to {self.limits.v_cruise} m/s '
            f'(smoothing {1e3 * (time.monotonic() - t0):.0f} ms)')

    def _segment_test(self, waypoints: np.ndarray):
        """Exact segment test on the planner-style inflated map of all sensed points around the
        path, so the smoothed corners stay free; None when nothing is known yet."""
        if len(self.known_points) == 0:
            return None
        margin = self.p['d_safe'] + 2.0 * self.p['corner_distance']
        lo, hi = waypoints.min(axis=0) - margin, waypoints.max(axis=0) + margin
        obstacle_map = ObstacleMap(lo, hi, self.p['smoothing_resolution'], self.p['d_safe'])
        obstacle_map.add_points(self.known_points)
        grid = obstacle_map.inflated()
        return lambda a, b: segment_free(grid, a, b, outside_blocked=False)

    def _on_odom(self, msg: Odometry) -> None:
        stamp = _stamp_ns(msg.header.stamp)
        if self.last_odom_ns is not None and stamp == self.last_odom_ns:
            self._publish_command(self.last_command, msg.header.stamp)   # re-announced step
            return
        pose, twist = msg.pose.pose, msg.twist.twist
        values = [pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
                  pose.orientation.y, pose.orientation.z, pose.orientation.w, twist.linear.x,
                  twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y, twist.angular.z]
        if not all(math.isfinite(v) for v in values) or abs(pose.orientation.w) + abs(
                pose.orientation.x) + abs(pose.orientation.y) + abs(pose.orientation.z) == 0.0:
            self.get_logger().error('odometry with non-finite values or a zero quaternion; ignored',
                                    throttle_duration_sec=2.0)
            return
        if msg.header.frame_id != self.frame_id:
            self.get_logger().error(f"odom in frame '{msg.header.frame_id}', expected "
                                    f"'{self.frame_id}'; ignored", throttle_duration_sec=2.0)
            return
        self.last_odom_ns, self.last_stamp = stamp, msg.header.stamp
        self.stale_reported = False
        q = [pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w]
        lin = [twist.linear.x, twist.linear.y, twist.linear.z]
        ang = [twist.angular.x, twist.angular.y, twist.angular.z]
        self.x = frames.ros_to_model_state([pose.position.x, pose.position.y, pose.position.z],
                                           q, lin, ang)
        self.position_enu = np.array([pose.position.x, pose.position.y, pose.position.z])
        self.velocity_enu = frames.quaternion_to_matrix(q) @ np.array(lin)
        if self.yaw_enu is None:
            r = frames.quaternion_to_matrix(q)
            self.yaw_enu = math.atan2(r[1, 0], r[0, 0])
        if self.pending_path is not None:
            self._start_path(self.pending_path)
            self.pending_path = None
        self._control(msg.header)

    # --- control -----------------------------------------------------------------------------
    def _reference(self) -> tuple[np.ndarray, np.ndarray, int, str]:
        """Reference positions/velocities (ENU) at stages 0..N (0 = now), and the status and
        message the reference implies."""
        n = self.p['horizon']
        if self.p['mode'] == 'spiral':
            if self.spiral_center is None:
                r = self.p['spiral_radius']
                self.spiral_center = (self.position_enu - [r, 0.0, 0.0]
                                      if self.p['spiral_center_from_start']
                                      else np.asarray(self.p['spiral_center'], dtype=float))
            t = np.minimum(self.spiral_t + self.p['dt'] * np.arange(n + 1), self.p['spiral_duration'])
            self.spiral_t += self.p['dt']
            pos, vel = helix(t, self.spiral_center, self.p['spiral_radius'],
                             self.p['spiral_angular_speed'], self.p['spiral_climb_rate'])
            vel[t >= self.p['spiral_duration']] = 0.0
            return pos, vel, NmpcStatus.OK, ''
        if self.follower is None:
            if self.hold_position is None:
                self.hold_position = self.position_enu.copy()
            pos = np.tile(self.hold_position, (n + 1, 1))
            return pos, np.zeros((n + 1, 3)), NmpcStatus.NO_REFERENCE, 'no planned path: hovering'
        pos, vel = self.follower.step(self.position_enu, n)
        if self.follower.finished and np.linalg.norm(self.position_enu - self.goal) <= self.p['goal_tolerance']:
            return pos, vel, NmpcStatus.GOAL_REACHED, 'at the goal: hovering'
        return pos, vel, NmpcStatus.OK, ''

    def _nearest_obstacles(self) -> np.ndarray:
        """The k cloud points nearest to the predicted trajectory (ENU)."""
        pts, k = self.obstacles_enu, self.p['n_obstacles']
        if len(pts) <= k:
            return pts
        along = self.position_enu[None] if self.predicted is None else self.predicted
        d = np.min(np.linalg.norm(pts[:, None, :] - along[None, ::5, :], axis=2), axis=1)
        return pts[np.argpartition(d, k)[:k]]

    def _control(self, header: Header) -> None:
        pos, vel, status, message = self._reference()
        x_ref = model_reference(pos[1:], vel[1:], self.yaw_enu)
        obstacles = self._nearest_obstacles()
        result = self.nmpc.solve(self.x, x_ref, frames.enu_to_ned(obstacles) if len(obstacles) else None)
        self.predicted = frames.ned_to_enu(result.predicted_states[:, 0:3])
        if result.status != NmpcStatus.OK or status == NmpcStatus.OK:
            status, message = int(result.status), result.message or message
        self._publish_command(result.thrust, header.stamp)
        nearest = (float(np.min(np.linalg.norm(self.obstacles_enu - self.position_enu, axis=1)))
                   if len(self.obstacles_enu) else math.inf)
        err = self.position_enu - pos[0]
        self.status_pub.publish(MpcStatus(
            header=Header(stamp=header.stamp, frame_id=self.frame_id), status=int(status),
            message=message, solve_time_ms=float(result.solve_time_ms),
            sqp_iterations=int(result.sqp_iterations), cost=float(result.cost),
            max_slack=float(result.max_slack), nearest_obstacle_distance=nearest,
            tracking_error=Vector3(x=float(err[0]), y=float(err[1]), z=float(err[2]))))
        self.predicted_pub.publish(path_from_points(self.predicted, Header(stamp=header.stamp,
                                                                 frame_id=self.frame_id)))

    def _publish_command(self, thrust: np.ndarray, stamp) -> None:
        thrust = np.asarray(thrust, dtype=float)
        if thrust.shape != (4,) or not np.all(np.isfinite(thrust)):
            thrust = self.hover
        self.last_command = thrust
        self.thrust_pub.publish(RotorThrust(header=Header(stamp=stamp, frame_id='base_link'),
                                            thrust=[float(f) for f in thrust]))

    def _watchdog(self) -> None:
        """STALE_INPUT when the odometry is older than odom_timeout on the node's clock: wall
        time in real time; simulated time with use_sim_time, which only advances with the
        simulator, so a lockstep run (where the simulator waits for us) is never stale."""
        if self.last_odom_ns is None:
            return
        waited = (self.get_clock().now().nanoseconds - self.last_odom_ns) * 1e-9
        if waited < self.p['odom_timeout']:
            return
        if not self.stale_reported:
            self.get_logger().warn(f'no odometry for {waited:.2f} s: STALE_INPUT, commanding hover')
            self.stale_reported = True
        now = self.get_clock().now().to_msg()
        self._publish_command(self.hover, now)
        self.status_pub.publish(MpcStatus(header=Header(stamp=now, frame_id=self.frame_id),
                                          status=MpcStatus.STALE_INPUT,
                                          message=f'no odometry for {waited:.1f} s: hover command',
                                          nearest_obstacle_distance=math.inf))


def main(args=None) -> None:
    run_node(NmpcNode, args)


if __name__ == '__main__':
    main()
