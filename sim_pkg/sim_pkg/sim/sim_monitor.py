"""What ``quadrotor_sim`` reports besides its step outputs (node side): /diagnostics, one
DiagnosticStatus per vehicle (named '<node>' for the default one, '<node>: <vehicle>' in a
fleet; the policy is ``sim_health``), and the markers: ~/markers/obstacles (the newest cloud of
each vehicle, ns 'obstacles' or '<vehicle>/obstacles', thinned, at most every MARKER_PERIOD of
wall time, while subscribed) and ~/markers/map (latched). Frame: map (ENU).
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from core_pkg import marker_geometry
from core_pkg.health import Health, Input, Report
from core_pkg.lockstep import StepRound
from core_pkg.ros_io import diagnostics_msg, markers
from core_pkg.ros_io.odometry import stamp_ns
from sim_pkg.sim.fleet import topic_prefix
from sim_pkg.sim.sim_health import SimCounters, SimHealth
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.vehicle import COMMAND_TOPIC, Vehicle

MARKER_PERIOD = 0.5     # wall seconds between two ~/markers/obstacles (the newest cloud)
MARKER_VOXEL = 0.5      # m: the marker clouds are thinned to one point per voxel


class SimMonitor:
    """The vehicles' health (inputs: rotor_thrusts, stale after lockstep_timeout in lockstep,
    command_timeout otherwise; outputs odom, sim_status, obstacles) and the markers."""

    def __init__(self, node, vehicles: list[Vehicle], round: StepRound, p: SimParameters,
                 lockstep: bool) -> None:
        self.node, self.vehicles, self.round, self.frame_id = node, vehicles, round, p.frame_id
        stale = p.lockstep_timeout if lockstep else p.command_timeout
        name = node.get_fully_qualified_name()
        self.health = [Health(f'{name}: {v.name}' if v.name else name, v.name or 'sim',
                              {COMMAND_TOPIC: Input(stale_after=stale)},
                              ['odom', 'sim_status', 'obstacles']) for v in vehicles]
        self.marker_clouds: list = [None] * len(vehicles)   # the newest clouds not yet drawn
        self.sim_health = SimHealth()
        diagnostics_msg.publish_periodically(node, self._reports)
        self.obstacle_markers_pub = node.create_publisher(MarkerArray, '~/markers/obstacles',
                                                          markers.QOS)
        self.map_markers_pub = node.create_publisher(MarkerArray, '~/markers/map',
                                                     markers.LATCHED)
        node.create_timer(MARKER_PERIOD, self._publish_obstacle_markers,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _now_ns(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def command(self, v: Vehicle, stamp: Time) -> None:
        self.health[v.index].heard(COMMAND_TOPIC, stamp_ns(stamp), self._now_ns())

    def cloud(self, v: Vehicle, pts: np.ndarray, stamp: Time) -> None:
        self.marker_clouds[v.index] = pts
        self.health[v.index].heard('obstacles', stamp_ns(stamp), self._now_ns())

    def outputs(self, v: Vehicle, stamp: Time, odom: bool) -> None:
        now, t = self._now_ns(), stamp_ns(stamp)
        if odom:
            self.health[v.index].heard('odom', t, now)
        self.health[v.index].heard('sim_status', t, now)

    def _reports(self) -> list[Report]:
        reports = []
        for v in self.vehicles:
            c, g = v.sim.counters, v.gate.counters
            counters = SimCounters(
                clearance=float(v.sim.clearance), in_collision=bool(v.sim.in_collision),
                collisions=c.collisions, rejected=c.rejected_commands + g.wrong_frame,
                foreign=g.foreign, ignored=g.ignored, command_lost=v.gate.lost,
                lockstep_holds=self.round.holds[v.index], steps=c.steps)
            reports.append(self.health[v.index].report(
                self._now_ns(), self.sim_health.checks(counters), SimHealth.values(counters)))
        return reports

    def _publish_obstacle_markers(self) -> None:
        if not self.obstacle_markers_pub.get_subscription_count():
            self.marker_clouds = [None] * len(self.vehicles)   # drawn for no one: not thinned
            return
        drawn = []
        for v in self.vehicles:
            if self.marker_clouds[v.index] is None:
                continue
            pts = marker_geometry.thin(self.marker_clouds[v.index], MARKER_VOXEL)[0]
            self.marker_clouds[v.index] = None
            header = Header(stamp=v.obstacles_stamp, frame_id=self.frame_id)
            drawn.append(markers.points(header, topic_prefix(v.name) + 'obstacles', pts, 0.15,
                                        marker_geometry.OBSTACLES))
        if drawn:
            self.obstacle_markers_pub.publish(markers.marker_array(drawn))

    def map_markers(self, pts: np.ndarray, stamp: Time) -> None:
        centres, voxel = marker_geometry.thin(pts, MARKER_VOXEL)
        self.map_markers_pub.publish(markers.marker_array([markers.cube_list(
            Header(stamp=stamp, frame_id=self.frame_id), 'map', centres, voxel,
            marker_geometry.MAP)]))
