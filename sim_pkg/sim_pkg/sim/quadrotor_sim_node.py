"""ROS 2 node `quadrotor_sim`: flies the Eq. (5) quadrotor in a world, publishes odometry, the
obstacle sensor cloud, the whole map once (unless ``publish_map`` is false), and a status with
true clearance and collisions.

Thin by design: the physics is ``simulator.QuadrotorSimulator``, the command policy
``command_gate``, the offboard-loss failsafe ``failsafe``, the geometry ``worlds`` (and its
``events``), the obstacle sensor ``sensors``, the parameters ``sim_params``, the fleet
``fleet``; a vehicle's topics and its sim_status are ``vehicle``, /diagnostics and markers
``sim_monitor``, who may command ``command_sources``. Topics are relative, so ``-r
__ns:=/drone1`` namespaces everything; with ``vehicles`` each vehicle has its topics under
``<name>/`` and they share ``/clock`` (in lockstep the fleet steps once every vehicle has
answered the step).
"""
from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from msgs_pkg.msg import RotorThrust
from core_pkg.lockstep import Action, StepRound
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.odometry import stamp_ns, time_msg
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.ros_io.point_cloud import xyz_to_cloud
from sim_pkg.sim.command_gate import ACCEPTED, FOREIGN, WRONG_FRAME
from sim_pkg.sim.command_sources import publishers
from sim_pkg.sim.fleet import nearest_vehicles, sensed_clouds, simulator_starts
from sim_pkg.sim.sensor_params import sensor_config, sensor_from_params
from sim_pkg.sim.sim_monitor import SimMonitor
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.vehicle import Vehicle
from sim_pkg.sim.worlds.events import WorldEvents, parse_world_events

GRAPH_PERIOD = 0.5      # wall seconds between checks of who publishes rotor_thrusts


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
        self.vehicles = [Vehicle(self, k, name, QuadrotorSimulator.of(p, self.world, at, yaw, k),
                                 self._on_command)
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
        self.monitor = SimMonitor(self, self.vehicles, self.round, p, self.lockstep)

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
        self.monitor.command(v, msg.header.stamp)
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
        source = self.params.values.command_source
        names, foreign = publishers([(i.node_name, i.node_namespace) for i in
                                     self.get_publishers_info_by_topic(v.command_sub.topic_name)],
                                    source)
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
            return time_msg(self.vehicles[0].sim.counters.steps * self.dt_ns)
        return self.get_clock().now().to_msg()

    def _publish_state(self) -> None:
        """A step: /clock, per vehicle its inputs then sim_status; the truth last (lockstep.md)."""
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
            v.status_pub.publish(v.status(
                Header(stamp=stamp, frame_id=self.params.values.frame_id), self.round,
                self.map_stamp, self.map_count, min(u.vehicle_distance for u in self.vehicles),
                late))
            self.monitor.outputs(v, stamp, odom)
        for v in self.vehicles:
            v.outputs.publish_truth(v.sim, stamp)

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
        self.monitor.cloud(v, pts, stamp)

    def _publish_map_cloud(self, spacing: float) -> None:
        """The whole map once, latched, on every vehicle's map_cloud (one message)."""
        pts = self.world.surface_points(spacing)
        frame_id = self.params.values.frame_id
        msg = xyz_to_cloud(pts, Header(stamp=self.stamp, frame_id=frame_id))
        for v in self.vehicles:
            v.map_pub.publish(msg)
        self.map_stamp, self.map_count = msg.header.stamp, 1
        self.get_logger().info(f'map_cloud: {len(pts)} points at {spacing} m spacing')
        self.monitor.map_markers(pts, self.stamp)

def main(args=None) -> None:
    run_node(QuadrotorSimNode, args)


if __name__ == '__main__':
    main()
