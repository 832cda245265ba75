"""One simulated vehicle of ``quadrotor_sim`` (node side): its simulator, command gate and
failsafe, its counters, and its topics under ``<name>/`` (the default vehicle '' has the plain
names): sim_status, obstacles (and, in a fleet, static_obstacles), map_cloud, rotor_thrusts and
``sim_outputs.VehicleOutputs``; ``status`` builds its SimStatus (the end-of-step marker that
names the step's inputs: docs/lockstep.md). Frames: map ENU, base_link FLU (REP-103).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from msgs_pkg.msg import RotorThrust, SimStatus
from core_pkg.lockstep import StepRound
from sim_pkg.sim.command_gate import CommandGate
from sim_pkg.sim.failsafe import Failsafe
from sim_pkg.sim.fleet import topic_prefix
from sim_pkg.sim.sim_outputs import VehicleOutputs
from sim_pkg.sim.simulator import QuadrotorSimulator

COMMAND_TOPIC = 'rotor_thrusts'
COMMAND_QUEUE = 100     # depth of the rotor_thrusts subscription


class Vehicle:
    """One vehicle; `on_command(vehicle, msg)` gets its rotor_thrusts."""

    def __init__(self, node, index: int, name: str, sim: QuadrotorSimulator,
                 on_command: Callable[['Vehicle', RotorThrust], None]) -> None:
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
            RotorThrust, prefix + COMMAND_TOPIC, lambda msg: on_command(self, msg),
            QoSProfile(depth=COMMAND_QUEUE, reliability=ReliabilityPolicy.BEST_EFFORT))

    @property
    def label(self) -> str:
        """The vehicle in log lines: '' for the default one, else 'drone1: '."""
        return f'{self.name}: ' if self.name else ''

    def status(self, header: Header, round: StepRound, map_stamp: Time, map_count: int,
               fleet_min_distance: float, late: list[str]) -> SimStatus:
        """This step's sim_status: clearance, collisions, command counts, the lockstep round's
        counts, and the inputs it names (the newest cloud, map, odom and imu published)."""
        c, g = self.sim.counters, self.gate.counters
        o = self.sensor_origin
        return SimStatus(
            header=header, step=c.steps,
            clearance=float(self.sim.clearance), in_collision=bool(self.sim.in_collision),
            collision_count=c.collisions, rejected_commands=c.rejected_commands + g.wrong_frame,
            clamped_commands=c.clamped_commands, ignored_commands=g.ignored,
            foreign_commands=g.foreign, command_publishers=len(self.command_publishers),
            command_lost=self.gate.lost, command_losses=g.losses,
            lockstep_timeouts=round.timeouts[self.index],
            lockstep_holds=round.holds[self.index],
            applied_thrust=[float(f) for f in self.sim.command],
            obstacles_stamp=self.obstacles_stamp, obstacles_count=self.obstacles_count,
            map_stamp=map_stamp, map_count=map_count,
            sensor_origin=Point(x=float(o[0]), y=float(o[1]), z=float(o[2])),
            odom_stamp=self.outputs.odom_stamp or Time(), odom_count=self.outputs.odom_count,
            imu_stamp=self.outputs.imu_stamp or Time(), imu_count=self.outputs.imu_count,
            vehicle=self.name, vehicle_distance=self.vehicle_distance,
            nearest_vehicle=self.nearest_vehicle, vehicle_collision=self.vehicle_collision,
            vehicle_collision_count=self.vehicle_collisions,
            fleet_min_distance=fleet_min_distance, waiting_for=late)
