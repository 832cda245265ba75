"""One lockstep flight without DDS: the classes the nodes drive, in the nodes' step order.

Per simulated step k (stamp t_k = k dt), as docs/lockstep.md has it:

1. the simulator's step k, per vehicle: the obstacles cloud when due (``SimParameters.cloud_due``;
   the scan of its ``RangeSensor``: surface points, LiDAR or depth camera rays, cloud noise, and,
   in a fleet, the other vehicles: ``fleet.sensed_clouds``) with its sensor origin, the odometry
   (the simulator's odometry sensor: noise, bias, latency, rate and outage of the disturbance
   profile; the newest published is the one sim_status names) and the IMU reading, all as their
   receivers read them (``point_cloud.as_received``: float32 on the wire; ``odometry.state_of``
   and ``ImuSample.of_fields``: float64 fields); the latched map_cloud before step 0 (unless
   ``publish_map`` is false); the world events due; the plant is the simulator's own;
2. per vehicle the planner's step k (``Replanner.take_step_inputs``: the cloud from its sensor
   origin, then the named odometry's position; the goal at step 0 as the ``goal`` parameter is;
   ``Replanner.step``): a path of step k goes to that vehicle's NMPC;
3. per vehicle the NMPC's step k: the cloud into its ``ObstacleMemory`` (map_update rays: along
   the rays from the sensor origin), the path of step k-1 (it flies by the planner's ack of step
   k-1; at step 0 the path of step 0) smoothed from the named odometry
   (``ControlLoop.path_preparer``) and taken up (``take_up``), then ``ControlLoop.step_odometry``
   (the odometry-loss failsafe on the IMU when the named odometry is older than odom_timeout);
   the command as the simulator validates it (``validate``);
4. the fleet's round is complete: the world events of t_k+1 apply, every simulator steps with
   its command to t_k+1.

The planner of a fleet vehicle gets the cloud without the other vehicles (the nodes' remap of
``obstacles:=static_obstacles``), its NMPC the cloud with them. A re-join after an odometry jump
(ControlLoop.rejoin) is smoothed from the odometry of the jump step and taken up before the next
solve, as the NMPC node's worker does it. Frames: map (ENU), metres, seconds.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from mpc_pkg.control_loop import ControlLoop
from mpc_pkg.disturbance_estimator import ImuSample
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcStatus
from mpc_pkg.nmpc_params import NmpcParameters
from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import Outcome, Replanner
from core_pkg.lockstep import StepRound
from core_pkg.model import frames
from core_pkg import schema
from core_pkg.ros_io.odometry import OdometryState, state_of
from core_pkg.ros_io.point_cloud import as_received
from sim_pkg.sim.disturbance_params import imu_sensor, odometry_sensor
from sim_pkg.sim.fleet import nearest_vehicles, sensed_clouds, simulator_starts
from sim_pkg.sim.imu import ImuSensor
from sim_pkg.sim.odometry_noise import OdometrySensor
from sim_pkg.sim.sensor_params import sensor_from_params
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds.events import WorldEvents, parse_world_events

_CONTROLLERS: dict = {}      # (NmpcConfig, QuadrotorParams, vehicle) -> NmpcController


def controller(values: NmpcParameters, vehicle: int) -> NmpcController:
    """Vehicle `vehicle`'s NMPC of `values` (each vehicle its own: the warm start is state),
    built (or loaded from the compiled cache) once per process and reset for each flight: a
    flight starts cold, as a new node does."""
    key = (values.nmpc_config(), values.quadrotor(), vehicle)
    if key not in _CONTROLLERS:
        _CONTROLLERS[key] = NmpcController(*key[:2])
    nmpc = _CONTROLLERS[key]
    nmpc.reset()
    return nmpc


def _build(schema_class, values: dict):
    """The parameters a node given `values` holds (``schema.build_given``: a named profile's
    values apply, explicit ones win), refusing names the node does not have (a campaign asking
    for a parameter this simulator lacks, e.g. a sensor model, must not fly without it)."""
    unknown = set(values) - {name for name, _d, _s in schema.specs(schema_class)}
    if unknown:
        raise ValueError(f'{schema_class.__name__} has no parameter(s) {sorted(unknown)}')
    return schema.build_given(schema_class, values)


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle: name ('' alone, as the single-vehicle stack), start and goal [m, map] and
    the start heading [rad about map z]."""

    name: str
    start: tuple
    goal: tuple
    yaw: float = 0.0


