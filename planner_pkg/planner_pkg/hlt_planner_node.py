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
The FlyTo action is the hosted component ``fly_to_server.FlyToServer``; map_cloud
ingestion runs in ``map_ingestion.MapIngestion``'s worker; goals are checked by ``goals``.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from msgs_pkg.srv import ComputePathToPose
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
from planner_pkg import planner_health
from planner_pkg.fly_to_server import FlyToServer
from planner_pkg.goals import algorithm_refusal, goal_point
from planner_pkg.line_of_sight import BACKEND as LOS_BACKEND
from planner_pkg.map_ingestion import MapIngestion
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
        # the last statuses stay readable for late subscribers (transient local); a plain
        # publisher: it reports in every lifecycle state
        self.status_pub = self.create_publisher(PlannerStatus, 'planner_status', QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.path_count = 0
        self.last_code: Optional[Code] = None
        self.ingestion = MapIngestion(self, self.frame_id, self._on_map_voxels)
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
        self.active_goal_msg: Optional[PoseStamped] = None
        self.feedback_ns = -1

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # lockstep: nothing of a step may be lost (the simulator publishes reliably; a planner
        # busy planning falls behind by many steps); real time: any publisher, latest wins
        sensor = (QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE) if self.lockstep
                  else qos_profile_sensor_data)
        self.path_pub = self.owned_publisher(Path, 'planned_path', latched)
        self.fly_to = FlyToServer(self, self, p.controller, self.lockstep)
        subs = [(PointCloud2, 'map_cloud', self._on_map_cloud, latched),
                (PointCloud2, 'obstacles', self._on_obstacles, sensor),
                (Odometry, 'odom', self._on_odom, sensor),
                (PoseStamped, 'goal_pose', self._on_goal, qos_profile_sensor_data),
                (PoseStamped, 'active_goal', self._on_active_goal, latched),
                (MpcStatus, 'mpc_status', self.fly_to.on_controller,
                 QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)),
                (MultiDOFJointTrajectory, 'reference_trajectory', self.fly_to.on_trajectory,
                 latched)]
        if self.lockstep:
            subs.append((SimStatus, 'sim_status', self._on_sim_status, sensor))
        for sub in subs:
            self.owned_subscription(*sub)
        self.owned_service(ComputePathToPose, 'compute_path_to_pose', self._on_compute_path)
        self.get_logger().info(
            f'{p.algorithm} at {p.resolution} m, d_safe {p.d_safe} m; map from map_cloud/'
            f'obstacles (map_update {p.map_update}, unknown space {p.unknown_space}); '
            f"{'lockstep (sim_status steps)' if self.lockstep else 'real time'}; "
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
        self.fly_to.preempt('the planner was cleaned up')
        self.release_owned()
        self.ingestion.clear()
        self.replanner = None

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
        self.ingestion.submit(msg, self.params.values)

    def _on_map_voxels(self) -> None:
        """Executor thread: apply the finished map_clouds, in arrival order."""
        if self.replanner is None:        # cleaned up while the worker read them
            self.ingestion.clear()
            return
        for stamp, batch, error in self.ingestion.finished():
            self.sync.map(stamp)
            if error:
                self.get_logger().error(error)
            if batch is None:
                self._status(Outcome(Code.INVALID_INPUT, 'map_cloud in another frame or '
                                                         'malformed; ignored'))
                continue
            self._map_ingested(self.replanner.add_map_voxels(batch), batch.points)
        if self.lockstep and not self.ingestion.busy:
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
        self.fly_to.remember(state.stamp_ns, state.position)
        self._run()
        now = self.get_clock().now().nanoseconds
        if now - self.feedback_ns >= 100_000_000:          # real time: feedback at 10 Hz
            self.feedback_ns = now
            self.fly_to.feedback()

    def _goal_of(self, msg: PoseStamped, topic: str) -> Optional[np.ndarray]:
        goal, refused = goal_point(msg, self.frame_id, topic)
        if refused is not None:
            self._status(refused)
        return goal

    def _on_goal(self, msg: PoseStamped) -> None:
        if not self.active:
            self.get_logger().warn('goal_pose ignored: the planner is not active')
            return
        goal = self._goal_of(msg, 'goal_pose')
        if goal is not None:
            self.own_goal = True
            self.fly_to.preempt('replaced by a goal_pose')
            self.get_logger().info(f'goal {np.round(goal, 3).tolist()}')
            self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _on_active_goal(self, msg: PoseStamped) -> None:
        """A (re)started planner adopts the goal the controller flies to (active_goal)."""
        p = msg.pose.position
        self.fly_to.on_active_goal(np.array([p.x, p.y, p.z]), stamp_ns(msg.header.stamp))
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
        if self.ingestion.busy:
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
        self.fly_to.remember(step.stamp, step.position)
        for _t, goal in step.goals:
            self._apply_goal(goal, step.stamp)
        self.fly_to.at_step(step.stamp)
        self._run(step.stamp)
        self._ack(step.stamp)
        self.fly_to.feedback()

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
            self.fly_to.on_outcome(outcome, stamp)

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


    # --- the planner as FlyToServer sees it (fly_to_server.PlannerPort) ---------------------
    @property
    def position(self) -> Optional[np.ndarray]:
        return self.replanner.position

    def check_goal(self, goal: np.ndarray) -> Optional[Outcome]:
        return self.replanner.check_goal(goal)

    def take_goal(self, stamp: int, goal: np.ndarray) -> None:
        self.own_goal = True
        self._take_goal(stamp, goal)

    def hold(self, stamp: Optional[int]) -> None:
        """Hover where the vehicle is: a path of that point (taken up like any path)."""
        outcome = self.replanner.hold()
        if outcome is not None:
            self._publish_path(outcome, stamp)
            self._status(outcome, stamp)

    def report(self, outcome: Outcome) -> None:
        self._status(outcome)

    def _apply_goal(self, goal: np.ndarray, stamp: Optional[int]) -> bool:
        """Hand a goal to the Replanner (with the FlyTo goal's algorithm if it is that one)."""
        refused = self.replanner.set_goal(goal, self.fly_to.algorithm_for(goal))
        if refused is not None:
            self._status(refused, stamp)
            self.fly_to.on_outcome(refused, stamp)
        return refused is None

    # --- compute_path_to_pose -----------------------------------------------------------------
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
        goal, refused = goal_point(request.goal, self.frame_id, 'goal')
        start = self.replanner.position
        if refused is None and request.use_start:
            start, refused = goal_point(request.start, self.frame_id, 'start')
        if refused is None:
            refused = algorithm_refusal(request.planner_id, 'planner_id')
        if refused is not None:
            return refused
        if start is None:
            return Outcome(Code.START_INVALID, 'no odometry yet (set use_start)')
        return self.replanner.plan_query(start, goal, request.planner_id or None)


def main(args: Optional[list] = None) -> None:
    # guard conditions (map ingestion), the fly_to action server and its coroutines: not in
    # rclpy 7.1's EventsExecutor
    run_node(HltPlannerNode, args, events=False)


if __name__ == '__main__':
    main()
