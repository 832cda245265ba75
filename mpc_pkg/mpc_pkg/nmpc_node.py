"""ROS 2 node `nmpc_controller`: tracks the smoothed planned path (or the paper's spiral) with the
NMPC and publishes the four rotor thrusts.

Thin by design: the step's policy is ``control_loop.ControlLoop`` (reference manager and
obstacle memory of ``tracking``, the NMPC, the safety layer); this node converts messages
(REP-103 map/ENU, base_link/FLU; ``core_pkg.ros_io``), holds the parameters
(``nmpc_params.NmpcParameters``) and decides when a step runs (mpc_pkg/README.md, "When a step
runs"): in real time a timer every dt; with use_sim_time and lockstep_sync once step k has what
its sim_status names and (path mode) the planner's ack of step k-1 (``ControllerGate``;
docs/lockstep.md), the command stamped t_k; with use_sim_time alone one solve per new odometry
stamp. A step asked again gets the same answer again. Its parts: the publishers
``nmpc_outputs``, the path smoothing worker ``path_jobs``, odometry and IMU between steps and the
watchdog ``odometry_watch``, where clouds are sensed from ``cloud_origins``.

Managed (lifecycle) node: parameters are declared and checked at construction (a bad one: one
[FATAL] line, exit 1); configure builds (or loads from the cache) the compiled NMPC and makes
the topics; activate starts the commands; deactivate hovers where the vehicle is (commands go
on, a path received meanwhile is kept for activation); cleanup / shutdown stop the commands.
``autostart`` (default) configures and activates at start.
"""
from __future__ import annotations

import time
from typing import Optional

import numpy as np
from msgs_pkg.msg import PlannerStatus, SimStatus
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, PointCloud2

from mpc_pkg.cloud_origins import CloudOrigins
from mpc_pkg.control_loop import ControlLoop, StepOutput
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_messages import imu_sample
from mpc_pkg.nmpc_outputs import NmpcOutputs
from mpc_pkg.nmpc_params import NmpcParameters
from mpc_pkg.odometry_watch import OdometryWatch
from mpc_pkg.path_jobs import PathJobs
from mpc_pkg.tracking import PreparedPath
from core_pkg.ros_io import diagnostics_msg
from core_pkg.lockstep import ControllerGate, Verdict
from core_pkg.ros_io.managed import ManagedNode
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.odometry import OdometryState, read_odometry, stamp_ns, time_msg
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.ros_io.point_cloud import read_cloud
from core_pkg.ros_io.step_msg import ack, announcement


