"""ROS 2 node `hlt_planner`: plans collision-free any-angle paths with HLT* (or the flat
Lazy Theta* / A* baselines) on the inflated voxel map, from the vehicle to the goal.

Thin by design: the map upkeep and the replanning policy are ``replanner.Replanner``; the node
converts messages (map frame = ENU), holds the parameters (``planner_params``) and publishes.
With use_sim_time and ``lockstep_sync`` it feeds the Replanner in simulated-time order, one step
per ``sim_status`` (``core_pkg.lockstep.PlannerSync``; docs/lockstep.md), and acknowledges
every step on ``planner_status``, naming its newest path.

Managed (lifecycle) node: the parameters are declared and checked at construction (a bad one:
one [FATAL] line, exit 1); configure makes the Replanner, the topics, the ``fly_to`` action and
the ``compute_path_to_pose`` service; activate accepts goals; deactivate refuses new goals (steps
are still processed and acknowledged, a running FlyTo goes on); cleanup and shutdown drop them.
``autostart`` (default) configures and activates at start, so a plain ``ros2 run`` works.
FlyTo's state machine is ``flight.FlightTask``.
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import Future as Job, ThreadPoolExecutor
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, PoseStamped
from msgs_pkg.action import FlyTo
from msgs_pkg.srv import ComputePathToPose
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
from planner_pkg import planner_health
from planner_pkg.cloud_voxels import VoxelBatch, points_batch, voxelize, xyz_layout
from planner_pkg.flight import Ending, FlightTask, Result
from planner_pkg.line_of_sight import BACKEND as LOS_BACKEND
from planner_pkg.planner import ALGORITHMS
from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import Code, Outcome, Replanner
from core_pkg import marker_geometry
from core_pkg.ros_io import diagnostics_msg, markers
from core_pkg.health import PERIOD, Health
from core_pkg.lockstep import PlannerSync, Step
from core_pkg.ros_io.managed import ManagedNode
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.odometry import read_odometry, stamp_ns
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.ros_io.path_msg import path_from_points
from core_pkg.ros_io.point_cloud import read_cloud
from core_pkg.ros_io.step_msg import announcement
from core_pkg.ros_io.trajectory_msg import trajectory_points


INFLATED_MARKER_VOXEL = 0.5     # m: the inflated map in ~/markers/paths, thinned to this voxel


class HltPlannerNode(ManagedNode):
    """Parameters: planner_params.PlannerParameters (planner_pkg/README.md)."""

    def __init__(self) -> None:
        super().__init__('hlt_planner')
        self.params = NodeParameters(self, PlannerParameters, on_change=self._on_params)
        p = self.params.values
        self.frame_id = p.frame_id
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and p.lockstep_sync
        self.replanner: Optional[Replanner] = None       # made at configure
        self.active = False                              # accepting goals (lifecycle active)
        self.goal_param_taken = False
        self.managed: list = []                          # what configure made, cleanup drops
        # the last statuses stay readable for late subscribers (transient local); a plain
        # publisher: it reports in every lifecycle state
        self.status_pub = self.create_publisher(PlannerStatus, 'planner_status', QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.path_count = 0
        self.last_code: Optional[Code] = None
        self._init_map_ingestion()
        self._setup_health()
        if p.autostart:
            self.autostart()

    # --- lifecycle ---------------------------------------------------------------------------
    def _configure(self) -> None:
        """The Replanner, the topics, the fly_to action and the compute_path_to_pose service."""
        p = self.params.values
        self.replanner = Replanner(p, log=self.get_logger().info)
        self.path_count = 0
        self.path_stamp = Time()         # of the newest planned_path
        self.last_code: Optional[Code] = None
        self.own_goal = False            # a goal_pose (or the goal parameter) was received
        self.sync = PlannerSync()                # lockstep: inputs ordered by stamp
        self.flight: Optional[FlightTask] = None     # the FlyTo goal being served
        self.flight_handle = None
        self.flight_futures: dict = {}               # goal handle -> Future of its Ending
        self.positions: dict[int, np.ndarray] = {}   # recent odometry by stamp [ns]
        self.trajectory: Optional[tuple[np.ndarray, np.ndarray]] = None
        self.active_goal_msg: Optional[PoseStamped] = None
        self.feedback_ns = -1

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # lockstep: nothing of a step may be lost (the simulator publishes reliably; a planner
        # busy planning falls behind by many steps); real time: any publisher, latest wins
        sensor = (QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE) if self.lockstep
                  else qos_profile_sensor_data)
        self.path_pub = self.create_publisher(Path, 'planned_path', latched)
        subs = [(PointCloud2, 'map_cloud', self._on_map_cloud, latched),
                (PointCloud2, 'obstacles', self._on_obstacles, sensor),
                (Odometry, 'odom', self._on_odom, sensor),
                (PoseStamped, 'goal_pose', self._on_goal, qos_profile_sensor_data),
                (PoseStamped, 'active_goal', self._on_active_goal, latched),
                (MpcStatus, 'mpc_status', self._on_mpc_status,
                 QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)),
                (MultiDOFJointTrajectory, 'reference_trajectory', self._on_trajectory, latched)]
        if self.lockstep:
            subs.append((SimStatus, 'sim_status', self._on_sim_status, sensor))
        self.managed = [self.path_pub] + [self.create_subscription(*s) for s in subs]
        # its own reentrant group: a goal's coroutine waits (for its end, or for the
        # controller's answer on the cruise speed) without holding the default group, which
        # would stop every other callback of the node
        waiting = self.fly_group = ReentrantCallbackGroup()
        self.fly_server = ActionServer(
            self, FlyTo, 'fly_to', execute_callback=self._fly_execute,
            goal_callback=self._fly_goal, handle_accepted_callback=self._fly_accepted,
            cancel_callback=self._fly_cancel, callback_group=waiting)
        self.path_service = self.create_service(ComputePathToPose, 'compute_path_to_pose',
                                                self._on_compute_path)
        self.managed += [self.fly_server, self.path_service]
        # made now: discovered by the time a goal with a cruise_speed comes
        self.cruise_client = self.create_client(SetParameters,
                                                f'{p.controller}/set_parameters',
                                                callback_group=waiting)
        self.get_logger().info(
            f'{p.algorithm} at {p.resolution} m, d_safe {p.d_safe} m; map from map_cloud/'
            f"obstacles; {'lockstep (sim_status steps)' if self.lockstep else 'real time'}; "
            f'line of sight: {LOS_BACKEND}')

    def on_activate(self, state) -> TransitionCallbackReturn:
        self.active = True
        p = self.params.values
        if p.use_goal_param and not self.goal_param_taken:
            self.goal_param_taken = self.own_goal = True
            if self.lockstep and self.sync.done >= 0:
                # steps were processed while inactive (a paused simulator repeats the last
                # one): the goal is planned as part of that step, acknowledged again
                self._apply_goal(np.asarray(p.goal, dtype=float), self.sync.done)
                self._run(self.sync.done)
                self._ack(self.sync.done)
            else:
                self._take_goal(0, np.asarray(p.goal, dtype=float))
        self._adopt_active_goal()
        self.get_logger().info('active: accepting goals')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.active = False
        self.get_logger().info('inactive: goals are refused (steps are still acknowledged)')
        return TransitionCallbackReturn.SUCCESS

    def _drop(self) -> None:
        """Undo configure: end a running FlyTo goal, destroy the topics, action and service."""
        self.active = False
        if self.replanner is None:
            return
        if self.flight is not None and not self.flight.done:
            self._finish(self.flight.end(Result.PREEMPTED, 'the planner was cleaned up', None))
        for entity in self.managed:
            if isinstance(entity, ActionServer):
                entity.destroy()
            elif hasattr(entity, 'publish'):
                self.destroy_publisher(entity)
            elif hasattr(entity, 'srv_type'):
                self.destroy_service(entity)
            else:
                self.destroy_subscription(entity)
        if self.cruise_client is not None:
            self.destroy_client(self.cruise_client)
        self._map_jobs.clear()
        self.managed, self.replanner = [], None

    # --- parameters --------------------------------------------------------------------------
    def _on_params(self, old: PlannerParameters, new: PlannerParameters, names: set) -> None:
        if self.replanner is None:
            return                                      # taken at configure
        self.replanner.set_params(new)
        if not self.lockstep:
            self._run()

    # --- inputs ------------------------------------------------------------------------------
    def _on_map_cloud(self, msg: PointCloud2) -> None:
        self._heard('map_cloud', msg.header.stamp)
        job = self._map_worker.submit(self._map_voxels, msg, self.params.values)
        self._map_jobs.append((stamp_ns(msg.header.stamp), job))
        job.add_done_callback(lambda _job: self._map_ready.trigger())

    # --- map ingestion off the executor thread -------------------------------------------------
    def _init_map_ingestion(self) -> None:
        """map_cloud voxelisation runs in one worker thread (numpy releases the GIL), so goals,
        odometry and steps are handled meanwhile; results are applied on the executor thread in
        arrival order (guard condition). Lockstep: no step is processed while a map_cloud that
        arrived before it is in the worker, so a step's plan uses exactly the map_clouds
        received before the step was processed, as when they were ingested inline."""
        self._map_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='map_cloud')
        self._map_jobs: deque[tuple[int, Job]] = deque()   # (stamp [ns], voxelisation)
        self._map_ready = self.create_guard_condition(self._on_map_voxels)

    def _map_voxels(self, msg: PointCloud2, p: PlannerParameters) -> Optional[VoxelBatch]:
        """Worker thread: the voxels of a map_cloud (None: another frame or malformed). The
        float xyz layout is read in place (cloud_voxels), any other through read_cloud."""
        layout = None
        if msg.header.frame_id == self.frame_id:
            layout = xyz_layout([(f.name, f.offset, f.datatype, f.count) for f in msg.fields],
                                msg.point_step, msg.row_step, msg.width, msg.height,
                                msg.is_bigendian, len(msg.data))
        if layout is not None:
            return voxelize(msg.data, layout, p.resolution, p.max_extent)
        pts = read_cloud(msg, self.frame_id, 'map_cloud', self.get_logger())
        return None if pts is None else points_batch(pts, p.resolution, p.max_extent)

    def _on_map_voxels(self) -> None:
        """Executor thread: apply the finished map_clouds, in arrival order."""
        if self.replanner is None:        # cleaned up while the worker read them
            self._map_jobs.clear()
            return
        while self._map_jobs and self._map_jobs[0][1].done():
            stamp, job = self._map_jobs.popleft()
            self.sync.map(stamp)
            try:
                batch = job.result()
            except (ValueError, TypeError, MemoryError) as exc:    # a cloud that cannot be read
                self.get_logger().error(f'map_cloud could not be read: {exc}')
                batch = None
            if batch is None:
                self._status(Outcome(Code.INVALID_INPUT, 'map_cloud in another frame or '
                                                         'malformed; ignored'))
                continue
            self._map_ingested(self.replanner.add_map_voxels(batch), batch.points)
        if self.lockstep and not self._map_jobs:
            self._advance()

    def _map_ingested(self, added: int, points: int) -> None:
        self._map_status(f'map_cloud: {points} points, {added} new occupied voxels')
        if not self.lockstep:
            self._run()
        elif self.sync.done >= 0 and self.replanner.goal is not None \
                and self.replanner.path is None:
            # the goal waited for this map at the step processed last (a paused simulator
            # repeats that step and never steps on): plan as part of it, acknowledge it again
            self._run(self.sync.done)
            self._ack(self.sync.done)

    def _on_obstacles(self, msg: PointCloud2) -> None:
        self._heard('obstacles', msg.header.stamp)
        pts = read_cloud(msg, self.frame_id, 'obstacles', self.get_logger())
        if pts is None:
            return
        if self.lockstep:
            self.sync.cloud(stamp_ns(msg.header.stamp), pts)
            self._advance()
            return
        self.replanner.add_sensed_points(pts, self.replanner.position)
        self._run()

    def _on_odom(self, msg: Odometry) -> None:
        self._heard('odom', msg.header.stamp)
        state = read_odometry(msg, self.frame_id, self.get_logger())
        if state is None:
            return
        if self.lockstep:
            self.sync.odom(state.stamp_ns, state.position)
            self._advance()
            return
        self.replanner.set_position(state.position)
        self._remember(state.stamp_ns, state.position)
        self._run()
        now = self.get_clock().now().nanoseconds
        if now - self.feedback_ns >= 100_000_000:          # real time: feedback at 10 Hz
            self.feedback_ns = now
            self._feedback()

    def _goal_of(self, msg: PoseStamped, topic: str) -> Optional[np.ndarray]:
        p = msg.pose.position
        goal = np.array([p.x, p.y, p.z])
        if msg.header.frame_id != self.frame_id:
            self._status(Outcome(Code.INVALID_INPUT, f"{topic} in frame '{msg.header.frame_id}'"
                                                     f", expected '{self.frame_id}'"))
            return None
        if not np.all(np.isfinite(goal)):
            self._status(Outcome(Code.INVALID_INPUT,
                                 f'{topic} has non-finite coordinates {goal.tolist()}'))
            return None
        return goal

    def _on_goal(self, msg: PoseStamped) -> None:
        if not self.active:
            self.get_logger().warn('goal_pose ignored: the planner is not active')
            return
        goal = self._goal_of(msg, 'goal_pose')
        if goal is not None:
            self.own_goal = True
            if self.flight is not None and not self.flight.done:
                self._finish(self.flight.end(Result.PREEMPTED, 'replaced by a goal_pose',
                                             self.replanner.position))
            self.get_logger().info(f'goal {np.round(goal, 3).tolist()}')
            self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _on_active_goal(self, msg: PoseStamped) -> None:
        """A (re)started planner adopts the goal the controller flies to (active_goal)."""
        p = msg.pose.position
        if self.flight is not None:
            self.flight.on_active_goal(np.array([p.x, p.y, p.z]), stamp_ns(msg.header.stamp))
        self.active_goal_msg = msg
        self._adopt_active_goal()

    def _adopt_active_goal(self) -> None:
        msg = self.active_goal_msg
        if self.own_goal or not self.active or msg is None:
            return
        goal = self._goal_of(msg, 'active_goal')
        if goal is not None:
            self.own_goal = True
            self.get_logger().info(f"adopting the controller's active_goal "
                                   f'{np.round(goal, 3).tolist()}; planning from the odometry')
            self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _take_goal(self, stamp: int, goal: np.ndarray) -> None:
        if self.lockstep:
            ahead = (stamp - self.sync.done) * 1e-9
            if self.sync.done >= 0 and ahead > 10.0:
                self.get_logger().warn(f'goal stamped {ahead:.0f} s ahead of the simulation: '
                                       'applied when the simulation gets there (stamp goals '
                                       'with the sim clock, or zero for "now")')
            self.sync.goal(stamp, goal)
            self._advance()
            return
        if not self._apply_goal(goal, None):
            return
        if self.replanner.position is None:
            self.get_logger().info('waiting for odometry to plan from')
        self._run()

    # --- lockstep ----------------------------------------------------------------------------
    def _on_sim_status(self, msg: SimStatus) -> None:
        self._heard('sim_status', msg.header.stamp)
        step = announcement(msg)
        if not self.sync.status(step):
            if step.stamp == self.sync.done:
                self._ack(self.sync.done)  # a re-announced step: acknowledged again (recorders)
            return
        self._advance()
        if self.sync.waits_for_map(step):
            # a remapped or lost map_cloud would hold every step: say so (the NMPC goes on
            # without our acknowledgements after its sync_timeout)
            self.get_logger().warn(
                f'lockstep: steps wait for the map_cloud stamped {step.map} ns that sim_status '
                'names; none handled yet', throttle_duration_sec=5.0)

    def _advance(self) -> None:
        """Process every step whose inputs are all there, in simulated-time order."""
        if self._map_jobs:
            return                      # a map_cloud is being ingested: its steps wait for it
        for step in self.sync.ready():
            for stamp in step.skipped:
                self.get_logger().warn(f'lockstep: step at {stamp} ns lacks its odometry or '
                                       'cloud while a later one is complete; skipped')
            self._process(step)

    def _process(self, step: Step) -> None:
        for _t, points, origin in step.clouds:
            self.replanner.add_sensed_points(points, origin)
        self.replanner.set_position(step.position)
        self._remember(step.stamp, step.position)
        for _t, goal in step.goals:
            self._apply_goal(goal, step.stamp)
        if self.flight is not None and self.flight.cancel_requested and not self.flight.done:
            self._hold(step.stamp, Result.CANCELLED, 'cancelled')
        self._run(step.stamp)
        self._ack(step.stamp)
        self._feedback()

    def _ack(self, stamp: int) -> None:
        """The step acknowledgement: every input up to `stamp` is handled, its path published
        and named (path_stamp: a restarted controller holding the latched path knows it is it)."""
        code = Code.NO_GOAL if self.last_code is None else self.last_code
        ack = PlannerStatus(header=self._header(stamp), step_ack=True,
                            algorithm=self.params.values.algorithm, path_count=self.path_count,
                            result=int(code), message='step processed',
                            path_stamp=self.path_stamp)
        self.status_pub.publish(ack)
        self._heard('planner_status', ack.header.stamp)

    # --- outputs -----------------------------------------------------------------------------
    def _header(self, stamp: Optional[int]) -> Header:
        if stamp is None:
            return Header(stamp=self.get_clock().now().to_msg(), frame_id=self.frame_id)
        header = Header(frame_id=self.frame_id)
        header.stamp.sec, header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        return header

    def _run(self, stamp: Optional[int] = None) -> None:
        for outcome in self.replanner.step():
            self._publish_path(outcome, stamp)
            self._status(outcome, stamp)
            self._flight_outcome(outcome, stamp)

    def _publish_path(self, outcome: Outcome, stamp: Optional[int]) -> None:
        if outcome.waypoints is None:
            return
        header = self._header(stamp)
        self.path_pub.publish(path_from_points(outcome.waypoints, header))
        self.path_count += 1
        self.path_stamp = header.stamp
        self._path_published(outcome, self._header(stamp))
        timeout = self.params.values.ack_timeout
        if timeout > 0 and not self.path_pub.wait_for_all_acked(
                Duration(nanoseconds=int(timeout * 1e9))):
            self.get_logger().warn(f'planned_path not acknowledged by every reliable '
                                   f'subscriber within {timeout} s')

    def _map_status(self, text: str) -> None:
        """MAP_UPDATED: a map was taken in (not a result: last_code stays)."""
        self.get_logger().info(text)
        self.status_pub.publish(PlannerStatus(
            header=self._header(None), result=int(Code.MAP_UPDATED), message=text,
            algorithm=self.params.values.algorithm, path_count=self.path_count))

    def _status(self, outcome: Outcome, stamp: Optional[int] = None) -> None:
        if outcome.ok:
            self.get_logger().info(outcome.message)
        else:
            self.get_logger().warn(outcome.message)
        self.last_code = outcome.code
        msg = PlannerStatus(header=self._header(stamp), result=int(outcome.code),
                            message=outcome.message, algorithm=self.params.values.algorithm,
                            path_count=self.path_count, step_ack=False)
        r = outcome.result
        if r is not None:
            msg.planning_time_ms = 1e3 * float(r.planning_time)
            msg.expansions = int(r.expansions)
            msg.line_of_sight_checks = int(r.los_checks)
            msg.path_length = float(r.length)
            msg.waypoint_count = len(outcome.waypoints)
        self.status_pub.publish(msg)
        self.last_message = outcome.message
        self._heard('planner_status', msg.header.stamp)

    # --- diagnostics and markers (interfaces C and D) ----------------------------------------
    def _setup_health(self) -> None:
        inputs = planner_health.LOCKSTEP_INPUTS if self.lockstep else planner_health.INPUTS
        self.health = Health(self.get_fully_qualified_name(), self.get_namespace(), inputs,
                             planner_health.OUTPUTS)
        self.planner_health = planner_health.PlannerHealth()
        self.last_message = 'no goal yet'
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, diagnostics_msg.TOPIC,
                                                     diagnostics_msg.QOS)
        self.path_markers_pub = self.create_publisher(MarkerArray, '~/markers/paths',
                                                      markers.LATCHED)
        self.create_timer(PERIOD, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _heard(self, topic: str, stamp) -> None:
        self.health.heard(topic, stamp_ns(stamp), self.get_clock().now().nanoseconds)

    def _publish_diagnostics(self) -> None:
        """In every lifecycle state; before configure (no Replanner) the map counts are 0."""
        r = self.replanner
        voxels, dropped = (r.occupied_voxels, r.dropped_points) if r is not None else (0, 0)
        report = self.health.report(
            self.get_clock().now().nanoseconds,
            self.planner_health.checks(self.last_code, self.last_message, dropped),
            planner_health.PlannerHealth.values(self.last_code, self.last_message,
                                                voxels, dropped, self.path_count))
        self.diagnostics_pub.publish(diagnostics_msg.diagnostic_array([report]))

    def _path_published(self, outcome: Outcome, header: Header) -> None:
        """~/markers/paths: the planned path (line) and its waypoints (spheres); the inflated
        map it was checked on (its skin, thinned) when the outcome carries it."""
        self._heard('planned_path', header.stamp)
        pts = np.asarray(outcome.waypoints, dtype=float)
        out = [markers.line_strip(header, 'planned_path', pts, 0.08, marker_geometry.PLANNED),
               markers.sphere_list(header, 'waypoints', pts, 0.3, marker_geometry.PLANNED)]
        grid = outcome.grid
        if grid is not None:
            centres, voxel = marker_geometry.grid_skin(grid.occupied, grid.origin,
                                                       grid.resolution, INFLATED_MARKER_VOXEL)
            out.append(markers.cube_list(header, 'inflated_map', centres, voxel,
                                         marker_geometry.INFLATED))
        self.path_markers_pub.publish(markers.marker_array(out))


    # --- FlyTo (action fly_to) and compute_path_to_pose --------------------------------------
    def _apply_goal(self, goal: np.ndarray, stamp: Optional[int]) -> bool:
        """Hand a goal to the Replanner (with the FlyTo goal's algorithm if it is that one)."""
        algorithm = None
        if self.flight is not None and not self.flight.done and self.flight.goal_applied(goal):
            algorithm = self.flight.algorithm
        refused = self.replanner.set_goal(goal, algorithm)
        if refused is not None:
            self._status(refused, stamp)
            self._flight_outcome(refused, stamp)
        return refused is None

    def _remember(self, stamp: int, position: np.ndarray) -> None:
        """Odometry by stamp, so a controller status is judged at its own step."""
        self.positions[stamp] = position
        if len(self.positions) > 200:
            del self.positions[min(self.positions)]

    def _refusal(self, goal: FlyTo.Goal) -> Optional[Outcome]:
        """Why a FlyTo goal is refused at acceptance (None: accepted)."""
        if not self.active:
            return Outcome(Code.INVALID_INPUT, 'fly_to refused: the planner is not active')
        msg = goal.pose
        point = np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z])
        if msg.header.frame_id != self.frame_id:
            return Outcome(Code.INVALID_INPUT, f"fly_to goal in frame '{msg.header.frame_id}', "
                                               f"expected '{self.frame_id}'")
        refused = self.replanner.check_goal(point)
        if refused is not None:
            return Outcome(refused.code, f'fly_to refused: {refused.message}')
        if goal.planner_algorithm and goal.planner_algorithm not in ALGORITHMS:
            return Outcome(Code.INVALID_INPUT, f"fly_to planner_algorithm "
                                               f"'{goal.planner_algorithm}' is not one of "
                                               f"{', '.join(ALGORITHMS)}")
        if not (np.isfinite(goal.cruise_speed) and goal.cruise_speed >= 0.0):
            return Outcome(Code.INVALID_INPUT, f'fly_to cruise_speed {goal.cruise_speed} must be '
                                               ">= 0 (0: the controller's v_cruise)")
        return None

    async def _fly_goal(self, goal: FlyTo.Goal) -> GoalResponse:
        """Accept or reject at once with the reason (log and planner_status); a cruise_speed is
        set on the controller (its v_cruise, which checks it against v_max) before accepting."""
        refused = self._refusal(goal)
        if refused is None and goal.cruise_speed > 0.0:
            refused = await self._set_cruise_speed(goal.cruise_speed)
        if refused is not None:
            self._status(refused)
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _set_cruise_speed(self, speed: float) -> Optional[Outcome]:
        name = self.params.values.controller
        for _ in range(50):             # a controller that just started (or a loaded machine):
            # discovered within 5 s
            if self.cruise_client.service_is_ready():
                break
            await self._pause(0.1)
        if not self.cruise_client.service_is_ready():
            return Outcome(Code.INVALID_INPUT, f'fly_to cruise_speed: the controller {name} '
                                               'does not answer (set_parameters)')
        request = SetParameters.Request(
            parameters=[Parameter('v_cruise', value=float(speed)).to_parameter_msg()])
        answer = (await self.cruise_client.call_async(request)).results[0]
        if not answer.successful:
            return Outcome(Code.INVALID_INPUT, f'fly_to cruise_speed {speed} m/s refused by '
                                               f'{name}: {answer.reason}')
        return None

    async def _pause(self, seconds: float) -> None:
        """Wait without blocking the executor (a one-shot steady timer completes a Future)."""
        done = Future()

        def fire() -> None:
            timer.cancel()
            self.destroy_timer(timer)
            done.set_result(True)
        timer = self.create_timer(seconds, fire, callback_group=self.fly_group,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        await done

    def _fly_accepted(self, handle) -> None:
        """A new goal preempts the running one, then goes to the planner like a goal_pose."""
        if self.flight is not None and not self.flight.done:
            self._finish(self.flight.end(Result.PREEMPTED, 'replaced by a newer fly_to goal',
                                         self.replanner.position))
        msg = handle.request.pose
        goal = np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z])
        self.flight = FlightTask(goal, handle.request.planner_algorithm)
        self.flight_handle = handle
        self.flight_futures[id(handle)] = Future()
        self.own_goal = True
        self.get_logger().info(f'fly_to {np.round(goal, 3).tolist()}')
        handle.execute()
        self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _fly_cancel(self, handle) -> CancelResponse:
        """Cancel: hold where the vehicle is (lockstep: at the next step processed)."""
        if handle is not self.flight_handle or self.flight is None or self.flight.done:
            return CancelResponse.REJECT
        self.flight.cancel_requested = True
        if not self.lockstep:
            self._hold(None, Result.CANCELLED, 'cancelled')
        return CancelResponse.ACCEPT

    async def _fly_execute(self, handle) -> FlyTo.Result:
        """Waits (without blocking the executor) for the goal's Ending."""
        ending: Ending = await self.flight_futures[id(handle)]
        del self.flight_futures[id(handle)]
        if ending.code == Result.REACHED:
            handle.succeed()
        elif ending.code == Result.CANCELLED and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return FlyTo.Result(code=int(ending.code), message=ending.message,
                            position_error=ending.position_error)

    def _finish(self, ending: Optional[Ending]) -> None:
        if ending is None or self.flight_handle is None:
            return
        self.get_logger().info(f'fly_to ended: {ending.code.name} ({ending.message}), '
                               f'{ending.position_error:.2f} m from the goal')
        future = self.flight_futures.get(id(self.flight_handle))
        if future is not None and not future.done():
            future.set_result(ending)

    def _hold(self, stamp: Optional[int], code: Result, message: str) -> None:
        """End the FlyTo goal with `code` and hover where the vehicle is (a path of that point:
        the controller takes it up like any path, in lockstep at the next step)."""
        outcome = self.replanner.hold()
        if outcome is not None:
            self._publish_path(outcome, stamp)
            self._status(outcome, stamp)
        self._finish(self.flight.end(code, message, self.replanner.position))

    def _flight_outcome(self, outcome: Outcome, stamp: Optional[int]) -> None:
        if self.flight is None or self.flight.done:
            return
        ending = self.flight.on_outcome(outcome.code, outcome.message, outcome.waypoints,
                                        self.replanner.position)
        if ending is not None:
            self.flight.ending = None
            self._hold(stamp, ending.code, ending.message)     # no path: hover, not the old one

    def _on_mpc_status(self, msg: MpcStatus) -> None:
        if self.flight is None or self.flight.done:
            return
        stamp = stamp_ns(msg.header.stamp)
        position = self.positions.get(stamp, self.replanner.position)
        ending = self.flight.on_controller(msg.status, msg.message, stamp, position)
        if ending is None:
            return
        if ending.code == Result.FAILSAFE:
            self.flight.ending = None
            self._hold(None, ending.code, ending.message)
        else:
            self._finish(ending)

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        """The controller's timed reference: the time remaining in the feedback."""
        trajectory = trajectory_points(msg)
        if trajectory is not None:
            self.trajectory = trajectory

    def _feedback(self) -> None:
        if self.flight is None or self.flight.done or self.flight_handle is None:
            return
        position = self.replanner.position
        progress = self.flight.progress(position, self.trajectory)
        here = Point() if position is None else Point(x=float(position[0]),
                                                      y=float(position[1]),
                                                      z=float(position[2]))
        self.flight_handle.publish_feedback(FlyTo.Feedback(
            status=int(progress.phase), distance_remaining=progress.distance_remaining,
            estimated_time_remaining=progress.time_remaining, position=here))

    def _on_compute_path(self, request, response):
        """Plan on the current map without flying (Nav2's compute_path_to_pose)."""
        outcome = self._path_query(request)
        response.result, response.message = int(outcome.code), outcome.message
        response.path = Path(header=self._header(None))
        if outcome.waypoints is not None:
            response.path = path_from_points(outcome.waypoints, self._header(None))
            response.path_length = float(outcome.result.length)
            response.planning_time_ms = 1e3 * float(outcome.result.planning_time)
        self.get_logger().info(f'compute_path_to_pose: {outcome.code.name}: {outcome.message}')
        return response

    def _path_query(self, request) -> Outcome:
        if not self.active:
            return Outcome(Code.INVALID_INPUT, 'the planner is not active')
        poses = [(request.goal, 'goal')] + ([(request.start, 'start')] if request.use_start
                                            else [])
        for pose, what in poses:
            if pose.header.frame_id != self.frame_id:
                return Outcome(Code.INVALID_INPUT, f"{what} in frame '{pose.header.frame_id}', "
                                                   f"expected '{self.frame_id}'")
        if request.planner_id and request.planner_id not in ALGORITHMS:
            return Outcome(Code.INVALID_INPUT, f"planner_id '{request.planner_id}' is not one of "
                                               f"{', '.join(ALGORITHMS)}")
        start = self.replanner.position
        if request.use_start:
            p = request.start.pose.position
            start = np.array([p.x, p.y, p.z])
        if start is None:
            return Outcome(Code.START_INVALID, 'no odometry yet (set use_start)')
        p = request.goal.pose.position
        return self.replanner.plan_query(start, np.array([p.x, p.y, p.z]),
                                         request.planner_id or None)


def main(args: Optional[list] = None) -> None:
    # guard conditions (map ingestion), the fly_to action server and its coroutines: not in
    # rclpy 7.1's EventsExecutor
    run_node(HltPlannerNode, args, events=False)


if __name__ == '__main__':
    main()
