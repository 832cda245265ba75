"""ROS 2 node `quadrotor_sim`: flies the Eq. (5) quadrotor in a world, publishes odometry, the
obstacle sensor cloud, the whole map once (unless ``publish_map`` is false), and a status with
true clearance and collisions.

Thin by design: the physics is ``simulator.QuadrotorSimulator``, the command policy
``command_gate``, the offboard-loss failsafe ``failsafe``, the geometry ``worlds`` (and its
``events``), the obstacle sensor ``sensors``, the parameters ``sim_params``, the fleet
``fleet``. Topics are relative, so ``-r __ns:=/drone1`` namespaces everything; with
``vehicles`` each vehicle has its topics under ``<name>/`` and they share ``/clock`` (in
lockstep the fleet steps once every vehicle has answered the step).
"""
from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from msgs_pkg.msg import RotorThrust, SimStatus
from core_pkg import marker_geometry
from core_pkg.ros_io import diagnostics_msg, markers
from core_pkg.health import PERIOD, Health, Input
from core_pkg.lockstep import Action, StepRound
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.odometry import stamp_ns
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.ros_io.point_cloud import xyz_to_cloud
from sim_pkg.sim.command_gate import ACCEPTED, FOREIGN, WRONG_FRAME, CommandGate
from sim_pkg.sim.failsafe import Failsafe
from sim_pkg.sim.fleet import nearest_vehicles, sensed_clouds, simulator_starts, topic_prefix
from sim_pkg.sim.sim_health import SimCounters, SimHealth
from sim_pkg.sim.sensor_params import sensor_config, sensor_from_params
from sim_pkg.sim.sim_outputs import VehicleOutputs
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds.events import WorldEvents, parse_world_events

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


