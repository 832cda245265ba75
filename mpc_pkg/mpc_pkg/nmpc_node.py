"""ROS 2 node `nmpc_controller`: tracks the smoothed planned path (or the paper's spiral) with the
NMPC and publishes the four rotor thrusts.

Thin by design: the step's policy is ``control_loop.ControlLoop`` (reference manager and
obstacle memory of ``tracking``, the NMPC, the safety layer); this node converts messages
(REP-103 map/ENU, base_link/FLU; ``core_pkg.ros_io``), holds the parameters
(``nmpc_params.NmpcParameters``) and decides when a step runs:

- real time (no use_sim_time): a timer every dt on the node clock, one solve per period on
  the latest odometry (a faster odometry does not run the reference faster);
- use_sim_time with lockstep_sync (docs/lockstep.md; ``core_pkg.lockstep.ControllerGate``):
  step k is solved once sim_status k, the odometry, cloud and map it names and (path mode)
  the planner's step_ack k and the path it names are in, and a path received is smoothed
  (from the odometry of the step it is flown from); bounded by sync_timeout (wall time); the
  command is stamped t_k. A re-announced step gets the same command again;
- use_sim_time without lockstep_sync: one solve per new odometry stamp (an odometry of an
  answered stamp gets the same command again).
Odometry older than odom_timeout (lockstep: t_k minus the named odom's stamp, on sim time;
real time: since it arrived) runs the control loop's odometry-loss failsafe
(ControlLoop.step_lost on the model and the latest IMU) for the step instead of the NMPC; the
disturbance estimate goes out on disturbance_estimate every step.
Long paths are smoothed in a worker thread: the control step never waits for it in real time.

Managed (lifecycle) node: parameters are declared and checked at construction (a bad one: one
[FATAL] line, exit 1); configure builds (or loads from the cache) the compiled NMPC and makes
the topics; activate starts the commands; deactivate hovers where the vehicle is (commands go
on, a path received meanwhile is kept for activation); cleanup / shutdown stop the commands.
``autostart`` (default) configures and activates at start. When a path is taken up, the timed
reference goes out as ``reference_trajectory`` (``trajectory.py``).
"""
from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3, Wrench, WrenchStamped
from msgs_pkg.msg import MpcStatus, PlannerStatus, RotorThrust, SimStatus
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, PointCloud2
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from mpc_pkg import nmpc_health
from mpc_pkg import nmpc_messages as messages
from mpc_pkg.control_loop import ControlLoop, StepOutput
from mpc_pkg.disturbance_estimator import ImuSample, body_torque_to_world
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_params import NmpcParameters
from mpc_pkg.path_cdr import PathFormatError, path_points, path_stamp
from mpc_pkg.tracking import PreparedPath
from core_pkg import marker_geometry
from core_pkg.model import frames
from core_pkg.model.state import EULER
from core_pkg.ros_io import diagnostics_msg, markers
from core_pkg.health import PERIOD, Health
from core_pkg.lockstep import ControllerGate, Verdict
from core_pkg.ros_io.managed import ManagedNode
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.odometry import OdometryState, read_odometry, stamp_ns
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.ros_io.path_msg import path_from_points
from core_pkg.ros_io.point_cloud import read_cloud
from core_pkg.ros_io.step_msg import ack, announcement


HORIZON_MARKER_PERIOD = 0.1   # wall seconds between two ~/markers/horizon (publish cost)


def imu_sample(msg: Imu) -> Optional[ImuSample]:
    """sensor_msgs/Imu (orientation of base_link in map ENU, rates and specific force in
    base_link FLU) in the model frames (``ImuSample.of_fields``: None when unusable)."""
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return ImuSample.of_fields(
        [o.x, o.y, o.z, o.w], [w.x, w.y, w.z], [a.x, a.y, a.z],
        msg.orientation_covariance[0] != -1.0 and msg.angular_velocity_covariance[0] != -1.0,
        msg.linear_acceleration_covariance[0] != -1.0)