@dataclass
class FlightSpec:
    """Everything a flight depends on; the flight is a pure function of it."""

    world: str                                      # built-in name, .yaml or .3dmap path
    vehicles: tuple                                 # VehicleSpec, one or more
    seed: int = -1                                  # world generator seed, -1: the file's
    duration: float = 60.0                          # simulated seconds at most
    sim: dict = field(default_factory=dict)         # SimParameters overrides
    planner: dict = field(default_factory=dict)     # PlannerParameters overrides
    nmpc: dict = field(default_factory=dict)        # NmpcParameters overrides

    def sim_parameters(self) -> SimParameters:
        vehicles = self.vehicles
        base = {'world': self.world, 'seed': int(self.seed), 'clock_mode': 'lockstep'}
        if len(vehicles) == 1 and not vehicles[0].name:
            base.update(start_from_world=False, initial_position=tuple(vehicles[0].start),
                        initial_yaw=float(vehicles[0].yaw))
        else:
            base.update(vehicles=tuple(v.name for v in vehicles),
                        vehicle_starts=tuple(float(c) for v in vehicles
                                             for c in (*v.start, v.yaw)))
        return _build(SimParameters, {**base, **self.sim})

    def planner_parameters(self, vehicle: VehicleSpec) -> PlannerParameters:
        return _build(PlannerParameters, {**self.planner, 'use_goal_param': True,
                                          'goal': tuple(float(c) for c in vehicle.goal)})

    def nmpc_parameters(self) -> NmpcParameters:
        return _build(NmpcParameters, {**self.nmpc, 'mode': 'path'})


@dataclass
class StepRecord:
    """What one vehicle did at one step (the nodes' messages of that step, as numbers)."""

    step: int
    position: np.ndarray            # odometry k [m, map]
    velocity: np.ndarray            # [m/s, map]
    thrust: np.ndarray              # rotor_thrusts k [N]
    status: int                     # MpcStatus
    reference: np.ndarray           # p_ref k [m, map]
    solve_ms: float
    clearance: float                # true clearance of state k [m]
    in_collision: bool
    vehicle_distance: float         # centre distance to the nearest other vehicle [m]


@dataclass
class PathRecord:
    """A planned_path (stamped with its step) and the planner's report of it."""

    step: int
    code: int
    message: str
    waypoints: Optional[np.ndarray]  # (n, 3) [m, map], None: a report without a path
    planning_ms: float = 0.0
    length: float = 0.0


@dataclass
class VehicleRun:
    spec: VehicleSpec
    sim: QuadrotorSimulator
    odometry: OdometrySensor                # the odometry as the estimator gives it
    imu: ImuSensor
    planner: Replanner
    loop: ControlLoop
    steps: list = field(default_factory=list)
    reports: list = field(default_factory=list)
    rejoin: Optional[tuple] = None          # (waypoints, position, velocity) to take up next
    odom: Optional[OdometryState] = None    # the newest odometry published (sim_status names)
    planned: Optional[np.ndarray] = None    # the path of the last step, flown from this one
    reached: bool = False                   # GOAL_REACHED at the last step