class Vehicle:
    """One simulated vehicle: its simulator, command gate, failsafe, counters and topics (under
    ``<name>/``, or today's names for the default vehicle '')."""

    def __init__(self, node: 'QuadrotorSimNode', index: int, name: str,
                 sim: QuadrotorSimulator) -> None:
        p = node.params.values
        self.index, self.name, self.sim = index, name, sim
        self.gate = CommandGate(p.command_timeout)
        self.failsafe = Failsafe(sim.params)
        self.pending = None              # lockstep: the command answering this step
        self.obstacles_stamp = Time()
        self.obstacles_count = 0
        self.sensor_origin = np.zeros(3)        # where the newest cloud was sensed from [m, map]
        self.command_publishers: list[str] = []
        self.foreign_publishers: list[str] = []
        self.vehicle_distance = float('inf')     # centre distance to the nearest other [m]
        self.nearest_vehicle = ''
        self.vehicle_collision = False
        self.vehicle_collisions = 0
        prefix = topic_prefix(name)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # latched: a (re)started consumer has the cloud sim_status names (docs/lockstep.md)
        cloud = QoSProfile(depth=2, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.outputs = VehicleOutputs(node, prefix, p, index)     # odom, imu, ground truth
        self.status_pub = node.create_publisher(SimStatus, prefix + 'sim_status', reliable)
        self.cloud_pub = node.create_publisher(PointCloud2, prefix + 'obstacles', cloud)
        # fleet: the cloud without the other vehicles, for the planner (its map keeps every
        # sensed voxel, so moving vehicles would leave trails in it)
        self.static_cloud_pub = (node.create_publisher(PointCloud2, prefix + 'static_obstacles',
                                                       cloud) if name else None)
        self.map_pub = node.create_publisher(PointCloud2, prefix + 'map_cloud', latched)
        # Best effort receives from both reliable and best-effort publishers; the deep queue
        # keeps the controller's command from being pushed out by a flood of other commands.
        self.command_sub = node.create_subscription(
            RotorThrust, prefix + COMMAND_TOPIC, lambda msg: node._on_command(self, msg),
            QoSProfile(depth=COMMAND_QUEUE, reliability=ReliabilityPolicy.BEST_EFFORT))

    @property
    def label(self) -> str:
        """The vehicle in log lines: '' for the default one, else 'drone1: '."""
        return f'{self.name}: ' if self.name else ''


class QuadrotorSimNode(Node):
    """Parameters: ``sim_params.SimParameters`` (table in sim_pkg/README.md)."""

    def __init__(self) -> None:
        super().__init__('quadrotor_sim')
        self.params = NodeParameters(self, SimParameters, on_change=self._on_params)
        p = self.params.values
        self.lockstep = p.clock_mode == 'lockstep'
        self.world = p.load_world()
        self.events = WorldEvents(parse_world_events(p.world_events, self.world))
        self._apply_world_events(0.0)
        self.sensor = sensor_from_params(p, p.ground_is_obstacle)
        self.dt_ns = int(round(p.dt * 1e9))
        self.vehicles = [Vehicle(self, k, name, QuadrotorSimulator.of(p, self.world, at, yaw, k))
                         for k, (name, at, yaw) in enumerate(simulator_starts(p, self.world.start))]
        self.round = StepRound([v.name for v in self.vehicles])
        self.step_began = time.monotonic()   # wall time the current step was first published
        self.stamp = self._stamp()
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.clock_pub = (self.create_publisher(ClockMsg, '/clock', reliable)
                          if self.lockstep else None)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.waiting_since = time.monotonic()
        if not self.lockstep:
            self.create_timer(p.dt, self._real_time_step, clock=steady)
        self.create_timer(min(0.02, p.lockstep_timeout / 4.0), self._watchdog, clock=steady)
        self.create_timer(GRAPH_PERIOD, self._check_publishers, clock=steady)
        self._setup_health(p, steady)

        self.map_stamp, self.map_count = Time(), 0     # named in every sim_status
        if p.publish_map:
            self._publish_map_cloud(p.map_cloud_spacing)
        self._update_fleet()
        for v in self.vehicles:
            if v.sim.in_collision:
                self.get_logger().error(
                    f'{v.label}start (ENU) {np.round(v.sim.position_enu, 3).tolist()} is in '
                    f'collision: clearance {v.sim.clearance:.3f} m < vehicle_radius '
                    f"{p.vehicle_radius} m ({'ground or ' if p.ground_is_obstacle else ''}"
                    'obstacle)')
            if v.vehicle_collision:
                self.get_logger().error(
                    f'{v.label}start is {v.vehicle_distance:.3f} m from {v.nearest_vehicle}: '
                    f'closer than 2 vehicle_radius = {2.0 * p.vehicle_radius} m')
        self._publish_state()
        starts = '; '.join(f'{v.label}{np.round(v.sim.position_enu, 3).tolist()}'
                           for v in self.vehicles)
        self.get_logger().info(
            f"world '{self.world.name}' ({len(self.world.obstacles)} obstacles), clock_mode "
            f'{p.clock_mode}, dt {p.dt} s x {p.substeps} RK4 substeps, F_max '
            f'{self.vehicles[0].sim.thrust_max:.4f} N, disturbance {p.disturbance}, start '
            f'(ENU) {starts}'
            + (', paused' if p.paused else ''))

    def _on_params(self, old: SimParameters, new: SimParameters, names: set) -> None:
        """Live changes; the others are read-only (refused by NodeParameters)."""
        for v in self.vehicles:
            if 'vehicle_radius' in names:
                v.sim.vehicle_radius = new.vehicle_radius
            if 'command_timeout' in names:
                v.gate.timeout = new.command_timeout
        if 'command_source' in names:
            self._check_publishers()
        if names & {'r_det', 'obstacles_spacing'}:
            self.sensor.config = sensor_config(new, new.ground_is_obstacle)
        if 'paused' in names and old.paused != new.paused:
            self.get_logger().info('paused' if new.paused else 'running')
            self.waiting_since = time.monotonic()
            if not new.paused:
                for v in self.vehicles:
                    v.gate.restart(time.monotonic())
                if self.lockstep and self.round.complete:
                    self._advance()

    # --- commands and stepping -------------------------------------------------------------
    def _on_command(self, v: Vehicle, msg: RotorThrust) -> None:
        v.health.heard(COMMAND_TOPIC, stamp_ns(msg.header.stamp), self._now_ns())
        if self.count_publishers(v.command_sub.topic_name) != len(v.command_publishers):
            self._check_vehicle_publishers(v)
        step_stamp = stamp_ns(self.stamp) if self.lockstep else None
        verdict = v.gate.check(msg.header.frame_id, bool(v.foreign_publishers),
                               stamp_ns(msg.header.stamp), step_stamp)
        if verdict != ACCEPTED:
            self._log_refused(v, verdict, msg)
            return
        thrust = v.sim.validate(msg.thrust)
        if thrust is None:
            self.get_logger().warn(
                f'{v.label}rejected non-finite rotor_thrusts {list(msg.thrust)}; holding '
                f'{np.round(v.sim.command, 4).tolist()} '
                f'({v.sim.counters.rejected_commands} rejected so far)',
                throttle_duration_sec=2.0)
            return
        if v.gate.heard(time.monotonic()):
            self.get_logger().info(f'{v.label}rotor_thrusts back at t = {v.sim.time:.2f} s; '
                                   'failsafe off')
        if not self.lockstep:
            v.sim.command = thrust
            return
        # the latest valid command answering this step drives it, once every vehicle has one
        # (while paused: at the first step after unpausing)
        v.pending = thrust
        if self.round.answer(v.index) and not self.params.values.paused:
            self._advance()

    def _log_refused(self, v: Vehicle, verdict: str, msg: RotorThrust) -> None:
        c = v.gate.counters
        if verdict == FOREIGN:
            text = (f'refused rotor_thrusts: {", ".join(v.foreign_publishers)} publish(es) '
                    f"besides command_source '{self.params.values.command_source}' "
                    f'({c.foreign} refused so far)')
        elif verdict == WRONG_FRAME:
            text = (f"rejected rotor_thrusts in frame '{msg.header.frame_id}', expected "
                    f"'base_link' ({c.wrong_frame} so far)")
        else:
            text = (f'ignored rotor_thrusts stamped {stamp_ns(msg.header.stamp)} ns: the current '
                    f'step is stamped {stamp_ns(self.stamp)} ns ({c.ignored} ignored so far)')
        self.get_logger().warn(v.label + text, throttle_duration_sec=2.0)

    def _check_publishers(self) -> None:
        for v in self.vehicles:
            self._check_vehicle_publishers(v)

    def _check_vehicle_publishers(self, v: Vehicle) -> None:
        """Who publishes the vehicle's rotor_thrusts: warn about a second publisher and, with a
        command_source, name the foreign ones."""
        infos = self.get_publishers_info_by_topic(v.command_sub.topic_name)
        names = sorted(_node_label(i.node_name, i.node_namespace) for i in infos)
        source = self.params.values.command_source
        foreign = sorted(_node_label(i.node_name, i.node_namespace) for i in infos
                         if source and not _node_matches(source, i.node_name, i.node_namespace))
        if len(names) > 1 and names != v.command_publishers:
            self.get_logger().warn(f'{v.label}{len(names)} publishers on rotor_thrusts: '
                                   f"{', '.join(names)}; any of them can command the rotors "
                                   "unless command_source names one")
        if foreign and foreign != v.foreign_publishers:
            self.get_logger().error(f"{v.label}rotor_thrusts from {', '.join(foreign)}, not from "
                                    f"command_source '{source}': all commands refused while "
                                    'they publish')
        v.command_publishers, v.foreign_publishers = names, foreign

    def _watchdog(self) -> None:
        """Paused (or before every vehicle's first command): announce the step again; lockstep
        with a late command: count it, announce again, after lockstep_give_up step with the
        held one (``core_pkg.lockstep.StepRound.watch``)."""
        p = self.params.values
        if not (self.lockstep or p.paused):
            return
        now = time.monotonic()
        action = self.round.watch(now, self.waiting_since, self.step_began, p.lockstep_timeout,
                                  p.lockstep_give_up, p.paused,
                                  self.lockstep and p.lockstep_wait_first_command)
        if action == Action.NONE:
            return
        if action == Action.REPEAT:
            silent = [self.vehicles[i].name for i in self.round.silent()]
            if not p.paused and self.lockstep:
                self.get_logger().info(
                    'lockstep: waiting for the first rotor_thrusts command'
                    + (f" of {', '.join(silent)}" if self.vehicles[0].name else ''),
                    throttle_duration_sec=5.0)
            self._publish_state()   # same stamp, for subscribers that joined late
            return
        late = now - self.step_began
        missing = self.round.missing()
        who = ''.join(f' of {self.vehicles[i].name}' for i in missing[:1]
                      if self.vehicles[i].name) + ''.join(
            f', {self.vehicles[i].name}' for i in missing[1:])
        if action == Action.GIVE_UP:
            self.get_logger().warn(
                f'lockstep: no rotor_thrusts{who} for {late:.2f} s at t = '
                f'{self._time():.2f} s; holding the last command '
                f'({self.round.holds[missing[0]]} steps held so far)', throttle_duration_sec=2.0)
            self._advance()
            return
        self.get_logger().warn(
            f'lockstep: waiting {late:.2f} s for the rotor_thrusts{who} of t = '
            f'{self._time():.2f} s ({self.round.timeouts[missing[0]]} late steps so far); '
            're-announcing the step', throttle_duration_sec=2.0)
        self._publish_state()

    def _real_time_step(self) -> None:
        if self.params.values.paused:
            return
        for v in self.vehicles:
            was_lost = v.gate.lost
            if v.gate.update(time.monotonic()):
                if not was_lost:
                    v.failsafe.engage(v.sim.state)
                    self.get_logger().warn(
                        f'{v.label}rotor_thrusts lost for more than {v.gate.timeout} s at t = '
                        f'{v.sim.time:.2f} s: failsafe (level, brake, hold altitude '
                        f'{v.sim.position_enu[2]:.2f} m)')
                v.sim.command = v.failsafe.thrust(v.sim.state)
        self._advance()

    def _advance(self) -> None:
        """Step every vehicle from t_k to t_k+1: in lockstep each with the command answering
        step k (or, after lockstep_give_up, its held one)."""
        duration = self.params.values.duration
        if duration > 0.0 and self._time() >= duration - 1e-9:
            self.get_logger().info(f'duration {duration} s reached; shutting down')
            raise SystemExit(0)
        self._apply_world_events((self.vehicles[0].sim.counters.steps + 1) * self.dt_ns * 1e-9)
        for v in self.vehicles:
            if v.pending is not None:
                v.sim.command, v.pending = v.pending, None
            faults = v.sim.counters.integration_faults
            v.sim.step()
            if v.sim.counters.integration_faults > faults:
                self.get_logger().error(f'{v.label}integration produced a non-finite state '
                                        '(attitude at the Euler singularity?); state held',
                                        throttle_duration_sec=2.0)
        self._update_fleet()
        self.round.next_step()
        self.stamp = self._stamp()
        self.step_began = time.monotonic()
        self._publish_state()

    def _apply_world_events(self, t: float) -> None:
        """Move the obstacles whose world event is due at simulated time t [s] (the step about
        to be reached), so its clearance, collisions and clouds see the moved world."""
        for e in self.events.apply_due(self.world, t):
            self.get_logger().info(f'world event at t = {t:.2f} s: obstacle {e.obstacle} moved '
                                   f'by {list(e.offset)} m')

    def _update_fleet(self) -> None:
        """Distances between the vehicles' centres; a collision below 2 vehicle_radius (two
        bodies of vehicle_radius touching), counted per vehicle like obstacle collisions."""
        if len(self.vehicles) < 2:
            return
        distance, nearest = nearest_vehicles([v.sim.position_enu for v in self.vehicles])
        limit = 2.0 * self.params.values.vehicle_radius
        for v, d, j in zip(self.vehicles, distance, nearest):
            v.vehicle_distance, v.nearest_vehicle = float(d), self.vehicles[j].name
            v.vehicle_collision = bool(d < limit)
            if v.vehicle_collision and v.sim.counters.steps > 0:
                v.vehicle_collisions += 1

    # --- publishing --------------------------------------------------------------------------
    def _time(self) -> float:
        """Simulated time [s] (every vehicle steps together)."""
        return self.vehicles[0].sim.time

    def _stamp(self) -> Time:
        if self.lockstep:
            return _time_msg(self.vehicles[0].sim.counters.steps * self.dt_ns)
        return self.get_clock().now().to_msg()

    def _publish_state(self) -> None:
        """One step's publications in the order of the end-of-step contract: /clock, then per
        vehicle obstacles (when due), odom (when due), imu, the ground truth, sim_status last."""
        self.waiting_since = time.monotonic()
        stamp = self.stamp
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        due = self.params.values.cloud_due(self.vehicles[0].sim.counters.steps)
        late = [v.name for v, is_late in zip(self.vehicles, self.round.late)
                if is_late and v.name]
        for v in self.vehicles:
            if due:
                self._publish_cloud(v, stamp)
            odom = v.outputs.publish(v.sim, stamp)
            v.status_pub.publish(self._status(v, stamp, late))
            self._heard_outputs(v, stamp, odom)

    def _publish_cloud(self, v: Vehicle, stamp: Time) -> None:
        """The vehicle's obstacles cloud: the world's surface points within r_det and, in a
        fleet, the other vehicles' bodies (``fleet.neighbour_points``); the world alone on
        static_obstacles."""
        p = self.params.values
        header = Header(stamp=stamp, frame_id=p.frame_id)
        static, pts, origin = sensed_clouds(
            self.sensor, self.world, [u.sim for u in self.vehicles], v.index, p,
            v.sim.params.arm_length + p.vehicle_margin, v.static_cloud_pub is not None)
        if v.static_cloud_pub is not None:
            v.static_cloud_pub.publish(xyz_to_cloud(static, header))
        v.cloud_pub.publish(xyz_to_cloud(pts, header))
        if not v.obstacles_count or stamp_ns(stamp) != stamp_ns(v.obstacles_stamp):
            v.obstacles_count += 1          # not again for a re-announced step
        v.obstacles_stamp = stamp
        v.sensor_origin = origin
        self._cloud_published(v, pts, stamp)

    def _status(self, v: Vehicle, stamp: Time, late: list[str]) -> SimStatus:
        c, g = v.sim.counters, v.gate.counters
        fleet = min(u.vehicle_distance for u in self.vehicles)
        return SimStatus(
            header=Header(stamp=stamp, frame_id=self.params.values.frame_id), step=c.steps,
            clearance=float(v.sim.clearance), in_collision=bool(v.sim.in_collision),
            collision_count=c.collisions, rejected_commands=c.rejected_commands + g.wrong_frame,
            clamped_commands=c.clamped_commands, ignored_commands=g.ignored,
            foreign_commands=g.foreign, command_publishers=len(v.command_publishers),
            command_lost=v.gate.lost, command_losses=g.losses,
            lockstep_timeouts=self.round.timeouts[v.index],
            lockstep_holds=self.round.holds[v.index],
            applied_thrust=[float(f) for f in v.sim.command],
            obstacles_stamp=v.obstacles_stamp, obstacles_count=v.obstacles_count,
            map_stamp=self.map_stamp, map_count=self.map_count,
            sensor_origin=Point(x=float(v.sensor_origin[0]), y=float(v.sensor_origin[1]),
                                z=float(v.sensor_origin[2])),
            odom_stamp=v.outputs.odom_stamp or Time(), odom_count=v.outputs.odom_count,
            imu_stamp=v.outputs.imu_stamp or Time(), imu_count=v.outputs.imu_count,
            vehicle=v.name, vehicle_distance=v.vehicle_distance,
            nearest_vehicle=v.nearest_vehicle, vehicle_collision=v.vehicle_collision,
            vehicle_collision_count=v.vehicle_collisions, fleet_min_distance=fleet,
            waiting_for=late)

    def _publish_map_cloud(self, spacing: float) -> None:
        """The whole map once, latched, on every vehicle's map_cloud (one message)."""
        pts = self.world.surface_points(spacing)
        frame_id = self.params.values.frame_id
        msg = xyz_to_cloud(pts, Header(stamp=self.stamp, frame_id=frame_id))
        for v in self.vehicles:
            v.map_pub.publish(msg)
        self.map_stamp, self.map_count = msg.header.stamp, 1
        self.get_logger().info(f'map_cloud: {len(pts)} points at {spacing} m spacing')
        self._publish_map_markers(pts)

    # --- diagnostics and markers (interfaces C and D) ----------------------------------------
    def _setup_health(self, p: SimParameters, steady: Clock) -> None:
        """One DiagnosticStatus per vehicle (named '<node>' for the default one, '<node>:
        <vehicle>' in a fleet); one obstacles marker per vehicle (ns 'obstacles' or
        '<vehicle>/obstacles') on ~/markers/obstacles."""
        stale = p.lockstep_timeout if self.lockstep else p.command_timeout
        node = self.get_fully_qualified_name()
        for v in self.vehicles:
            v.health = Health(f'{node}: {v.name}' if v.name else node, v.name or 'sim',
                              {COMMAND_TOPIC: Input(stale_after=stale)},
                              ['odom', 'sim_status', 'obstacles'])
            v.marker_cloud = None              # the newest obstacles cloud not yet drawn
        self.sim_health = SimHealth()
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

    def _cloud_published(self, v: Vehicle, pts: np.ndarray, stamp: Time) -> None:
        v.marker_cloud = pts
        v.health.heard('obstacles', stamp_ns(stamp), self._now_ns())

    def _heard_outputs(self, v: Vehicle, stamp: Time, odom: bool) -> None:
        now, t = self._now_ns(), stamp_ns(stamp)
        if odom:
            v.health.heard('odom', t, now)
        v.health.heard('sim_status', t, now)

    def _publish_diagnostics(self) -> None:
        reports = []
        for v in self.vehicles:
            c, g = v.sim.counters, v.gate.counters
            counters = SimCounters(
                clearance=float(v.sim.clearance), in_collision=bool(v.sim.in_collision),
                collisions=c.collisions, rejected=c.rejected_commands + g.wrong_frame,
                foreign=g.foreign, ignored=g.ignored, command_lost=v.gate.lost,
                lockstep_holds=self.round.holds[v.index], steps=c.steps)
            reports.append(v.health.report(self._now_ns(), self.sim_health.checks(counters),
                                           SimHealth.values(counters)))
        self.diagnostics_pub.publish(diagnostics_msg.diagnostic_array(reports))

    def _publish_obstacle_markers(self) -> None:
        drawn = []
        for v in self.vehicles:
            if v.marker_cloud is None:
                continue
            pts, v.marker_cloud = marker_geometry.thin(v.marker_cloud, MARKER_VOXEL)[0], None
            header = Header(stamp=v.obstacles_stamp, frame_id=self.params.values.frame_id)
            drawn.append(markers.points(header, topic_prefix(v.name) + 'obstacles', pts, 0.15,
                                        marker_geometry.OBSTACLES))
        if drawn:
            self.obstacle_markers_pub.publish(markers.marker_array(drawn))

    def _publish_map_markers(self, pts: np.ndarray) -> None:
        centres, voxel = marker_geometry.thin(pts, MARKER_VOXEL)
        header = Header(stamp=self.stamp, frame_id=self.params.values.frame_id)
        self.map_markers_pub.publish(markers.marker_array([markers.cube_list(
            header, 'map', centres, voxel, marker_geometry.MAP)]))


def main(args=None) -> None:
    run_node(QuadrotorSimNode, args)


if __name__ == '__main__':
    main()