class NmpcNode(ManagedNode):
    """Parameters: mpc_pkg/README.md (generated from NmpcParameters)."""

    def __init__(self) -> None:
        super().__init__('nmpc_controller')
        self.params = NodeParameters(self, NmpcParameters, on_change=self._on_params)
        v = self.params.values
        self.loop: Optional[ControlLoop] = None        # made at configure
        self.commanding = False     # rotor_thrusts go out (active, or holding after deactivate)
        self.active = False
        # mpc_status and /diagnostics in every lifecycle state (configure sets these again)
        self.lockstep = bool(self.get_parameter('use_sim_time').value) and v.lockstep_sync
        self.gate = ControllerGate(expect_acks=v.mode == 'path', uses_imu=True)
        self.out = NmpcOutputs(self, v, self.lockstep)
        diagnostics_msg.publish_periodically(self, lambda: [self.out.report(self.gate.timeouts)])
        if v.autostart:
            self.autostart()

    # --- lifecycle -----------------------------------------------------------------------------
    def on_activate(self, state) -> TransitionCallbackReturn:
        """Commands start; a path kept while inactive (or the one left at deactivation) is
        re-joined from where the vehicle is."""
        self.active = self.commanding = True
        waiting, self.inactive_path = self.inactive_path, None
        resume = waiting or self.loop.reference.prepared
        if resume is not None and self.watch.odom is not None:
            self._rejoin(resume.waypoints, self.watch.odom.position, self.watch.odom.velocity)
        self.get_logger().info('active: commanding')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Hover where the vehicle is (the NMPC holds that point; commands go on)."""
        self.active = False
        if self.watch.odom is not None:
            self.loop.reference.hold(self.watch.odom.position)
        self.get_logger().info('inactive: holding position')
        return TransitionCallbackReturn.SUCCESS

    def _drop(self) -> None:
        """Undo configure: no more commands, topics or timers."""
        self.active = self.commanding = False
        if self.loop is None:
            return
        self.release_owned()
        self.jobs.shutdown()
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
        self.watch = OdometryWatch()                     # odometry, imu, losses reported
        self.solved_ns: Optional[int] = None              # stamp of the last answered step
        self.jobs = PathJobs(self.frame_id)              # paths smoothed in a worker
        self.loop.rejoin = self._rejoin
        # lockstep: what the announced step names and what is in; path mode expects the
        # planner's acks from the start, so step 0 waits for one whatever arrives first
        self.gate = ControllerGate(expect_acks=v.mode == 'path', uses_imu=True)
        # map_update rays, lockstep: a cloud waits for the sim_status that names its origin
        self.origins = CloudOrigins(self.loop.obstacles, self.lockstep)
        self.inactive_path: Optional[PreparedPath] = None   # taken up while inactive
        # latched; depth 4: in lockstep the path of step k-1 can be unread when step k's comes
        latched = QoSProfile(depth=4, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.out.configure(self.frame_id, self.loop.hover)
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
        self.jobs.poll = self.owned_timer(0.01, self._poll, clock=steady)   # while smoothing
        self.owned_timer(0.1, self._watchdog, clock=steady)

    # --- parameters ----------------------------------------------------------------------------
    def _on_params(self, old, new, names) -> None:
        if self.loop is not None:
            self.loop.set_values(new)

    # --- inputs --------------------------------------------------------------------------------
    def _on_obstacles(self, msg: PointCloud2) -> None:
        self.out.heard('obstacles', msg.header.stamp)
        pts = read_cloud(msg, self.frame_id, 'obstacles', self.get_logger())
        if pts is not None:
            stamp, odom = stamp_ns(msg.header.stamp), self.watch.odom
            self.origins.cloud(stamp, pts, None if odom is None else odom.position)
            self.gate.obstacles(stamp)
            self._try_lockstep()

    def _on_map_cloud(self, msg: PointCloud2) -> None:
        pts = read_cloud(msg, self.frame_id, 'map_cloud', self.get_logger())
        if pts is not None:
            self.loop.obstacles.add_known(pts)
        for handled in (self.origins, self.gate):  # even when refused: a step waits for the map
            handled.map_handled(stamp_ns(msg.header.stamp))
        self._try_lockstep()

    def _on_path(self, data: bytes) -> None:
        """planned_path, serialized (raw: the worker reads it, ``path_jobs``)."""
        self.out.heard('planned_path', None)
        if self.params.values.mode == 'path':   # lockstep: the gate keeps it for its step
            self.gate.path_received(self.jobs.path(data, wait=not self.lockstep),
                                    data if self.lockstep else None)
            self._start_job()
            self._try_lockstep()

    def _rejoin(self, waypoints: np.ndarray, position, velocity) -> None:
        """ControlLoop after an odometry jump: re-join the path from the new estimate."""
        self.jobs.rejoin(waypoints)
        self._start_job()

    def _start_job(self) -> None:
        """Smooth the waiting path in the worker, from the odometry (lockstep: of the step it is
        flown from, once that step's map and cloud are in the memory the smoothing reads)."""
        odom = self.gate.path_odom() if self.lockstep else self.watch.odom
        if odom is not None:
            self.jobs.start(lambda: self.loop.path_preparer(odom.position, odom.velocity))

    def _finish_job(self) -> None:
        """Adopt a finished path (unless a newer one waits: that one is handled next)."""
        done = self.jobs.finished()
        if done is not None:
            prepared, error = done
            if error:
                self.get_logger().error(error)
            if prepared is not None:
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
        stamp = (time_msg(self.solved_ns) if self.solved_ns is not None and
                 self.get_parameter('use_sim_time').value else self.get_clock().now().to_msg())
        yaw = self.loop.yaw_enu if self.loop.yaw_enu is not None else self.watch.odom.yaw
        self.out.taken_up(prepared, hold, yaw, self.params.values.dt,
                          self.loop.reference.limits.v_cruise, stamp)

    def _on_sim_status(self, msg: SimStatus) -> None:
        self.out.heard('sim_status', msg.header.stamp)
        step = announcement(msg)
        if step.obstacles is not None:
            self.origins.origin(step.obstacles, step.sensor_origin, step.map)
        if self.gate.announce(step):
            if self.commanding:
                # a re-announced step (a paused or waiting simulator): the same answer again,
                # so a subscriber that joined late (a recorder) has the step too
                self.out.repeat(msg.header.stamp)
            return
        self._start_job()
        self._try_lockstep()

    def _on_planner_status(self, msg: PlannerStatus) -> None:
        self.out.heard('planner_status', msg.header.stamp)
        if msg.step_ack:
            self.gate.acknowledged(ack(msg))
            self._try_lockstep()

    def _on_imu(self, msg: Imu) -> None:
        self.out.heard('imu', msg.header.stamp)
        sample = imu_sample(msg)
        if sample is None:
            self.get_logger().error('imu without a usable orientation and rates, or '
                                    'non-finite; ignored', throttle_duration_sec=2.0)
            return
        self.watch.take_imu(sample, stamp_ns(msg.header.stamp),
                            self.get_clock().now().nanoseconds)
        if self.lockstep:
            self.gate.imu_received(self.watch.imu_ns)
            self._try_lockstep()

    def _on_odom(self, msg: Odometry) -> None:
        self.out.heard('odom', msg.header.stamp)
        odom = read_odometry(msg, self.frame_id, self.get_logger())
        if odom is None:
            return
        sim_time = bool(self.get_parameter('use_sim_time').value)
        if (not self.lockstep and sim_time and self.commanding
                and odom.stamp_ns == self.solved_ns):
            # an answered stamp again: the same answer again (as a re-announced lockstep step)
            self.out.repeat(msg.header.stamp)
            return
        if self.watch.take_odom(odom, self.get_clock().now().nanoseconds):
            self.get_logger().info('odometry back')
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
        if not self.commanding or self.watch.odom is None:
            return                                     # the watchdog reports it
        self._control(self.watch.odom, None)

    def _try_lockstep(self) -> None:
        if not self.lockstep or not self.commanding:
            return
        self._finish_job()
        self.jobs.offer(self.gate.take_path())  # the path this step flies from, when new
        self._start_job()                    # a path waiting for the step's map or cloud
        timeout = self.params.values.sync_timeout
        verdict, missing = self.gate.poll(time.monotonic(), timeout, self.jobs.busy)
        if verdict == Verdict.TIMEOUT:
            self.get_logger().warning(
                f'lockstep: step {self.gate.pending.stamp * 1e-9:.2f} s still lacks '
                f"{', '.join(missing)} after {timeout} s; solving with what is there "
                f'({self.gate.timeouts} sync timeouts)')
        if verdict in (Verdict.SOLVE, Verdict.TIMEOUT):
            self._control(self.gate.step_odom(newest=True), self.gate.pending.stamp)

    def _poll(self) -> None:
        """Worker results, lockstep timeouts: every 10 ms while smoothing, else by the watchdog."""
        self._finish_job()
        self._try_lockstep()

    # --- control -----------------------------------------------------------------------------
    def _control(self, odom: OdometryState, step_ns: Optional[int]) -> None:
        """Solve from `odom`; the command answers the step stamped `step_ns` (None: now)."""
        self._finish_job()
        now_ns = step_ns if step_ns is not None else self.get_clock().now().nanoseconds
        clock_ns = self.get_clock().now().nanoseconds
        age = None if self.lockstep else self.watch.odom_age(clock_ns) if step_ns is None else 0.0
        imu = self.watch.fresh_imu(clock_ns, self.lockstep, self.params.values.odom_timeout)
        out: StepOutput = self.loop.step_odometry(odom, now_ns, imu, age)
        if self.loop.lost_target is not None and self.watch.first_loss():
            self.get_logger().warning(f'{out.message}: STALE_INPUT, odometry-loss failsafe')
        if self.lockstep:
            self.gate.solved()
        self.solved_ns = step_ns
        if out.event:
            self.get_logger().warning(out.event)
        stamp = self.get_clock().now().to_msg() if step_ns is None else time_msg(step_ns)
        self.out.step(out, stamp, odom.position, self.loop, self.gate.timeouts)

    def _watchdog(self) -> None:
        """Statuses between steps (``odometry_watch``): waiting, inactive, the hover command on
        odometry loss with use_sim_time and no lockstep_sync."""
        self._poll()
        now = self.get_clock().now()
        idle = self.watch.watchdog(now.nanoseconds, self.commanding, not self.lockstep and bool(
            self.get_parameter('use_sim_time').value), self.params.values.odom_timeout)
        if idle is None:
            return        # lockstep and real time: the control step's odometry-loss failsafe
        if idle.info:
            self.get_logger().info(idle.info)
        if idle.warn:
            self.get_logger().warning(idle.warn)
        if idle.hover:
            self.out.command(self.loop.hover, now.to_msg())
        self.out.idle(now.to_msg(), idle.status, idle.message, self.gate.timeouts)

    def destroy_node(self) -> None:
        if self.loop is not None:
            self.jobs.shutdown()
        super().destroy_node()


def main(args=None) -> None:
    run_node(NmpcNode, args)


if __name__ == '__main__':
    main()
