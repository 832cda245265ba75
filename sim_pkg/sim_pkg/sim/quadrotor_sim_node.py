"""ROS 2 node `quadrotor_sim`: flies the Eq. (5) quadrotor in a world, publishes odometry, the
obstacle sensor cloud, the whole map once, and a status with true clearance and collisions.

Thin by design: the physics is ``simulator.QuadrotorSimulator``, the command policy
``command_gate``, the offboard-loss failsafe ``failsafe``, the geometry ``worlds``, the
parameters ``sim_params``. Topics are relative, so ``-r __ns:=/drone1`` namespaces everything.
"""
from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from msgs_pkg.msg import RotorThrust, SimStatus
from sim_pkg.model import frames
from sim_pkg.ros_io import diagnostics_msg, marker_geometry, markers
from sim_pkg.ros_io.health import PERIOD, Health, Input
from sim_pkg.ros_io.node_main import run_node
from sim_pkg.ros_io.odometry import odometry_msg, stamp_ns
from sim_pkg.ros_io.parameters import NodeParameters
from sim_pkg.ros_io.point_cloud import xyz_to_cloud
from sim_pkg.sim.command_gate import ACCEPTED, FOREIGN, WRONG_FRAME, CommandGate
from sim_pkg.sim.failsafe import Failsafe
from sim_pkg.sim.sim_health import SimCounters, SimHealth
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds import load_world

COMMAND_TOPIC = 'rotor_thrusts'
GRAPH_PERIOD = 0.5      # wall seconds between checks of who publishes rotor_thrusts
COMMAND_QUEUE = 100     # depth of the rotor_thrusts subscription
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'     # rmw's node name of an endpoint not yet attributed
MARKER_PERIOD = 0.5     # wall seconds between two ~/markers/obstacles (the newest cloud)
MARKER_VOXEL = 0.5      # m: the marker clouds are thinned to one point per voxel


