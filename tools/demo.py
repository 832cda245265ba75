"""The main job: a closed-loop flight of the whole stack, recorded as an MCAP bag.

Starts quadrotor_sim, hlt_planner, nmpc_controller and bag_record as separate processes, exactly
as `ros2 run` starts them (the executables of the colcon install tree, with the packages' YAML
parameter files), sends the goal on goal_pose, prints progress until the goal is reached or the
time is up, stops everything with SIGINT, prints a summary and draws the figures from the bag.
Run it through ./demo.sh, which prepares and sources the workspace first.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import rclpy
from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
from ros_processes import RosProcess, executable, spin_until
from sim_pkg.sim.worlds import load_world

REPO = Path(__file__).resolve().parent.parent
HOVER = 0.8 * 9.81 / 4
LIMITS = {'du': 1.96, 'v': 5.0, 'omega': 2.0, 'err': 2.5}     # Table 1


def _config(package: str, name: str) -> Path:
    return Path(get_package_share_directory(package)) / 'config' / f'{name}.yaml'


def _t(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


class Flight:
    """Collects what the stack publishes during the flight (keyed by simulated step)."""

    def __init__(self, node, prefix: str, dt: float) -> None:
        self.dt = dt
        self.odom: dict[int, Odometry] = {}
        self.sim: dict[int, SimStatus] = {}
        self.mpc: dict[int, MpcStatus] = {}
        self.planner: list[PlannerStatus] = []
        self.paths: list[PathMsg] = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Odometry, prefix + 'odom', self._keyed(self.odom), 100)
        node.create_subscription(SimStatus, prefix + 'sim_status', self._keyed(self.sim), 100)
        node.create_subscription(MpcStatus, prefix + 'mpc_status', self._keyed(self.mpc), 100)
        node.create_subscription(PlannerStatus, prefix + 'planner_status',   # results, not the
                                 lambda m: m.step_ack or self.planner.append(m), 10)  # step acks
        node.create_subscription(PathMsg, prefix + 'planned_path', self.paths.append, latched)

    def _keyed(self, store):
        return lambda m: store.setdefault(int(round(_t(m.header) / self.dt)), m)

    @property
    def last_step(self) -> int:
        return max(self.odom) if self.odom else -1

    def goal_reached(self) -> bool:
        return bool(self.mpc) and self.mpc[max(self.mpc)].status == MpcStatus.GOAL_REACHED


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--world', default='paper_obstacles', help='built-in world or world file')
    ap.add_argument('--goal', type=float, nargs=3, metavar=('X', 'Y', 'Z'),
                    help="goal in map (ENU) [m]; default: the world's goal")
    ap.add_argument('--clock', choices=('lockstep', 'real_time'), default='lockstep')
    ap.add_argument('--duration', type=float, default=60.0, help='simulated seconds at most')
    ap.add_argument('--namespace', default='', help='e.g. /drone1 (every node is remapped)')
    ap.add_argument('--out', type=Path, help='bag folder (default bags/runs/<world>_<time>)')
    ap.add_argument('--no-figures', action='store_true')
    ap.add_argument('--uncompiled', action='store_true', help='NMPC without the compiled solver')
    ap.add_argument('--spiral', action='store_true',
                    help="the paper's Section 4.1: helix reference in 'empty', no planner")
    args = ap.parse_args()
    if args.spiral:
        args.world = 'empty'
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    world = load_world(args.world)
    goal = np.array(args.goal if args.goal else world.goal, dtype=float)
    name = 'spiral' if args.spiral else world.name
    out = args.out or REPO / 'bags' / 'runs' / f'{name}_{datetime.now():%Y%m%d_%H%M%S}'
    out.parent.mkdir(parents=True, exist_ok=True)
    logs = out.parent / f'{out.name}_logs'
    logs.mkdir(parents=True, exist_ok=True)
    ns = ['-r', f'__ns:={args.namespace}'] if args.namespace else []
    prefix = args.namespace.rstrip('/') + '/' if args.namespace else ''
    sim_time = args.clock == 'lockstep'

    rclpy.init()
    node = rclpy.create_node('demo_monitor')
    flight = Flight(node, prefix, dt=0.05)
    procs: list[RosProcess] = []

    def start(package, name, **kw):
        p = RosProcess(package, name, logs, ros_args=ns, **kw)
        procs.append(p)
        return p

    wall0 = time.monotonic()
    try:
        recorder = start('sim_pkg', 'bag_record', args=[out],
                         params={'use_sim_time': sim_time, 'compression': 'zstd'})
        spin_until(node, lambda: 'recording' in recorder.output(), 20.0)
        sim = start('sim_pkg', 'quadrotor_sim', params_file=_config('sim_pkg', 'quadrotor_sim'),
                    params={'world': args.world, 'clock_mode': args.clock})
        if not spin_until(node, lambda: flight.odom, 30.0):
            raise RuntimeError('the simulator did not start:\n' + sim.output())
        if not args.spiral:
            planner = start('planner_pkg', 'hlt_planner', params_file=_config('planner_pkg', 'hlt_planner'),
                            params={'use_sim_time': sim_time})
            if not spin_until(node, lambda: 'map_cloud:' in planner.output(), 30.0):
                raise RuntimeError('the planner did not get the map:\n' + planner.output())
        nmpc = start('mpc_pkg', 'nmpc_controller', params_file=_config('mpc_pkg', 'nmpc_controller'),
                     params={'use_sim_time': sim_time, 'compiled': not args.uncompiled,
                             'mode': 'spiral' if args.spiral else 'path',
                             'spiral_duration': args.duration})
        if not spin_until(node, lambda: 'NMPC ready' in nmpc.output() or nmpc.proc.poll() is not None,
                          600.0) or nmpc.proc.poll() is not None:
            raise RuntimeError('the NMPC did not start:\n' + nmpc.output())
        print(nmpc.output().strip().splitlines()[-1].split(']: ')[-1])
        spin_until(node, lambda: 'recording' in recorder.output() and
                   f'{prefix}mpc_status' in recorder.output(), 5.0)

        if args.spiral:
            print(f'spiral (Section 4.1) for {args.duration} s in the empty world')
        else:
            send_goal(node, flight, prefix, goal, args.world)

        steps_max = int(round(args.duration / 0.05))
        next_print = 0.0
        deadline = time.monotonic() + 60.0 + 4.0 * args.duration
        while not flight.goal_reached() and flight.last_step < steps_max and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
            if flight.odom and flight.last_step * 0.05 >= next_print and flight.sim and flight.mpc:
                k = flight.last_step
                p = flight.odom[k].pose.pose.position
                s = flight.sim[max(flight.sim)]
                m = flight.mpc[max(flight.mpc)]
                dist = ('' if args.spiral else
                        f'  to goal {float(np.linalg.norm(np.array([p.x, p.y, p.z]) - goal)):5.2f} m')
                print(f'  t={k * 0.05:5.1f} s  p=({p.x:6.2f},{p.y:6.2f},{p.z:5.2f}) m{dist}  clearance '
                      f'{min(s.clearance, 99.0):5.2f} m  solve {m.solve_time_ms:4.1f} ms  status {m.status}',
                      flush=True)
                next_print = k * 0.05 + 2.0
    except RuntimeError as exc:
        print(f'error: {exc}', file=sys.stderr)
        for p in procs:
            p.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    wall = time.monotonic() - wall0
    codes = {p.name: p.stop()[0] for p in reversed(procs)}
    node.destroy_node()
    rclpy.try_shutdown()
    ok = summarise(flight, None if args.spiral else goal, out, wall, codes)
    if not args.no_figures:
        figs = subprocess.run([str(executable('sim_pkg', 'plot_run')), str(out)], capture_output=True,
                              text=True)
        print(figs.stdout.strip() or figs.stderr.strip())
    return 0 if ok else 1


def send_goal(node, flight: Flight, prefix: str, goal: np.ndarray, world: str) -> None:
    """Publish the goal on goal_pose until the planner answers (its subscription is best
    effort, so the first message after discovery may be lost)."""
    pub = node.create_publisher(PoseStamped, prefix + 'goal_pose', 10)
    goal_msg = PoseStamped()
    goal_msg.header.frame_id = 'map'
    goal_msg.pose.position.x, goal_msg.pose.position.y, goal_msg.pose.position.z = goal.tolist()
    goal_msg.pose.orientation.w = 1.0
    spin_until(node, lambda: pub.get_subscription_count() > 0, 10.0)
    spin_until(node, lambda: False, 0.5)
    while not flight.planner:
        pub.publish(goal_msg)
        spin_until(node, lambda: flight.planner, 1.0)
    plan_status = flight.planner[-1]
    print(f'goal {goal.tolist()} in {world}: planner {plan_status.algorithm}: {plan_status.message}')
    if plan_status.result not in (PlannerStatus.SUCCESS, PlannerStatus.SUCCESS_SNAPPED):
        raise RuntimeError('no path to fly')


def summarise(flight: Flight, goal, bag: Path, wall: float, codes: dict) -> bool:
    """Print the flight summary; True when it went well (goal reached, no collision, clean exits,
    no bound violated)."""
    steps = sorted(set(flight.odom) & set(flight.sim))
    pos = np.array([[flight.odom[k].pose.pose.position.x, flight.odom[k].pose.pose.position.y,
                     flight.odom[k].pose.pose.position.z] for k in steps])
    flown = float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1))) if len(pos) > 1 else 0.0
    planned = flight.planner[-1].path_length if flight.planner else float('nan')
    clearance = min(flight.sim[k].clearance for k in steps)
    collisions = flight.sim[steps[-1]].collision_count
    mpc = [flight.mpc[k] for k in sorted(flight.mpc)]
    err = np.array([[m.tracking_error.x, m.tracking_error.y, m.tracking_error.z] for m in mpc])
    solve = np.array([m.solve_time_ms for m in mpc])
    du = np.array([np.abs(np.array(flight.sim[k].applied_thrust) - HOVER).max() for k in steps])
    v = np.array([max(abs(flight.odom[k].twist.twist.linear.x), abs(flight.odom[k].twist.twist.linear.y),
                      abs(flight.odom[k].twist.twist.linear.z)) for k in steps])
    w = np.array([max(abs(flight.odom[k].twist.twist.angular.x), abs(flight.odom[k].twist.twist.angular.y),
                      abs(flight.odom[k].twist.twist.angular.z)) for k in steps])
    violations = {'du': int(np.sum(du > LIMITS['du'] + 1e-9)), 'v': int(np.sum(v > LIMITS['v'])),
                  'omega': int(np.sum(w > LIMITS['omega'])),
                  'err': int(np.sum(np.abs(err) > LIMITS['err']))}
    slack_steps = sum(1 for m in mpc if m.status == MpcStatus.SLACK_ACTIVE)
    reached = flight.goal_reached() if goal is not None else True
    t_end = steps[-1] * flight.dt
    print('\nsummary')
    if goal is not None:
        print(f'  goal reached          {"yes" if reached else "NO"} (final distance '
              f'{np.linalg.norm(pos[-1] - goal):.2f} m)')
    print(f'  flight time           {t_end:.2f} s simulated, {wall:.1f} s wall '
          f'(wall / sim = {wall / max(t_end, 1e-9):.2f})')
    planned_text = f'{planned:.2f} m' if np.isfinite(planned) else '- (no planned path)'
    print(f'  path length           planned {planned_text}, flown {flown:.2f} m')
    clearance_text = f'{clearance:.3f} m' if np.isfinite(clearance) else '- (no obstacles)'
    print(f'  min true clearance    {clearance_text}; collisions {collisions}')
    print(f'  max tracking error    x {np.abs(err[:, 0]).max():.3f}  y {np.abs(err[:, 1]).max():.3f}  '
          f'z {np.abs(err[:, 2]).max():.3f} m (bound 2.5)')
    print(f'  bounds                max |du| {du.max():.3f} N, |v| {v.max():.3f} m/s, |omega| '
          f'{w.max():.3f} rad/s; violations {violations}; steps with slack {slack_steps}')
    print(f'  NMPC solve time       median {np.median(solve):.2f}, p95 {np.percentile(solve, 95):.2f}, '
          f'p99 {np.percentile(solve, 99):.2f}, max {solve.max():.2f} ms over {len(solve)} steps')
    print(f'  exit codes            {codes}')
    print(f'  bag                   {bag}')
    return (reached and collisions == 0 and all(c == 0 for c in codes.values())
            and not any(violations.values()))


if __name__ == '__main__':
    sys.exit(main())
