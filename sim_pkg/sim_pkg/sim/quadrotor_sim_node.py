"""ROS 2 node `quadrotor_sim`: flies the Eq. (5) quadrotor in a world, publishes odometry, the
obstacle sensor cloud, the whole map once, and a status with true clearance and collisions.

Thin by design: the physics is ``simulator.QuadrotorSimulator``, the geometry ``worlds``, the
frame conversions ``frames``. Topics are relative, so ``-r __ns:=/drone1`` namespaces everything.
"""
from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data)
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from msgs_pkg.msg import RotorThrust, SimStatus
from sim_pkg.model import frames
from sim_pkg.ros_io.node_main import run_node
from sim_pkg.ros_io.point_cloud import xyz_to_cloud
from sim_pkg.model.quadrotor_model import QuadrotorParams
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds import load_world

CLOCK_MODES = ('real_time', 'lockstep')


def _seconds_to_msg(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class QuadrotorSimNode(Node):
    """Parameters are documented in sim_pkg/README.md and config/quadrotor_sim.yaml."""

    def __init__(self) -> None:
        super().__init__('quadrotor_sim')
        p = self._declare_parameters()
        self.clock_mode = p['clock_mode']
        if self.clock_mode not in CLOCK_MODES:
            raise ValueError(f"clock_mode must be one of {CLOCK_MODES}, got '{self.clock_mode}'")
        self.frame_id, self.child_frame_id = p['frame_id'], p['child_frame_id']

        seed = p['seed'] if p['seed'] >= 0 else None
        self.world = load_world(p['world'], resolution=p['world_resolution'], seed=seed)
        params = QuadrotorParams.from_mapping({**p, 'du_max': p['delta_thrust_max']})
        x0 = self._initial_state(p)
        self.sim = QuadrotorSimulator(params, self.world, x0, dt=p['dt'], substeps=p['substeps'],
                                      vehicle_radius=p['vehicle_radius'])
        self.dt_ns = int(round(p['dt'] * 1e9))
        self.r_det = p['r_det']
        self.cloud_spacing = p['obstacles_spacing']
        rate = p['obstacles_rate']
        self.cloud_every = max(1, int(round(1.0 / (rate * p['dt'])))) if rate > 0.0 else 0
        self.lockstep_timeout = p['lockstep_timeout']
        self.wait_first_command = p['lockstep_wait_first_command']
        self.duration = p['duration']

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.odom_pub = self.create_publisher(Odometry, 'odom', reliable)
        self.status_pub = self.create_publisher(SimStatus, 'sim_status', reliable)
        self.cloud_pub = self.create_publisher(PointCloud2, 'obstacles', QoSProfile(
            depth=2, reliability=ReliabilityPolicy.RELIABLE))
        self.map_pub = self.create_publisher(PointCloud2, 'map_cloud', latched)
        self.clock_pub = (self.create_publisher(ClockMsg, '/clock', reliable)
                          if self.clock_mode == 'lockstep' else None)
        # Best effort receives from both reliable and best-effort publishers.
        self.create_subscription(RotorThrust, 'rotor_thrusts', self._on_command,
                                 qos_profile_sensor_data)

        self.received_command = False
        self.sim_timeouts = 0
        self.waiting_since = time.monotonic()
        self.last_time_ns = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.clock_mode == 'real_time':
            self.create_timer(p['dt'], self._advance, clock=steady)
        else:
            self.create_timer(min(0.02, self.lockstep_timeout / 4.0), self._lockstep_watchdog,
                              clock=steady)

        self._publish_map_cloud(p['map_cloud_spacing'])
        self._publish_state()
        self.get_logger().info(
            f"world '{self.world.name}' ({len(self.world.obstacles)} obstacles), clock_mode "
            f"{self.clock_mode}, dt {p['dt']} s x {p['substeps']} RK4 substeps, F_max "
            f"{self.sim.thrust_max:.4f} N, start (ENU) {np.round(self.sim.position_enu, 3).tolist()}")

    def _declare_parameters(self) -> dict:
        defaults = {
            'world': ('paper_obstacles', 'built-in world name (empty, paper_obstacles, forest, '
                      'city) or a path to a .yaml world file or a .3dmap voxel map'),
            'world_resolution': (1.0, 'voxel edge of a .3dmap world [m]'),
            'seed': (-1, "seed of random world generators; -1 keeps the world file's seed"),
            'clock_mode': ('real_time', 'real_time (wall timer) or lockstep (publishes /clock, '
                           'each step waits for the command of that step)'),
            'dt': (0.05, 'integration step = control period [s]'),
            'substeps': (10, 'RK4 substeps per dt [-]'),
            'lockstep_timeout': (0.5, 'lockstep: wall time to wait for a command before holding '
                                 'the last one [s]'),
            'lockstep_wait_first_command': (True, 'lockstep: do not advance before the first '
                                            'command arrives (deterministic start)'),
            'duration': (0.0, 'stop after this much simulated time [s]; 0 = run until shutdown'),
            'mass': (0.8, 'm [kg]'), 'gravity': (9.81, 'g [m/s^2]'),
            'jx': (0.0244, 'J_x [kg m^2]'), 'jy': (0.0244, 'J_y [kg m^2]'),
            'jz': (0.0436, 'J_z [kg m^2]'), 'arm_length': (0.162, 'L [m]'),
            'gamma': (2.17e-3, 'rotor angular momentum to lift ratio [m]'),
            'delta_thrust_max': (1.96, 'per-rotor thrust is clamped to [0, m g / 4 + this] [N]'),
            'vehicle_radius': (0.25, 'collision when the clearance is below this [m]'),
            'start_from_world': (True, "start at the world file's start position if it has one"),
            'initial_position': ([0.0, 0.0, 1.0], 'start position in map (ENU) [m]'),
            'initial_yaw': (0.0, 'start heading about map z, 0 = facing east [rad]'),
            'r_det': (10.0, 'obstacle sensor detection radius [m]'),
            'obstacles_rate': (5.0, 'obstacle cloud rate in simulated time [Hz]; 0 = off'),
            'obstacles_spacing': (0.25, 'spacing of obstacle surface points [m]'),
            'map_cloud_spacing': (0.25, 'spacing of the points of the whole-map cloud [m]'),
            'frame_id': ('map', 'world frame of odometry and clouds (ENU)'),
            'child_frame_id': ('base_link', 'body frame of the odometry twist (FLU)'),
        }
        return {name: self.declare_parameter(name, value, ParameterDescriptor(description=doc)).value
                for name, (value, doc) in defaults.items()}

    def _initial_state(self, p: dict) -> np.ndarray:
        position = np.asarray(p['initial_position'], dtype=float)
        if p['start_from_world'] and self.world.start is not None:
            position = np.asarray(self.world.start, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f'initial_position must be 3 finite numbers, got {position}')
        return frames.ros_to_model_state(position, frames.enu_yaw_to_quaternion(p['initial_yaw']),
                                         np.zeros(3), np.zeros(3))

    # --- commands and stepping -------------------------------------------------------------
    def _on_command(self, msg: RotorThrust) -> None:
        if not self.sim.set_command(msg.thrust):
            self.get_logger().warn(
                f'rejected non-finite rotor_thrusts {list(msg.thrust)}; holding '
                f'{np.round(self.sim.command, 4).tolist()} '
                f'({self.sim.counters.rejected_commands} rejected so far)',
                throttle_duration_sec=2.0)
            return
        self.received_command = True
        if self.clock_mode == 'lockstep':
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if stamp_ns == 0 or stamp_ns >= self.last_time_ns:
                self._advance()

    def _lockstep_watchdog(self) -> None:
        waited = time.monotonic() - self.waiting_since
        if waited < self.lockstep_timeout:
            return
        if not self.received_command and self.wait_first_command:
            self.get_logger().info('lockstep: waiting for the first rotor_thrusts command',
                                   throttle_duration_sec=5.0)
            self.waiting_since = time.monotonic()
            self._publish_state()   # for subscribers that joined late
            return
        self.sim_timeouts += 1
        self.get_logger().warn(
            f'lockstep: no rotor_thrusts for {waited:.2f} s at t = {self.sim.time:.2f} s; '
            f'holding the last command ({self.sim_timeouts} timeouts so far)',
            throttle_duration_sec=2.0)
        self._advance()

    def _advance(self) -> None:
        if self.duration > 0.0 and self.sim.time >= self.duration - 1e-9:
            self.get_logger().info(f'duration {self.duration} s reached; shutting down')
            raise SystemExit(0)
        faults = self.sim.counters.integration_faults
        self.sim.step()
        if self.sim.counters.integration_faults > faults:
            self.get_logger().error('integration produced a non-finite state (attitude at the '
                                    'Euler singularity?); state held', throttle_duration_sec=2.0)
        self._publish_state()

    # --- publishing --------------------------------------------------------------------------
    def _stamp(self) -> Time:
        if self.clock_mode == 'lockstep':
            return _seconds_to_msg(self.sim.counters.steps * self.dt_ns)
        return self.get_clock().now().to_msg()

    def _publish_state(self) -> None:
        self.waiting_since = time.monotonic()
        stamp = self._stamp()
        self.last_time_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        if self.cloud_every and self.sim.counters.steps % self.cloud_every == 0:
            pts = self.world.points_within(self.sim.position_enu, self.r_det, self.cloud_spacing)
            self.cloud_pub.publish(xyz_to_cloud(pts, Header(stamp=stamp, frame_id=self.frame_id)))
        self.odom_pub.publish(self._odometry(stamp))
        self.status_pub.publish(self._status(stamp))

    def _odometry(self, stamp: Time) -> Odometry:
        pos, quat, lin, ang = frames.model_state_to_ros(self.sim.state)
        msg = Odometry()
        msg.header = Header(stamp=stamp, frame_id=self.frame_id)
        msg.child_frame_id = self.child_frame_id
        pose, twist = msg.pose.pose, msg.twist.twist
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in pos)
        (pose.orientation.x, pose.orientation.y, pose.orientation.z,
         pose.orientation.w) = (float(v) for v in quat)
        twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in lin)
        twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in ang)
        return msg

    def _status(self, stamp: Time) -> SimStatus:
        c = self.sim.counters
        return SimStatus(header=Header(stamp=stamp, frame_id=self.frame_id), step=c.steps,
                         clearance=float(self.sim.clearance), in_collision=bool(self.sim.in_collision),
                         collision_count=c.collisions, rejected_commands=c.rejected_commands,
                         clamped_commands=c.clamped_commands, lockstep_timeouts=self.sim_timeouts,
                         applied_thrust=[float(f) for f in self.sim.command])

    def _publish_map_cloud(self, spacing: float) -> None:
        pts = self.world.surface_points(spacing)
        self.map_pub.publish(xyz_to_cloud(pts, Header(stamp=self._stamp(), frame_id=self.frame_id)))
        self.get_logger().info(f'map_cloud: {len(pts)} points at {spacing} m spacing')


def main(args=None) -> None:
    run_node(QuadrotorSimNode, args)


if __name__ == '__main__':
    main()