def _time_msg(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _node_matches(source: str, name: str, namespace: str) -> bool:
    """command_source 'name' matches the node name in any namespace, '/ns/name' only there."""
    if '/' not in source:
        return source == name
    return source.rstrip('/') == (namespace.rstrip('/') + '/' + name)


def _node_label(name: str, namespace: str) -> str:
    """'/ns/name'; an endpoint whose node discovery has not named yet (rmw reports
    _NODE_NAME_UNKNOWN_) is refused as foreign until it is known."""
    if name == UNKNOWN_NODE:
        return 'a node not yet discovered'
    return f"{namespace.rstrip('/')}/{name}"


class QuadrotorSimNode(Node):
    """Parameters: ``sim_params.SimParameters`` (table in sim_pkg/README.md)."""

    def __init__(self) -> None:
        super().__init__('quadrotor_sim')
        self.params = NodeParameters(self, SimParameters, on_change=self._on_params)
        p = self.params.values
        self.lockstep = p.clock_mode == 'lockstep'
        self.world = load_world(p.world, resolution=p.world_resolution,
                                seed=p.seed if p.seed >= 0 else None)
        self.sim = QuadrotorSimulator(p.quadrotor(), self.world, self._initial_state(p), dt=p.dt,
                                      substeps=p.substeps, vehicle_radius=p.vehicle_radius,
                                      ground_is_obstacle=p.ground_is_obstacle)
        self.dt_ns = int(round(p.dt * 1e9))
        self.gate = CommandGate(p.command_timeout)
        self.failsafe = Failsafe(self.sim.params)
        self.pending = None              # lockstep, paused: the command answering this step
        self.received_command = False
        self.sim_timeouts = 0            # lockstep steps whose command came later than timeout
        self.sim_holds = 0               # lockstep steps advanced with the held command
        self.step_began = time.monotonic()   # wall time the current step was first published
        self.step_late = False
        self.stamp = self._stamp()
        self.obstacles_stamp = Time()
        self.obstacles_count = 0
        self.command_publishers: list[str] = []
        self.foreign_publishers: list[str] = []

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.odom_pub = self.create_publisher(Odometry, 'odom', reliable)
        self.status_pub = self.create_publisher(SimStatus, 'sim_status', reliable)
        self.cloud_pub = self.create_publisher(PointCloud2, 'obstacles', QoSProfile(
            depth=2, reliability=ReliabilityPolicy.RELIABLE))
        self.map_pub = self.create_publisher(PointCloud2, 'map_cloud', latched)
        self.clock_pub = (self.create_publisher(ClockMsg, '/clock', reliable)
                          if self.lockstep else None)
        # Best effort receives from both reliable and best-effort publishers; the deep queue
        # keeps the controller's command from being pushed out by a flood of other commands.
        self.command_sub = self.create_subscription(
            RotorThrust, COMMAND_TOPIC, self._on_command,
            QoSProfile(depth=COMMAND_QUEUE, reliability=ReliabilityPolicy.BEST_EFFORT))

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.waiting_since = time.monotonic()
        if not self.lockstep:
            self.create_timer(p.dt, self._real_time_step, clock=steady)
        self.create_timer(min(0.02, p.lockstep_timeout / 4.0), self._watchdog, clock=steady)
        self.create_timer(GRAPH_PERIOD, self._check_publishers, clock=steady)
        self._setup_health(p, steady)

        self._publish_map_cloud(p.map_cloud_spacing)
        if self.sim.in_collision:
            self.get_logger().error(
                f'start (ENU) {np.round(self.sim.position_enu, 3).tolist()} is in collision: '
                f'clearance {self.sim.clearance:.3f} m < vehicle_radius {p.vehicle_radius} m '
                f"({'ground or ' if p.ground_is_obstacle else ''}obstacle)")
        self._publish_state()
        self.get_logger().info(
            f"world '{self.world.name}' ({len(self.world.obstacles)} obstacles), clock_mode "
            f'{p.clock_mode}, dt {p.dt} s x {p.substeps} RK4 substeps, F_max '
            f'{self.sim.thrust_max:.4f} N, start (ENU) '
            f'{np.round(self.sim.position_enu, 3).tolist()}'
            + (', paused' if p.paused else ''))

    def _initial_state(self, p: SimParameters) -> np.ndarray:
        position = np.asarray(p.initial_position, dtype=float)
        if p.start_from_world and self.world.start is not None:
            position = np.asarray(self.world.start, dtype=float)
        return frames.ros_to_model_state(position, frames.enu_yaw_to_quaternion(p.initial_yaw),
                                         np.zeros(3), np.zeros(3))

    def _on_params(self, old: SimParameters, new: SimParameters, names: set) -> None:
        """Live changes; the others are read-only (refused by NodeParameters)."""
        if 'vehicle_radius' in names:
            self.sim.vehicle_radius = new.vehicle_radius
        if 'command_timeout' in names:
            self.gate.timeout = new.command_timeout
        if 'command_source' in names:
            self._check_publishers()
        if 'paused' in names and old.paused != new.paused:
            self.get_logger().info('paused' if new.paused else 'running')
            self.waiting_since = time.monotonic()
            if not new.paused:
                self.gate.restart(time.monotonic())
                if self.lockstep and self.pending is not None:
                    self.sim.command, self.pending = self.pending, None
                    self._advance()

    # --- commands and stepping -------------------------------------------------------------
    def _on_command(self, msg: RotorThrust) -> None:
        self.health.heard(COMMAND_TOPIC, stamp_ns(msg.header.stamp), self._now_ns())
        if self.count_publishers(self.command_sub.topic_name) != len(self.command_publishers):
            self._check_publishers()
        step_stamp = stamp_ns(self.stamp) if self.lockstep else None
        verdict = self.gate.check(msg.header.frame_id, bool(self.foreign_publishers),
                                  stamp_ns(msg.header.stamp), step_stamp)
        if verdict != ACCEPTED:
            self._log_refused(verdict, msg)
            return
        thrust = self.sim.validate(msg.thrust)
        if thrust is None:
            self.get_logger().warn(
                f'rejected non-finite rotor_thrusts {list(msg.thrust)}; holding '
                f'{np.round(self.sim.command, 4).tolist()} '
                f'({self.sim.counters.rejected_commands} rejected so far)',
                throttle_duration_sec=2.0)
            return
        self.received_command = True
        if self.gate.heard(time.monotonic()):
            self.get_logger().info(f'rotor_thrusts back at t = {self.sim.time:.2f} s; failsafe '
                                   'off')
        if self.lockstep and self.params.values.paused:
            self.pending = thrust          # applied at the first step after unpausing
            return
        self.sim.command = thrust
        if self.lockstep:
            self._advance()

    def _log_refused(self, verdict: str, msg: RotorThrust) -> None:
        c = self.gate.counters
        if verdict == FOREIGN:
            text = (f'refused rotor_thrusts: {", ".join(self.foreign_publishers)} publish(es) '
                    f"besides command_source '{self.params.values.command_source}' "
                    f'({c.foreign} refused so far)')
        elif verdict == WRONG_FRAME:
            text = (f"rejected rotor_thrusts in frame '{msg.header.frame_id}', expected "
                    f"'base_link' ({c.wrong_frame} so far)")
        else:
            text = (f'ignored rotor_thrusts stamped {stamp_ns(msg.header.stamp)} ns: the current '
                    f'step is stamped {stamp_ns(self.stamp)} ns ({c.ignored} ignored so far)')
        self.get_logger().warn(text, throttle_duration_sec=2.0)

    def _check_publishers(self) -> None:
        """Who publishes rotor_thrusts: warn about a second publisher and, with a
        command_source, name the foreign ones."""
        infos = self.get_publishers_info_by_topic(self.command_sub.topic_name)
        names = sorted(_node_label(i.node_name, i.node_namespace) for i in infos)
        source = self.params.values.command_source
        foreign = sorted(_node_label(i.node_name, i.node_namespace) for i in infos
                         if source and not _node_matches(source, i.node_name, i.node_namespace))
        if len(names) > 1 and names != self.command_publishers:
            self.get_logger().warn(f'{len(names)} publishers on rotor_thrusts: '
                                   f"{', '.join(names)}; any of them can command the rotors "
                                   "unless command_source names one")
        if foreign and foreign != self.foreign_publishers:
            self.get_logger().error(f"rotor_thrusts from {', '.join(foreign)}, not from "
                                    f"command_source '{source}': all commands refused while "
                                    'they publish')
        self.command_publishers, self.foreign_publishers = names, foreign

    def _watchdog(self) -> None:
        p = self.params.values
        waited = time.monotonic() - self.waiting_since
        if waited < p.lockstep_timeout:
            return
        if p.paused or (self.lockstep and not self.received_command
                        and p.lockstep_wait_first_command):
            if not p.paused:
                self.get_logger().info('lockstep: waiting for the first rotor_thrusts command',
                                       throttle_duration_sec=5.0)
            self._publish_state()   # same stamp, for subscribers that joined late
            return
        if not self.lockstep:
            return
        # the command of this step is late: say so (once per step, counted) and re-announce
        # the step; step on with the held command only after lockstep_give_up
        late = time.monotonic() - self.step_began
        if not self.step_late:
            self.step_late = True
            self.sim_timeouts += 1
        if p.lockstep_give_up > 0.0 and late >= p.lockstep_give_up:
            self.sim_holds += 1
            self.get_logger().warn(
                f'lockstep: no rotor_thrusts for {late:.2f} s at t = {self.sim.time:.2f} s; '
                f'holding the last command ({self.sim_holds} steps held so far)',
                throttle_duration_sec=2.0)
            self._advance()
            return
        self.get_logger().warn(
            f'lockstep: waiting {late:.2f} s for the rotor_thrusts of t = {self.sim.time:.2f} s '
            f'({self.sim_timeouts} late steps so far); re-announcing the step',
            throttle_duration_sec=2.0)
        self._publish_state()

    def _real_time_step(self) -> None:
        if self.params.values.paused:
            return
        was_lost = self.gate.lost
        if self.gate.update(time.monotonic()):
            if not was_lost:
                self.failsafe.engage(self.sim.state)
                self.get_logger().warn(
                    f'rotor_thrusts lost for more than {self.gate.timeout} s at t = '
                    f'{self.sim.time:.2f} s: failsafe (level, brake, hold altitude '
                    f'{self.sim.position_enu[2]:.2f} m)')
            self.sim.command = self.failsafe.thrust(self.sim.state)
        self._advance()

    def _advance(self) -> None:
        duration = self.params.values.duration
        if duration > 0.0 and self.sim.time >= duration - 1e-9:
            self.get_logger().info(f'duration {duration} s reached; shutting down')
            raise SystemExit(0)
        faults = self.sim.counters.integration_faults
        self.sim.step()
        if self.sim.counters.integration_faults > faults:
            self.get_logger().error('integration produced a non-finite state (attitude at the '
                                    'Euler singularity?); state held', throttle_duration_sec=2.0)
        self.stamp = self._stamp()
        self.step_began, self.step_late = time.monotonic(), False
        self._publish_state()

    # --- publishing --------------------------------------------------------------------------
    def _stamp(self) -> Time:
        if self.lockstep:
            return _time_msg(self.sim.counters.steps * self.dt_ns)
        return self.get_clock().now().to_msg()

    def _cloud_due(self) -> bool:
        p = self.params.values
        if p.obstacles_rate <= 0.0:
            return False
        every = max(1, int(round(1.0 / (p.obstacles_rate * p.dt))))
        return self.sim.counters.steps % every == 0

    def _publish_state(self) -> None:
        """One step's publications in the order of the end-of-step contract: /clock, obstacles
        (when due), odom, sim_status last."""
        self.waiting_since = time.monotonic()
        p = self.params.values
        stamp = self.stamp
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        if self._cloud_due():
            pts = self.world.points_within(self.sim.position_enu, p.r_det, p.obstacles_spacing)
            self.cloud_pub.publish(xyz_to_cloud(pts, Header(stamp=stamp, frame_id=p.frame_id)))
            if not self.obstacles_count or stamp_ns(stamp) != stamp_ns(self.obstacles_stamp):
                self.obstacles_count += 1          # not again for a re-announced step
            self.obstacles_stamp = stamp
            self._cloud_published(pts, stamp)
        self.odom_pub.publish(odometry_msg(self.sim.state, stamp, p.frame_id, p.child_frame_id))
        self.status_pub.publish(self._status(stamp))
        self._heard_outputs(stamp)

    def _status(self, stamp: Time) -> SimStatus:
        c, g = self.sim.counters, self.gate.counters
        return SimStatus(
            header=Header(stamp=stamp, frame_id=self.params.values.frame_id), step=c.steps,
            clearance=float(self.sim.clearance), in_collision=bool(self.sim.in_collision),
            collision_count=c.collisions, rejected_commands=c.rejected_commands + g.wrong_frame,
            clamped_commands=c.clamped_commands, ignored_commands=g.ignored,
            foreign_commands=g.foreign, command_publishers=len(self.command_publishers),
            command_lost=self.gate.lost, command_losses=g.losses,
            lockstep_timeouts=self.sim_timeouts, lockstep_holds=self.sim_holds,
            applied_thrust=[float(f) for f in self.sim.command],
            obstacles_stamp=self.obstacles_stamp, obstacles_count=self.obstacles_count)

    def _publish_map_cloud(self, spacing: float) -> None:
        pts = self.world.surface_points(spacing)
        frame_id = self.params.values.frame_id
        self.map_pub.publish(xyz_to_cloud(pts, Header(stamp=self.stamp, frame_id=frame_id)))
        self.get_logger().info(f'map_cloud: {len(pts)} points at {spacing} m spacing')
        self._publish_map_markers(pts)

    # --- diagnostics and markers (interfaces C and D) ----------------------------------------
    def _setup_health(self, p: SimParameters, steady: Clock) -> None:
        stale = p.lockstep_timeout if self.lockstep else p.command_timeout
        self.health = Health(self.get_fully_qualified_name(), 'sim',
                             {COMMAND_TOPIC: Input(stale_after=stale)},
                             ['odom', 'sim_status', 'obstacles'])
        self.sim_health = SimHealth()
        self.marker_cloud = None              # the newest obstacles cloud not yet drawn
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, diagnostics_msg.TOPIC,
                                                     diagnostics_msg.QOS)
        self.obstacle_markers_pub = self.create_publisher(MarkerArray, '~/markers/obstacles',
                                                          markers.QOS)
        self.map_markers_pub = self.create_publisher(MarkerArray, '~/markers/map',
                                                     markers.LATCHED)
        self.create_timer(PERIOD, self._publish_diagnostics, clock=steady)
        self.create_timer(MARKER_PERIOD, self._publish_obstacle_markers, clock=steady)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _cloud_published(self, pts: np.ndarray, stamp: Time) -> None:
        self.marker_cloud = pts
        self.health.heard('obstacles', stamp_ns(stamp), self._now_ns())

    def _heard_outputs(self, stamp: Time) -> None:
        now, t = self._now_ns(), stamp_ns(stamp)
        self.health.heard('odom', t, now)
        self.health.heard('sim_status', t, now)

    def _publish_diagnostics(self) -> None:
        c, g = self.sim.counters, self.gate.counters
        counters = SimCounters(
            clearance=float(self.sim.clearance), in_collision=bool(self.sim.in_collision),
            collisions=c.collisions, rejected=c.rejected_commands + g.wrong_frame,
            foreign=g.foreign, ignored=g.ignored, command_lost=self.gate.lost,
            lockstep_holds=self.sim_holds, steps=c.steps)
        report = self.health.report(self._now_ns(), self.sim_health.checks(counters),
                                    SimHealth.values(counters))
        self.diagnostics_pub.publish(diagnostics_msg.diagnostic_array([report]))

    def _publish_obstacle_markers(self) -> None:
        if self.marker_cloud is None:
            return
        pts, self.marker_cloud = marker_geometry.thin(self.marker_cloud, MARKER_VOXEL)[0], None
        header = Header(stamp=self.obstacles_stamp, frame_id=self.params.values.frame_id)
        self.obstacle_markers_pub.publish(markers.marker_array([markers.points(
            header, 'obstacles', pts, 0.15, marker_geometry.OBSTACLES)]))

    def _publish_map_markers(self, pts: np.ndarray) -> None:
        centres, voxel = marker_geometry.thin(pts, MARKER_VOXEL)
        header = Header(stamp=self.stamp, frame_id=self.params.values.frame_id)
        self.map_markers_pub.publish(markers.marker_array([markers.cube_list(
            header, 'map', centres, voxel, marker_geometry.MAP)]))


def main(args=None) -> None:
    run_node(QuadrotorSimNode, args)


if __name__ == '__main__':
    main()