class FlightRunner:
    """Flies a FlightSpec (module docstring); ``run()`` returns the vehicles' records."""

    def __init__(self, spec: FlightSpec) -> None:
        self.spec = spec
        self.p = p = spec.sim_parameters()
        self.world = p.load_world()
        self.events = WorldEvents(parse_world_events(p.world_events, self.world))
        self.events.apply_due(self.world, 0.0)
        self.sensor = sensor_from_params(p, p.ground_is_obstacle)
        self.dt_ns = int(round(p.dt * 1e9))
        values = spec.nmpc_parameters()
        starts = simulator_starts(p, self.world.start)
        self.vehicles: list[VehicleRun] = []
        for i, (vehicle, (_name, at, yaw)) in enumerate(zip(spec.vehicles, starts)):
            loop = ControlLoop(values, controller(values, i))
            sim = QuadrotorSimulator.of(p, self.world, at, yaw, i)
            self.vehicles.append(VehicleRun(vehicle, sim, odometry_sensor(p, i), imu_sensor(p, i),
                                            Replanner(spec.planner_parameters(vehicle)), loop))
        self.round = StepRound([v.spec.name for v in self.vehicles])
        self.fleet = len(self.vehicles) > 1 or bool(self.vehicles[0].spec.name)
        self.radius = self.vehicles[0].sim.params.arm_length + p.vehicle_margin
        self.wall = 0.0
        # the latched map_cloud, taken in by planner and NMPC before step 0
        known = (as_received(self.world.surface_points(p.map_cloud_spacing)) if p.publish_map
                 else None)
        for v in self.vehicles:
            if known is not None:
                v.planner.add_map_points(known)
                v.loop.obstacles.add_known(known)
            v.loop.rejoin = (lambda wp, pos, vel, v=v: setattr(v, 'rejoin', (wp, pos, vel)))

    def run(self, steps: Optional[int] = None) -> list[VehicleRun]:
        """Steps 0 .. duration / dt, until every vehicle is at its goal; with `steps`, exactly
        steps 0 .. steps - 1 (as many as a recording holds)."""
        last = int(round(self.spec.duration / self.p.dt)) if steps is None else steps - 1
        t0 = time.perf_counter()
        for k in range(last + 1):
            self.step(k)
            if steps is None and all(v.reached for v in self.vehicles):
                break
        self.wall = time.perf_counter() - t0
        return self.vehicles

    def step(self, k: int) -> None:
        """Step k of every vehicle, then the fleet steps to k + 1 (module docstring)."""
        p, stamp = self.p, k * self.dt_ns
        sims = [v.sim for v in self.vehicles]
        due = p.cloud_due(k)
        distance, _ = (nearest_vehicles([s.position_enu for s in sims]) if self.fleet
                       else ((float('inf'),), None))
        commands = []
        for i, v in enumerate(self.vehicles):
            scan = None
            if due:
                static, sensed, origin = sensed_clouds(self.sensor, self.world, sims, i, p,
                                                       self.radius, self.fleet)
                received = as_received(static)          # alone the two are one cloud
                scan = (received, received if sensed is static else as_received(sensed), origin)
            odom, imu = self._measure(v, k, stamp)
            path = self._plan(v, k, odom.position, scan)
            path, v.planned = (path, None) if k == 0 else (v.planned, path)
            commands.append(self._control(v, k, odom, imu, scan, path))
            self.round.answer(i)
            c = v.sim
            v.steps[-1].clearance, v.steps[-1].in_collision = float(c.clearance), c.in_collision
            v.steps[-1].vehicle_distance = float(distance[i])
        self.events.apply_due(self.world, (k + 1) * self.dt_ns * 1e-9)
        for v, command in zip(self.vehicles, commands):
            if command is not None:
                v.sim.command = command
            v.sim.step()
        self.round.next_step()

    @staticmethod
    def _measure(v: VehicleRun, k: int, stamp: int) -> tuple[OdometryState, Callable]:
        """The odometry sim_status k names (the newest the odometry sensor published: noise,
        bias, latency, rate and outage of the profile) and the IMU reading of step k (its
        seeded noise drawn every step, in order; the reading made, as the NMPC reads it, only
        when the odometry is lost), as the nodes read them."""
        measured = v.odometry.measure(k, v.sim.state, stamp)
        if measured is not None:
            z, z_stamp = measured
            v.odom = state_of(z_stamp, *frames.model_state_to_ros(z))
        if v.odom is None:
            raise ValueError(f'no odometry published by step {k} (odom_outage at the start?): '
                             'the lockstep nodes wait for one')
        draws, sim = v.imu.draw(k), v.sim

        def imu() -> Optional[ImuSample]:          # called within step k (state k)
            r = v.imu.reading(draws, sim.state, sim.specific_force)
            return ImuSample.of_fields(r.orientation, r.angular_velocity, r.linear_acceleration)
        return v.odom, imu

    @staticmethod
    def _plan(v: VehicleRun, k: int, position: np.ndarray,
              scan: Optional[tuple]) -> Optional[np.ndarray]:
        """The planner node's step k: its newest path of this step, or None."""
        clouds = [] if scan is None else [(k, scan[0], scan[2])]      # (step, points, origin)
        v.planner.take_step_inputs(clouds, position)
        outcomes: list[Outcome] = []
        if k == 0:
            refused = v.planner.set_goal(np.asarray(v.spec.goal, dtype=float))
            if refused is not None:
                outcomes.append(refused)
        outcomes += v.planner.step()
        path = None
        for o in outcomes:
            r = o.result
            v.reports.append(PathRecord(k, int(o.code), o.message, o.waypoints,
                                        1e3 * float(r.planning_time) if r is not None else 0.0,
                                        float(r.length) if r is not None else 0.0))
            if o.waypoints is not None:
                path = o.waypoints
        return path

    def _control(self, v: VehicleRun, k: int, odom: OdometryState, imu: Callable,
                 scan: Optional[tuple], path: Optional[np.ndarray]) -> Optional[np.ndarray]:
        """The NMPC node's step k; the command as the simulator takes it (None: refused)."""
        loop = v.loop
        if scan is not None:
            memory = loop.obstacles
            memory.add_sensed(scan[1], None if memory.map is None else scan[2])
        if v.rejoin is not None:
            waypoints, position, velocity = v.rejoin
            v.rejoin = None
            loop.take_up(loop.path_preparer(position, velocity)(waypoints))
        if path is not None:
            loop.take_up(loop.path_preparer(odom.position, odom.velocity)(path))
        out = loop.step_odometry(odom, k * self.dt_ns, imu)
        thrust = out.thrust                 # always finite (ControlLoop's safety layer)
        v.reached = out.status == NmpcStatus.GOAL_REACHED
        solve = float(out.result.solve_time_ms) if out.result is not None else 0.0
        v.steps.append(StepRecord(len(v.steps), odom.position, odom.velocity, thrust,
                                  int(out.status), np.asarray(out.reference_position), solve,
                                  0.0, False, float('inf')))
        return v.sim.validate(thrust)


def fly(spec: FlightSpec) -> FlightRunner:
    """Fly `spec` to its end (every vehicle at its goal, or the duration); the runner holds the
    records and the wall time."""
    runner = FlightRunner(spec)
    runner.run()
    return runner
