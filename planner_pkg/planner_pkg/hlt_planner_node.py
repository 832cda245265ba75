"""ROS 2 node `hlt_planner`: plans collision-free any-angle paths with HLT* (or the flat
Lazy Theta* / A* baselines) on the inflated voxel map, from the vehicle to the goal.

Thin by design: the map upkeep and the replanning policy are ``replanner.Replanner``; the node
converts messages (map frame = ENU), holds the parameters (``planner_params``) and publishes.
With use_sim_time and ``lockstep_sync`` it feeds the Replanner in simulated-time order, one step
per ``sim_status`` (``step_sync.StepSync``; the lockstep protocol of the top README), and
acknowledges every step on ``planner_status``.
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from msgs_pkg.msg import PlannerStatus, SimStatus
from planner_pkg import planner_health
from planner_pkg.cloud_voxels import VoxelBatch, points_batch, voxelize, xyz_layout
from planner_pkg.line_of_sight import BACKEND as LOS_BACKEND
from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import Code, Outcome, Replanner
from planner_pkg.step_sync import Step, StepSync
from sim_pkg.ros_io import diagnostics_msg, marker_geometry, markers
from sim_pkg.ros_io.health import PERIOD, Health
from sim_pkg.ros_io.node_main import run_node
from sim_pkg.ros_io.odometry import read_odometry, stamp_ns
from sim_pkg.ros_io.parameters import NodeParameters
from sim_pkg.ros_io.path_msg import path_from_points
from sim_pkg.ros_io.point_cloud import read_cloud


INFLATED_MARKER_VOXEL = 0.5     # m: the inflated map in ~/markers/paths, thinned to this voxel


class HltPlannerNode(Node):
    """Parameters: planner_params.PlannerParameters (planner_pkg/README.md)."""

    def __init__(self) -> None:
        super().__init__('hlt_planner')
        self.params = NodeParameters(self, PlannerParameters, on_change=self._on_params)
        p = self.params.values
        self.frame_id = p.frame_id
        self.replanner = Replanner(p, log=self.get_logger().info)
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and p.lockstep_sync
        self.path_count = 0
        self.last_code: Optional[Code] = None
        self.own_goal = False            # a goal_pose (or the goal parameter) was received
        self.sync = StepSync()                   # lockstep: inputs ordered by stamp
        self._init_map_ingestion()

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # lockstep: nothing of a step may be lost (the simulator publishes reliably; a planner
        # busy planning falls behind by many steps); real time: any publisher, latest wins
        sensor = (QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE) if self.lockstep
                  else qos_profile_sensor_data)
        self.path_pub = self.create_publisher(Path, 'planned_path', latched)
        # the last statuses stay readable for late subscribers (transient local)
        self.status_pub = self.create_publisher(PlannerStatus, 'planner_status', QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_subscription(PointCloud2, 'map_cloud', self._on_map_cloud, latched)
        self.create_subscription(PointCloud2, 'obstacles', self._on_obstacles, sensor)
        self.create_subscription(Odometry, 'odom', self._on_odom, sensor)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, qos_profile_sensor_data)
        self.create_subscription(PoseStamped, 'active_goal', self._on_active_goal, latched)
        if self.lockstep:
            self.create_subscription(SimStatus, 'sim_status', self._on_sim_status, sensor)
        self._setup_health()
        if p.use_goal_param:
            self.own_goal = True
            self._take_goal(0, np.asarray(p.goal, dtype=float))
        self.get_logger().info(
            f'{p.algorithm} at {p.resolution} m, d_safe {p.d_safe} m; map from map_cloud/'
            f"obstacles; {'lockstep (sim_status steps)' if self.lockstep else 'real time'}; "
            f'line of sight: {LOS_BACKEND}')

    # --- parameters --------------------------------------------------------------------------
    def _on_params(self, old: PlannerParameters, new: PlannerParameters, names: set) -> None:
        self.replanner.set_params(new)
        if not self.lockstep:
            self._run()

    # --- inputs ------------------------------------------------------------------------------
    def _on_map_cloud(self, msg: PointCloud2) -> None:
        self._heard('map_cloud', msg.header.stamp)
        self._map_jobs.append(self._map_worker.submit(self._map_voxels, msg,
                                                      self.params.values))
        self._map_jobs[-1].add_done_callback(lambda _job: self._map_ready.trigger())

    # --- map ingestion off the executor thread -------------------------------------------------
    def _init_map_ingestion(self) -> None:
        """map_cloud voxelisation runs in one worker thread (numpy releases the GIL), so goals,
        odometry and steps are handled meanwhile; results are applied on the executor thread in
        arrival order (guard condition). Lockstep: no step is processed while a map_cloud that
        arrived before it is in the worker, so a step's plan uses exactly the map_clouds
        received before the step was processed, as when they were ingested inline."""
        self._map_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='map_cloud')
        self._map_jobs: deque[Future] = deque()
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
        while self._map_jobs and self._map_jobs[0].done():
            try:
                batch = self._map_jobs.popleft().result()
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
        self._run()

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
        goal = self._goal_of(msg, 'goal_pose')
        if goal is not None:
            self.own_goal = True
            self.get_logger().info(f'goal {np.round(goal, 3).tolist()}')
            self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _on_active_goal(self, msg: PoseStamped) -> None:
        """A (re)started planner adopts the goal the controller flies to (active_goal)."""
        if self.own_goal:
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
        refused = self.replanner.set_goal(goal)
        if refused is not None:
            self._status(refused)
            return
        if self.replanner.position is None:
            self.get_logger().info('waiting for odometry to plan from')
        self._run()

    # --- lockstep ----------------------------------------------------------------------------
    def _on_sim_status(self, msg: SimStatus) -> None:
        self._heard('sim_status', msg.header.stamp)
        if stamp_ns(msg.header.stamp) == self.sync.done:
            self._ack(self.sync.done)      # a re-announced step: acknowledged again (recorders)
            return
        self.sync.status(stamp_ns(msg.header.stamp),
                         stamp_ns(msg.obstacles_stamp) if msg.obstacles_count else None)
        self._advance()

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
        for _t, goal in step.goals:
            refused = self.replanner.set_goal(goal)
            if refused is not None:
                self._status(refused, step.stamp)
        self._run(step.stamp)
        self._ack(step.stamp)

    def _ack(self, stamp: int) -> None:
        """The step acknowledgement: every input up to `stamp` is handled, its path published."""
        code = Code.NO_GOAL if self.last_code is None else self.last_code
        ack = PlannerStatus(header=self._header(stamp), step_ack=True,
                            algorithm=self.params.values.algorithm, path_count=self.path_count,
                            result=int(code), message='step processed')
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
            if outcome.waypoints is not None:
                self.path_pub.publish(path_from_points(outcome.waypoints, self._header(stamp)))
                self.path_count += 1
                self._path_published(outcome, self._header(stamp))
                timeout = self.params.values.ack_timeout
                if timeout > 0 and not self.path_pub.wait_for_all_acked(
                        Duration(nanoseconds=int(timeout * 1e9))):
                    self.get_logger().warn(f'planned_path not acknowledged by every reliable '
                                           f'subscriber within {timeout} s')
            self._status(outcome, stamp)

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
        r = self.replanner
        report = self.health.report(
            self.get_clock().now().nanoseconds,
            self.planner_health.checks(self.last_code, self.last_message, r.dropped_points),
            planner_health.PlannerHealth.values(self.last_code, self.last_message,
                                                r.occupied_voxels, r.dropped_points,
                                                self.path_count))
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


def main(args: Optional[list] = None) -> None:
    run_node(HltPlannerNode, args)


if __name__ == '__main__':
    main()
