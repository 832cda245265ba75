"""ROS 2 node `hlt_planner`: plans collision-free any-angle paths with HLT* (or the flat
Lazy Theta* / A* baselines) on the inflated voxel map, from the vehicle to the goal.

Thin by design: the node converts messages (map frame = ENU), holds the parameters
(``planner_params``) and routes inputs; the replanning policy is ``replanner.Replanner`` (the map
``planner_map``), the goal checks and sources ``goals``, the messages ``planner_outputs``, the
FlyTo action ``fly_to_server.FlyToServer``, map_cloud ingestion ``map_ingestion.MapIngestion``.
With use_sim_time and ``lockstep_sync`` it feeds the Replanner in simulated-time order, one step
per ``sim_status`` (``core_pkg.lockstep.PlannerSync``; docs/lockstep.md), and acknowledges
every step on ``planner_status``, naming its newest path.

Managed (lifecycle) node: the parameters are declared and checked at construction (a bad one:
one [FATAL] line, exit 1); configure makes the Replanner, the topics, the ``fly_to`` action and
the ``compute_path_to_pose`` service (lockstep steps are processed from now on, acknowledged from
the first activation on); activate accepts goals; deactivate refuses new goals (steps are still
processed and acknowledged, a running FlyTo goes on); cleanup and shutdown drop them.
``autostart`` (default) configures and activates at start, so a plain ``ros2 run`` works.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from msgs_pkg.srv import ComputePathToPose
from nav_msgs.msg import Odometry
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from trajectory_msgs.msg import MultiDOFJointTrajectory

from msgs_pkg.msg import MpcStatus, SimStatus
from planner_pkg import planner_health
from planner_pkg.fly_to_server import FlyToServer
from planner_pkg.goals import GoalIntake, path_request
from planner_pkg.line_of_sight import BACKEND as LOS_BACKEND
from planner_pkg.map_ingestion import MapIngestion
from planner_pkg.outcome import Code, Outcome
from planner_pkg.planner_outputs import PlannerOutputs
from planner_pkg.planner_params import PlannerParameters
from planner_pkg.planner_steps import PlannerSteps
from planner_pkg.replanner import Replanner
from core_pkg.ros_io import diagnostics_msg
from core_pkg.health import Health
from core_pkg.lockstep import Step
from core_pkg.ros_io.managed import ManagedNode
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.odometry import read_odometry, stamp_ns
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.ros_io.point_cloud import read_cloud
from core_pkg.ros_io.step_msg import announcement


class HltPlannerNode(ManagedNode):
    """Parameters: planner_params.PlannerParameters (planner_pkg/README.md)."""

    qos_event_handlers = False      # the SingleThreadedExecutor's (main): none, a cost per wake-up

    def __init__(self) -> None:
        super().__init__('hlt_planner')
        self.params = NodeParameters(self, PlannerParameters, on_change=self._on_params)
        p = self.params.values
        self.frame_id = p.frame_id
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and p.lockstep_sync
        self.replanner: Optional[Replanner] = None       # made at configure
        self.active = False                              # accepting goals (lifecycle active)
        self.intake = GoalIntake(self.frame_id)
        self.health = Health(self.get_fully_qualified_name(), self.get_namespace(),
                             planner_health.LOCKSTEP_INPUTS if self.lockstep
                             else planner_health.INPUTS, planner_health.OUTPUTS)
        self.planner_health = planner_health.PlannerHealth()
        self.out = PlannerOutputs(self, self.frame_id, lambda: self.params.values, self._heard)
        self.ingestion = MapIngestion(self, self.frame_id, self._on_map_voxels)
        diagnostics_msg.publish_periodically(self, lambda: [self._health_report()])
        if p.autostart:
            self.autostart()

    # --- lifecycle ---------------------------------------------------------------------------
    def _configure(self) -> None:
        """The Replanner, the topics, the fly_to action and the compute_path_to_pose service."""
        p = self.params.values
        self.replanner = Replanner(p, log=self.get_logger().info)
        self.intake.configure()
        log = self.get_logger()
        self.steps = PlannerSteps(self._process, self.out.ack, lambda: self.ingestion.busy,
                                  log.warn, lambda text: log.warn(text, throttle_duration_sec=5.0))
        self.sync = self.steps.sync              # lockstep: inputs ordered by stamp
        self.feedback_ns = -1

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # lockstep: nothing of a step may be lost (the simulator publishes reliably; a planner
        # busy planning falls behind by many steps); real time: any publisher, latest wins
        sensor = (QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE) if self.lockstep
                  else qos_profile_sensor_data)
        self.out.configure(latched)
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
        unacknowledged = self.steps.activate()   # processed before the first activation
        goal = self.intake.parameter_goal(self.params.values)
        if goal is not None and self.lockstep and self.sync.done >= 0:
            # steps were processed while inactive: planned as part of the last one
            self._apply_goal(goal, self.sync.done)
            self._redo_step()
        else:
            if goal is not None:
                self._take_goal(0, goal)
            if unacknowledged:
                self.steps.ack(self.sync.done)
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
                self.out.status(Outcome(Code.INVALID_INPUT,
                                        'map_cloud in another frame or malformed; ignored'))
                continue
            added = self.replanner.add_map_voxels(batch)
            self.out.map_status(f'map_cloud: {batch.points} points, {added} new occupied '
                                'voxels')
            if not self.lockstep:
                self._run()
            elif self.sync.done >= 0 and self.replanner.goal is not None \
                    and self.replanner.path is None:
                # the goal waited for this map at the step processed last (a paused simulator
                # repeats that step and never steps on): plan as part of it
                self._redo_step()
        if self.lockstep and not self.ingestion.busy:
            self.steps.advance()

    def _on_obstacles(self, msg: PointCloud2) -> None:
        self._heard('obstacles', msg.header.stamp)
        pts = read_cloud(msg, self.frame_id, 'obstacles', self.get_logger())
        if pts is None:
            return
        if self.lockstep:
            self.sync.cloud(stamp_ns(msg.header.stamp), pts)
            self.steps.advance()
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
            self.steps.advance()
            return
        self.replanner.set_position(state.position)
        self.fly_to.remember(state.stamp_ns, state.position)
        self._run()
        now = self.get_clock().now().nanoseconds
        if now - self.feedback_ns >= 100_000_000:          # real time: feedback at 10 Hz
            self.feedback_ns = now
            self.fly_to.feedback()

    def _goal_of(self, msg: PoseStamped, topic: str) -> Optional[np.ndarray]:
        goal, refused = self.intake.take(msg, topic)
        if refused is not None:
            self.out.status(refused)
        return goal

    def _on_goal(self, msg: PoseStamped) -> None:
        if not self.active:
            self.get_logger().warn('goal_pose ignored: the planner is not active')
            return
        goal = self._goal_of(msg, 'goal_pose')
        if goal is not None:
            self.fly_to.preempt('replaced by a goal_pose')
            self.get_logger().info(f'goal {np.round(goal, 3).tolist()}')
            self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _on_active_goal(self, msg: PoseStamped) -> None:
        """A (re)started planner adopts the goal the controller flies to (active_goal)."""
        p = msg.pose.position
        self.fly_to.on_active_goal(np.array([p.x, p.y, p.z]), stamp_ns(msg.header.stamp))
        self.intake.controller = msg
        self._adopt_active_goal()

    def _adopt_active_goal(self) -> None:
        msg = self.intake.adoptable(self.active)
        goal = None if msg is None else self._goal_of(msg, 'active_goal')
        if goal is not None:
            self.get_logger().info(f"adopting the controller's active_goal "
                                   f'{np.round(goal, 3).tolist()}; planning from the odometry')
            self._take_goal(stamp_ns(msg.header.stamp), goal)

    def _take_goal(self, stamp: int, goal: np.ndarray) -> None:
        if self.lockstep:
            self.steps.goal(stamp, goal)
            return
        if not self._apply_goal(goal, None):
            return
        if self.replanner.position is None:
            self.get_logger().info('waiting for odometry to plan from')
        self._run()

    # --- lockstep ----------------------------------------------------------------------------
    def _process(self, step: Step) -> None:
        self.replanner.take_step_inputs(step.clouds, step.position)
        self.fly_to.remember(step.stamp, step.position)
        for _t, goal in step.goals:
            self._apply_goal(goal, step.stamp)
        self.fly_to.at_step(step.stamp)
        self._run(step.stamp)
        self.steps.ack(step.stamp)
        self.fly_to.feedback()

    def _redo_step(self) -> None:
        """Plan as part of the step processed last and acknowledge it again: a paused simulator
        repeats that step and never steps on (the goal parameter at activation, a goal that
        waited for the map)."""
        self._run(self.sync.done)
        self.steps.ack(self.sync.done)

    def _on_sim_status(self, msg: SimStatus) -> None:
        self._heard('sim_status', msg.header.stamp)
        self.steps.announced(announcement(msg))

    # --- outputs -----------------------------------------------------------------------------
    def _run(self, stamp: Optional[int] = None) -> None:
        for outcome in self.replanner.step():
            self.out.path(outcome, stamp)
            self.out.status(outcome, stamp)
            self.fly_to.on_outcome(outcome, stamp)

    # --- diagnostics (interface C) -----------------------------------------------------------
    def _heard(self, topic: str, stamp) -> None:
        self.health.heard(topic, stamp_ns(stamp), self.get_clock().now().nanoseconds)

    def _health_report(self):
        """In every lifecycle state; before configure (no Replanner) the map counts are 0."""
        r, out = self.replanner, self.out
        voxels, dropped = (r.occupied_voxels, r.dropped_points) if r is not None else (0, 0)
        return self.health.report(
            self.get_clock().now().nanoseconds,
            self.planner_health.checks(out.last_code, out.last_message, dropped),
            planner_health.PlannerHealth.values(out.last_code, out.last_message,
                                                voxels, dropped, out.path_count))

    # --- the planner as FlyToServer sees it (fly_to_server.PlannerPort) ---------------------
    @property
    def position(self) -> Optional[np.ndarray]:
        return self.replanner.position

    def check_goal(self, goal: np.ndarray) -> Optional[Outcome]:
        return self.replanner.check_goal(goal)

    def take_goal(self, stamp: int, goal: np.ndarray) -> None:
        self.intake.own = True
        self._take_goal(stamp, goal)

    def hold(self, stamp: Optional[int]) -> None:
        """Hover where the vehicle is: a path of that point (taken up like any path)."""
        outcome = self.replanner.hold()
        if outcome is not None:
            self.out.path(outcome, stamp)
            self.out.status(outcome, stamp)

    def report(self, outcome: Outcome) -> None:
        self.out.status(outcome)

    def _apply_goal(self, goal: np.ndarray, stamp: Optional[int]) -> bool:
        """Hand a goal to the Replanner (with the FlyTo goal's algorithm if it is that one)."""
        refused = self.replanner.set_goal(goal, self.fly_to.algorithm_for(goal))
        if refused is not None:
            self.out.status(refused, stamp)
            self.fly_to.on_outcome(refused, stamp)
        return refused is None

    # --- compute_path_to_pose -----------------------------------------------------------------
    def _on_compute_path(self, request, response):
        """Plan on the current map without flying (Nav2's compute_path_to_pose)."""
        start, goal, refused = path_request(request, self.frame_id, self.replanner.position)
        if not self.active:
            refused = Outcome(Code.INVALID_INPUT, 'the planner is not active')
        outcome = refused or self.replanner.plan_query(start, goal, request.planner_id or None)
        self.get_logger().info(f'compute_path_to_pose: {outcome.code.name}: {outcome.message}')
        return self.out.path_response(response, outcome)


def main(args: Optional[list] = None) -> None:
    # guard conditions (map ingestion), the fly_to action server and its coroutines: not in
    # rclpy 7.1's EventsExecutor
    run_node(HltPlannerNode, args, events=False)


if __name__ == '__main__':
    main()