class NmpcNode(ManagedNode):
    """Parameters: mpc_pkg/README.md (generated from NmpcParameters)."""

    def __init__(self) -> None:
        super().__init__('nmpc_controller')
        self.params = NodeParameters(self, NmpcParameters, on_change=self._on_params)
        v = self.params.values
        self.loop: Optional[ControlLoop] = None        # made at configure
        self.commanding = False     # rotor_thrusts go out (active, or holding after deactivate)
        self.active = False
        self.status_pub = self.create_publisher(       # a plain publisher: every state
            MpcStatus, 'mpc_status', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        # /diagnostics in every lifecycle state (configure sets these again)
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and v.lockstep_sync
        self.last_status: Optional[MpcStatus] = None
        self.gate = ControllerGate(expect_acks=v.mode == 'path', uses_imu=True)
        # map_update rays, lockstep: a cloud waits for the sim_status that names its origin
        self.pending_cloud: Optional[tuple] = None       # (stamp ns, points (N, 3))
        self.named_cloud: Optional[tuple] = None         # (stamp ns, sensor origin (3,) m)
        self._setup_health(v, Clock(clock_type=ClockType.STEADY_TIME))
        if v.autostart:
            self.autostart()

    # --- lifecycle -----------------------------------------------------------------------------
    def on_activate(self, state) -> TransitionCallbackReturn:
        """Commands start; a path kept while inactive (or the one left at deactivation) is
        re-joined from where the vehicle is."""
        self.active = self.commanding = True
        waiting, self.inactive_path = self.inactive_path, None
        resume = waiting or self.loop.reference.prepared
        if resume is not None and self.odom is not None:
            self._rejoin(resume.waypoints, self.odom.position, self.odom.velocity)
        self.get_logger().info('active: commanding')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Hover where the vehicle is (the NMPC holds that point; commands go on)."""
        self.active = False
        if self.odom is not None:
            self.loop.reference.hold(self.odom.position)
        self.get_logger().info('inactive: holding position')
        return TransitionCallbackReturn.SUCCESS

    def _drop(self) -> None:
        """Undo configure: no more commands, topics or timers."""
        self.active = self.commanding = False
        if self.loop is None:
            return
        self.release_owned()
        self.worker.shutdown(wait=False, cancel_futures=True)
        self.loop = None

    def _configure(self) -> None:
        """Build (or load) the NMPC, make the control loop, the topics and the timers."""
        v = self.params.values
        t0 = time.monotonic()
        nmpc = NmpcController(v.nmpc_config(), v.quadrotor())
        self.loop = ControlLoop(v, nmpc)
        self.frame_id = v.frame_id
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and v.lockstep_sync
        self.get_logger().info(
            f"NMPC ready in {time.monotonic() - t0:.1f} s "
            f"({'compiled' if nmpc.compiled else 'uncompiled'}"
            f"{', built now' if nmpc.compiled_now else ''}); mode {v.mode}, N = {v.horizon}, "
            f'dt = {v.dt} s, k = {v.n_obstacles} obstacle points, d_safe = {v.d_safe} m, '
            f"{'lockstep sync' if self.lockstep else 'control timer'}")
        self.odom: Optional[OdometryState] = None
        self.odom_received_ns: Optional[int] = None      # node clock at the last odometry
        self.solved_ns: Optional[int] = None              # stamp of the last answered step
        self.last_command = self.loop.hover.copy()
        self.last_status: Optional[MpcStatus] = None      # of the step answered last
        self.stale_reported = False
        self.waiting_reported = False
        # paths: the newest waiting one, the worker's job, counters for the planner's ack
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='smoothing')
        self.waiting_path: Optional[bytes] = None      # serialized planned_path
        self.waiting_rejoin: Optional[np.ndarray] = None   # waypoints to re-join after a jump
        self.loop.rejoin = self._rejoin
        self.job: Optional[Future] = None
        # lockstep: what the announced step names and what is in; path mode expects the
        # planner's acks from the start, so step 0 waits for one whatever arrives first
        self.gate = ControllerGate(expect_acks=v.mode == 'path', uses_imu=True)
        # map_update rays, lockstep: a cloud waits for the sim_status that names its origin
        self.pending_cloud: Optional[tuple] = None       # (stamp ns, points (N, 3))
        self.named_cloud: Optional[tuple] = None         # (stamp ns, sensor origin (3,) m)
        self.inactive_path: Optional[PreparedPath] = None   # taken up while inactive

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.thrust_pub = self.owned_publisher(RotorThrust, 'rotor_thrusts', reliable)
        self.reference_pub = self.owned_publisher(Path, 'reference_path', latched)
        self.predicted_pub = self.owned_publisher(Path, 'predicted_path', reliable)
        self.goal_pub = self.owned_publisher(PoseStamped, 'active_goal', latched)
        self.trajectory_pub = self.owned_publisher(MultiDOFJointTrajectory,
                                                   'reference_trajectory', latched)
        # lockstep: reliable and latched (the simulator's are), so a (re)started controller has
        # the cloud sim_status names, also one published steps before it started
        clouds = (QoSProfile(depth=2, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL) if self.lockstep
                  else qos_profile_sensor_data)
        self.owned_subscription(PointCloud2, 'obstacles', self._on_obstacles, clouds)
        self.owned_subscription(PointCloud2, 'map_cloud', self._on_map_cloud, latched)
        self.owned_subscription(Path, 'planned_path', self._on_path, latched, raw=True)
        self.owned_subscription(Odometry, 'odom', self._on_odom, qos_profile_sensor_data)
        self.owned_subscription(Imu, 'imu', self._on_imu, qos_profile_sensor_data)
        self.disturbance_pub = self.owned_publisher(WrenchStamped, 'disturbance_estimate',
                                                    reliable)
        self.imu: Optional[ImuSample] = None
        self.imu_ns: Optional[int] = None             # stamp of the newest imu received
        self.imu_received_ns: Optional[int] = None    # node clock when it came
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            # best effort: accepts reliable and best-effort publishers (a lost marker costs a
            # sync_timeout, counted)
            markers = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.owned_subscription(SimStatus, 'sim_status', self._on_sim_status, markers)
            self.owned_subscription(PlannerStatus, 'planner_status', self._on_planner_status,
                                    markers)
        elif not self.get_parameter('use_sim_time').value:
            self.owned_timer(v.dt, self._on_control_timer)
        self.owned_timer(0.01, self._poll, clock=steady)
        self.owned_timer(0.1, self._watchdog, clock=steady)

    # --- parameters ----------------------------------------------------------------------------
    def _on_params(self, old, new, names) -> None:
        if self.loop is not None:
            self.loop.set_values(new)

    # --- inputs --------------------------------------------------------------------------------
    def _on_obstacles(self, msg: PointCloud2) -> None:
        self._heard('obstacles', msg.header.stamp)
        pts = read_cloud(msg, self.frame_id, 'obstacles', self.get_logger())
        if pts is not None:
            stamp = stamp_ns(msg.header.stamp)
            if self.loop.obstacles.map is None:
                self.loop.obstacles.add_sensed(pts)
            elif not self.lockstep:             # rays from where the vehicle is now
                self.loop.obstacles.add_sensed(pts, None if self.odom is None
                                               else self.odom.position)
            else:                               # rays from the origin sim_status names
                self.pending_cloud = (stamp, pts)
                self._take_cloud()
            self.gate.obstacles(stamp)
            self._try_lockstep()

    def _take_cloud(self) -> None:
        """map_update rays, lockstep: integrate the cloud once the sim_status naming it (and
        its sensor_origin) is there, whichever of the two came first."""
        named = self.named_cloud
        if self.pending_cloud is not None and named is not None \
                and self.pending_cloud[0] == named[0]:
            self.loop.obstacles.add_sensed(self.pending_cloud[1], named[1])
            self.pending_cloud = None

    def _on_map_cloud(self, msg: PointCloud2) -> None:
        pts = read_cloud(msg, self.frame_id, 'map_cloud', self.get_logger())
        if pts is not None:
            self.loop.obstacles.add_known(pts)
        # handled, even when refused: a step waits for the map, not for a readable one
        self.gate.map_handled(stamp_ns(msg.header.stamp))
        self._try_lockstep()

    def _on_path(self, data: bytes) -> None:
        """planned_path arrives serialized (raw subscription): reading a long path is the
        worker's job (path_cdr): rclpy's deserialization of a long path holds the GIL."""
        self._heard('planned_path', None)
        if self.params.values.mode != 'path':
            return
        try:
            stamp = path_stamp(data)
        except PathFormatError:
            stamp = 0                        # the worker reports it; a step naming it times out
        self.gate.path_received(stamp)
        self.waiting_path = data             # a path waiting before is superseded
        self._start_job()

    def _rejoin(self, waypoints: np.ndarray, position, velocity) -> None:
        """ControlLoop after an odometry jump: re-join the path from the new estimate."""
        self.waiting_rejoin = waypoints
        self._start_job()

    def _start_job(self) -> None:
        """Read, check and smooth the waiting path in the worker (one at a time; needs a
        position: in lockstep the odometry of the step it is flown from, once that step's map and
        cloud are in the obstacle memory the smoothing reads). A re-join after a jump
        is smoothed the same way but is no planner path."""
        odom = self.gate.path_odom() if self.lockstep else self.odom
        if self.job is not None or odom is None:
            return
        if self.waiting_path is None and self.waiting_rejoin is None:
            return
        data, self.waiting_path = self.waiting_path, None
        if data is None:
            data, self.waiting_rejoin = self.waiting_rejoin, None
        else:
            self.waiting_rejoin = None     # a new planner path replaces the re-join
        prepare, frame_id = self.loop.path_preparer(odom.position, odom.velocity), self.frame_id

        def job() -> tuple[Optional[PreparedPath], str]:
            if isinstance(data, np.ndarray):
                frame, waypoints = frame_id, data
            else:
                try:
                    frame, waypoints = path_points(data)
                except PathFormatError as exc:
                    return None, f'planned_path unreadable ({exc}); ignored'
            if frame != frame_id:
                return None, f"planned_path in frame '{frame}', expected '{frame_id}'; ignored"
            if len(waypoints) == 0 or not np.all(np.isfinite(waypoints)):
                return None, (f'planned_path with {len(waypoints)} poses, or non-finite ones; '
                              'ignored (the current reference is kept)')
            return prepare(waypoints), ''
        self.job = self.worker.submit(job)

    def _finish_job(self) -> None:
        """Adopt a finished path (unless a newer one waits: that one is handled next)."""
        if self.job is None or not self.job.done():
            return
        job, self.job = self.job, None
        try:
            prepared, error = job.result()
        except Exception as exc:  # noqa: BLE001 - a bad path must not stop the controller
            prepared, error = None, f'smoothing the planned path failed: {exc}; ignored'
        if error:
            self.get_logger().error(error)
        if prepared is not None and self.waiting_path is None:
            self._adopt(prepared)
        self._start_job()

    def _adopt(self, prepared: PreparedPath) -> None:
        """Fly `prepared` from the next step on. With sim time, reference_path and active_goal
        are stamped with the last step answered before it (a replay feeds the path after that
        step's command and gets the same flight). Inactive: kept for activation."""
        if not self.active:
            self.inactive_path = prepared
            self.get_logger().info('new path kept: taken up at activation (inactive)')
            return
        hold = self.loop.take_up(prepared)
        stamp = (self._stamp_of(self.solved_ns) if self.solved_ns is not None and
                 self.get_parameter('use_sim_time').value else self._stamp())
        header = Header(stamp=stamp, frame_id=self.frame_id)
        yaw = self.loop.yaw_enu if self.loop.yaw_enu is not None else self.odom.yaw
        trajectory, reference, shown, goal = messages.taken_up(
            prepared, hold, yaw, self.params.values.dt, header)
        self.trajectory_pub.publish(trajectory)
        self.reference_pub.publish(reference)
        self._publish_reference_markers(shown, header)
        self.goal_pub.publish(goal)
        timed = prepared.timed
        self.get_logger().info(
            f'new path: {len(prepared.waypoints)} waypoints, smoothed {prepared.path.length:.2f}'
            f' m, {timed.duration:.1f} s at up to {self.loop.reference.limits.v_cruise} m/s '
            f'(smoothing {prepared.smoothing_ms:.0f} ms, in the worker)')

    def _on_sim_status(self, msg: SimStatus) -> None:
        self._heard('sim_status', msg.header.stamp)
        step = announcement(msg)
        if step.obstacles is not None and step.sensor_origin is not None:
            self.named_cloud = (step.obstacles, np.asarray(step.sensor_origin, dtype=float))
            self._take_cloud()
        if self.gate.announce(step):
            if self.commanding:
                # a re-announced step (a paused or waiting simulator): the same answer again,
                # so a subscriber that joined late (a recorder) has the step too
                self._publish_command(self.last_command, msg.header.stamp)
                if self.last_status is not None:
                    self.status_pub.publish(self.last_status)
            return
        self._start_job()
        self._try_lockstep()

    def _on_planner_status(self, msg: PlannerStatus) -> None:
        self._heard('planner_status', msg.header.stamp)
        if msg.step_ack:
            self.gate.acknowledged(ack(msg))
            self._try_lockstep()

    def _on_imu(self, msg: Imu) -> None:
        self._heard('imu', msg.header.stamp)
        sample = imu_sample(msg)
        if sample is None:
            self.get_logger().error('imu without a usable orientation and rates, or '
                                    'non-finite; ignored', throttle_duration_sec=2.0)
            return
        self.imu, self.imu_ns = sample, stamp_ns(msg.header.stamp)
        self.imu_received_ns = self.get_clock().now().nanoseconds
        if self.lockstep:
            self.gate.imu_received(self.imu_ns)
            self._try_lockstep()

    def _on_odom(self, msg: Odometry) -> None:
        self._heard('odom', msg.header.stamp)
        odom = read_odometry(msg, self.frame_id, self.get_logger())
        if odom is None:
            return
        sim_time = bool(self.get_parameter('use_sim_time').value)
        if (not self.lockstep and sim_time and self.commanding
                and odom.stamp_ns == self.solved_ns):
            # an answered stamp again: the same answer again (as a re-announced lockstep step)
            self._publish_command(self.last_command, msg.header.stamp)
            if self.last_status is not None:
                self.status_pub.publish(self.last_status)
            return
        self.odom = odom
        self.odom_received_ns = self.get_clock().now().nanoseconds
        if self.stale_reported:
            self.get_logger().info('odometry back')
        self.stale_reported = False
        if self.lockstep:
            self.gate.odom(odom.stamp_ns, odom)
            self._start_job()
            self._try_lockstep()
            return
        self._start_job()
        if sim_time and self.commanding:
            self._control(odom, odom.stamp_ns)

    # --- when a step runs --------------------------------------------------------------------
    def _on_control_timer(self) -> None:
        if not self.commanding or self.odom is None:
            return                                     # the watchdog reports it
        self._control(self.odom, None)

    def _smoothing(self) -> bool:
        """A path received is waiting or being smoothed (flown from the next step solved)."""
        return self.job is not None or self.waiting_path is not None \
            or self.waiting_rejoin is not None

    def _try_lockstep(self) -> None:
        if not self.lockstep or not self.commanding:
            return
        self._finish_job()
        self._start_job()                    # a path waiting for the step's map or cloud
        timeout = self.params.values.sync_timeout
        verdict, missing = self.gate.poll(time.monotonic(), timeout, self._smoothing())
        if verdict == Verdict.TIMEOUT:
            self.get_logger().warning(
                f'lockstep: step {self.gate.pending.stamp * 1e-9:.2f} s still lacks '
                f"{', '.join(missing)} after {timeout} s; solving with what is there "
                f'({self.gate.timeouts} sync timeouts)')
        if verdict in (Verdict.SOLVE, Verdict.TIMEOUT):
            self._control(self.gate.step_odom(newest=True), self.gate.pending.stamp)

    def _poll(self) -> None:
        """Worker results and lockstep timeouts (steady clock, never blocks)."""
        self._finish_job()
        self._try_lockstep()

    # --- control -----------------------------------------------------------------------------
    def _control(self, odom: OdometryState, step_ns: Optional[int]) -> None:
        """Solve from `odom`; the command answers the step stamped `step_ns` (None: real time,
        stamped now)."""
        self._finish_job()
        now_ns = step_ns if step_ns is not None else self.get_clock().now().nanoseconds
        age = None if self.lockstep else self._odom_age() if step_ns is None else 0.0
        out: StepOutput = self.loop.step_odometry(odom, now_ns,
                                                  self.imu if self._imu_fresh() else None, age)
        if self.loop.lost_target is not None and not self.stale_reported:
            self.get_logger().warning(f'{out.message}: STALE_INPUT, odometry-loss failsafe')
            self.stale_reported = True
        if self.lockstep:
            self.gate.solved()
        self.solved_ns = step_ns
        if out.event:
            self.get_logger().warning(out.event)
        stamp = self._stamp() if step_ns is None else self._stamp_of(step_ns)
        self._publish_command(out.thrust, stamp)
        estimate = self.loop.estimator.state
        position = (odom.position if out.result is not None or estimate is None
                    else frames.ned_to_enu(estimate[:3]))
        self.last_status = messages.step_status(
            Header(stamp=stamp, frame_id=self.frame_id), out, position,
            self.loop.obstacles.nearest_distance(position), self.gate.timeouts)
        self._publish_disturbance(Header(stamp=stamp, frame_id=self.frame_id))
        self.status_pub.publish(self.last_status)
        if out.predicted is not None:
            self.predicted_pub.publish(path_from_points(
                out.predicted, Header(stamp=stamp, frame_id=self.frame_id)))
        self._stepped(out, stamp)

    def _imu_fresh(self) -> bool:
        """An IMU sample of this step (lockstep: the gate waited for the one sim_status names)
        or, otherwise, one younger than odom_timeout on the node clock."""
        if self.imu is None:
            return False
        if self.lockstep:
            return True
        age = (self.get_clock().now().nanoseconds - self.imu_received_ns) * 1e-9
        return age < self.params.values.odom_timeout

    def _publish_disturbance(self, header: Header) -> None:
        """disturbance_estimate: the estimator's external force and torque, both in map ENU
        (the model's torque is in the body frame: rotated with the estimated attitude); zero
        before the filter started. Published with estimation off too (estimated, not used)."""
        est = self.loop.estimator
        d, x = est.disturbance, est.state
        force = frames.ned_to_enu(d[:3])
        torque = (frames.ned_to_enu(body_torque_to_world(d[3:], x[EULER])) if x is not None
                  else np.zeros(3))
        self.disturbance_pub.publish(WrenchStamped(header=header, wrench=Wrench(
            force=Vector3(x=float(force[0]), y=float(force[1]), z=float(force[2])),
            torque=Vector3(x=float(torque[0]), y=float(torque[1]), z=float(torque[2])))))
        self.nmpc_health.disturbance(self.params.values.disturbance_estimation, force, torque,
                                     est.at_bound, est.resets)

    @staticmethod
    def _stamp_of(ns: int) -> Time:
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _stamp(self):
        return self.get_clock().now().to_msg()

    def _publish_command(self, thrust: np.ndarray, stamp) -> None:
        thrust = np.asarray(thrust, dtype=float)
        if thrust.shape != (4,) or not np.all(np.isfinite(thrust)):
            thrust = self.loop.hover
        self.last_command = thrust
        self.thrust_pub.publish(RotorThrust(header=Header(stamp=stamp, frame_id='base_link'),
                                            thrust=[float(f) for f in thrust]))
        self._heard('rotor_thrusts', stamp)

    def _odom_age(self) -> float:
        return (self.get_clock().now().nanoseconds - self.odom_received_ns) * 1e-9

    def _watchdog(self) -> None:
        """STALE_INPUT before the first odometry ('waiting for odometry', no command: the
        simulator waits for our first one). With use_sim_time and no lockstep_sync (one solve
        per odometry: nothing runs a step when it stops), odometry older than odom_timeout on
        the node clock gets a hover command; in real time and in lockstep the control step
        itself runs the odometry-loss failsafe (ControlLoop.step_lost)."""
        now = self.get_clock().now()
        if self.odom is None:
            if not self.waiting_reported:
                self.get_logger().info('waiting for odometry')
                self.waiting_reported = True
            self._idle_status(now, MpcStatus.STALE_INPUT, 'waiting for odometry')
            return
        if not self.commanding:
            # configured, never activated: no commands, but a status (lifecycle)
            self._idle_status(now, MpcStatus.NO_REFERENCE, 'inactive (lifecycle): no commands')
            return
        waited = self._odom_age()
        if waited < self.params.values.odom_timeout or self.lockstep \
                or not self.get_parameter('use_sim_time').value:
            return        # lockstep and real time: the control step's odometry-loss failsafe
        if not self.stale_reported:
            self.get_logger().warning(f'no odometry for {waited:.2f} s: STALE_INPUT, '
                                      'commanding hover')
            self.stale_reported = True
        if self.commanding:
            self._publish_command(self.loop.hover, now.to_msg())
        self._idle_status(now, MpcStatus.STALE_INPUT,
                          f'no odometry for {waited:.1f} s: hover command')

    def _idle_status(self, now, status: int, message: str) -> None:
        self.status_pub.publish(messages.idle_status(
            Header(stamp=now.to_msg(), frame_id=self.frame_id), status, message,
            self.gate.timeouts))

    # --- diagnostics and markers (interfaces C and D) ----------------------------------------
    def _setup_health(self, v: NmpcParameters, steady: Clock) -> None:
        self.health = Health(self.get_fully_qualified_name(), self.get_namespace(),
                             nmpc_health.inputs(v.odom_timeout, self.lockstep),
                             nmpc_health.OUTPUTS)
        self.nmpc_health = nmpc_health.NmpcHealth(v.dt)
        self.horizon_marker_sent = 0.0
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, diagnostics_msg.TOPIC,
                                                     diagnostics_msg.QOS)
        self.horizon_markers_pub = self.create_publisher(MarkerArray, '~/markers/horizon',
                                                         markers.QOS)
        self.reference_markers_pub = self.create_publisher(MarkerArray, '~/markers/reference',
                                                           markers.LATCHED)
        self.create_timer(PERIOD, self._publish_diagnostics, clock=steady)

    def _heard(self, topic: str, stamp: Optional[Time]) -> None:
        """An input or output message; stamp None: an event without a readable stamp."""
        now = self.get_clock().now().nanoseconds
        self.health.heard(topic, now if stamp is None else stamp_ns(stamp), now)

    def _stepped(self, out: StepOutput, stamp: Time) -> None:
        self._heard('mpc_status', stamp)
        result = out.result
        self.nmpc_health.step(out.status, result.solve_time_ms if result is not None else 0.0,
                              result is not None)
        now = time.monotonic()
        if out.predicted is not None and now - self.horizon_marker_sent >= HORIZON_MARKER_PERIOD:
            self.horizon_marker_sent = now
            header = Header(stamp=stamp, frame_id=self.frame_id)
            self.horizon_markers_pub.publish(markers.marker_array([markers.line_strip(
                header, 'horizon', out.predicted, 0.05, marker_geometry.HORIZON)]))

    def _publish_reference_markers(self, pts: np.ndarray, header: Header) -> None:
        self.reference_markers_pub.publish(markers.marker_array([markers.line_strip(
            header, 'reference', pts, 0.05, marker_geometry.REFERENCE)]))

    def _publish_diagnostics(self) -> None:
        message = self.last_status.message if self.last_status is not None else ''
        report = self.health.report(self.get_clock().now().nanoseconds,
                                    self.nmpc_health.checks(self.gate.timeouts, message),
                                    self.nmpc_health.values(self.gate.timeouts))
        self.diagnostics_pub.publish(diagnostics_msg.diagnostic_array([report]))

    def destroy_node(self) -> None:
        if self.loop is not None:
            self.worker.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


def main(args=None) -> None:
    run_node(NmpcNode, args)


if __name__ == '__main__':
    main()
