"""The main job: a closed-loop flight of the whole stack, recorded as an MCAP bag.

Starts quadrotor_sim, hlt_planner, nmpc_controller and bag_record as separate processes, exactly
as `ros2 run` starts them (the executables of the colcon install tree, with the packages' YAML
parameter files), brings the managed nodes up through their lifecycle services (planner and
NMPC: configure, then activate, as Nav2's lifecycle manager does), gives the planner its goal
(the `goal` parameter: planned at step 0; with `--fly-to` a FlyTo action goal sent once the
simulator runs, its feedback and result printed), prints progress until the goal is reached or the
time is up, stops everything with SIGINT, prints a summary and draws the figures from the bag.
Run it through ./demo.sh, which prepares and sources the workspace first.

A fleet (`--drones N`, or `--fleet FILE`: names, starts, goals) runs one simulator for all the
vehicles and one planner + NMPC per drone under its namespace (`-r __ns:=/droneK`, the planner
with `-r obstacles:=static_obstacles`), and the summary reports per drone and the smallest
distance between any two drones.
"""
from __future__ import annotations

import argparse
import os
import struct
import subprocess
import sys
import time
from collections.abc import Mapping
from datetime import datetime
from pathlib import Path

import numpy as np
import rclpy
import yaml
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from diagnostic_msgs.msg import DiagnosticStatus
from mpc_pkg.nmpc_params import NmpcParameters
from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
from ros_processes import RosProcess, bring_up, executable, launch, set_parameters, spin_until
from sim_pkg.bag.ros import recorder_ready
from core_pkg.ros_io.node_main import make_executor
from core_pkg.model.quadrotor_model import QuadrotorParams
from sim_pkg.sim.disturbance_params import profile_names
from sim_pkg.sim.fleet import read_fleet_file
from sim_pkg.sim.sensors.range_sensor import SENSOR_MODELS
from sim_pkg.sim.worlds import load_world
from sim_pkg.stack import (MANAGER, NMPC as NMPC_NODE, PLANNER, SIM, NodeSpec, SetParameter,
                           managed_nodes, overrides, stack)

REPO = Path(__file__).resolve().parent.parent
MODEL = QuadrotorParams()                     # Table 1 (core_pkg/model/quadrotor_model.yaml)
NMPC = NmpcParameters()
HOVER = MODEL.hover_thrust
DT = 0.05                                     # simulator step = control period [s]
HISTORY = 5000                                # reader depth: a lockstep run may run ahead of us
# topics with a message at every step of a lockstep run (relative to the stack's namespace)
STEP_TOPICS = ('odom', 'sim_status', 'rotor_thrusts', 'mpc_status', 'planner_status')
PLANNER_TOPICS = ('planner_status',)
PLANNER_CODES = {getattr(PlannerStatus, n): n for n in dir(PlannerStatus)
                 if n.isupper() and isinstance(getattr(PlannerStatus, n), int)}
RESULTS = (PlannerStatus.SUCCESS, PlannerStatus.SUCCESS_SNAPPED, PlannerStatus.NO_PATH,
           PlannerStatus.START_INVALID, PlannerStatus.GOAL_INVALID, PlannerStatus.INVALID_INPUT,
           PlannerStatus.EMPTY_MAP)
# the NMPC's bounds of Table 1, as its parameter schema has them
LIMITS = {'du': MODEL.du_max, 'v': NMPC.v_max, 'omega': NMPC.omega_max,
          'err': NMPC.tracking_error_max}


HEADER_STAMP = struct.Struct('<iI')       # CDR: 4-byte encapsulation, then header.stamp


class Steps(Mapping):
    """Messages of one topic keyed by simulated step, kept serialized and deserialized when
    read: a fleet's monitor takes about 40 messages per step, and reads few of them during the
    flight (the summary reads the rest once). The first message of a step is kept."""

    def __init__(self, kind) -> None:
        self.kind, self.raw, self.read = kind, {}, {}
        self.last = -1                         # the newest step held (-1: none)

    def add(self, step: int, data: bytes) -> None:
        self.raw.setdefault(step, data)
        self.last = max(self.last, step)

    def __getitem__(self, step: int):
        if step not in self.read:
            self.read[step] = deserialize_message(self.raw[step], self.kind)
        return self.read[step]

    def __iter__(self):
        return iter(self.raw)

    def __len__(self) -> int:
        return len(self.raw)


class Flight:
    """Collects what the stack publishes during the flight (keyed by simulated step)."""

    def __init__(self, node, prefix: str, dt: float, sim_time: bool) -> None:
        self.dt = dt
        # steps count from simulated time 0 (lockstep) or from the first odometry (real time:
        # wall-clock stamps) [ns]
        self.t0: int | None = 0 if sim_time else None
        self.odom, self.truth = Steps(Odometry), Steps(Odometry)   # truth: true_odom
        self.wind, self.sim, self.mpc = Steps(Vector3Stamped), Steps(SimStatus), Steps(MpcStatus)
        self._planner: list[bytes] = []           # planner_status, serialized
        self._planner_read: list[PlannerStatus] = []
        self.paths: list[PathMsg] = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic, store in (('odom', self.odom), ('true_odom', self.truth),
                             ('wind', self.wind), ('sim_status', self.sim),
                             ('mpc_status', self.mpc)):
            node.create_subscription(store.kind, prefix + topic, self._keyed(store), HISTORY,
                                     raw=True)
        node.create_subscription(PlannerStatus, prefix + 'planner_status', self._planner.append,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL),
                                 raw=True)
        node.create_subscription(PathMsg, prefix + 'planned_path', self.paths.append, latched)
        self.recorder: list[DiagnosticStatus] = []
        node.create_subscription(DiagnosticStatus, prefix + 'bag_record/recording',
                                 self.recorder.append, latched)

    def _keyed(self, store: Steps):
        dt_ns = int(round(self.dt * 1e9))

        def keep(data: bytes) -> None:
            sec, nanosec = HEADER_STAMP.unpack_from(data, 4)
            t = sec * 1_000_000_000 + nanosec
            if self.t0 is None:
                self.t0 = t
            store.add((t - self.t0 + dt_ns // 2) // dt_ns, data)
        return keep

    @property
    def last_step(self) -> int:
        return self.odom.last

    @property
    def planner(self) -> list[PlannerStatus]:
        self._planner_read += [deserialize_message(m, PlannerStatus)
                               for m in self._planner[len(self._planner_read):]]
        return self._planner_read

    def results(self) -> list[PlannerStatus]:
        """The planner's results: its reports and step acknowledgements (which repeat the last
        result) that are not "waiting for a map" or "blocked, replanning" (a result follows)."""
        return [m for m in self.planner if m.result in RESULTS]

    def goal_reached(self) -> bool:
        return bool(self.mpc) and self.mpc[self.mpc.last].status == MpcStatus.GOAL_REACHED


# --drones N: the vehicles on a circle about a crossing point, each flying to the opposite
# point (every path through the centre), or in parallel lanes; (centre [m, map], radius [m])
CROSSINGS = {'paper_obstacles': ((24.0, 12.0, 4.0), 4.0), 'empty': ((0.0, 0.0, 4.0), 5.0)}
FLEET_CLOUD_RATE = 5.0     # [Hz] of simulated time: the simulator's default obstacles_rate
FLEET_LOOKAHEAD = 1.0      # [s] the other drones also where they will be (vehicle_lookahead)
# the demo's own values on top of sim_pkg.stack's: a paused simulator that obeys our NMPC only
DEMO_SIM = {'paused': True, 'command_source': 'nmpc_controller'}
CROSSING_STAGGER = 1.0     # [m] see fleet_layout
LANE_SPACING = 3.0          # [m] between lanes (along y), each lane LANE_LENGTH m along x
LANE_LENGTH = 8.0


class FlyToClient:
    """The goal as a FlyTo action goal (planner_pkg's ``fly_to``): sent once the simulator runs,
    feedback printed every 2 s of simulated time, the result printed at the end."""

    def __init__(self, node, prefix: str, goal: np.ndarray, planner: RosProcess) -> None:
        from geometry_msgs.msg import PoseStamped
        from rclpy.action import ActionClient

        from msgs_pkg.action import FlyTo
        self.node, self.codes = node, {getattr(FlyTo.Result, n): n for n in dir(FlyTo.Result)
                                       if n.isupper() and isinstance(getattr(FlyTo.Result, n),
                                                                     int)}
        self.REACHED = FlyTo.Result.REACHED
        self.client = ActionClient(node, FlyTo, f'{prefix}fly_to')
        if not self.client.wait_for_server(timeout_sec=30.0):
            raise RuntimeError('no fly_to action server:\n' + planner.output())
        pose = PoseStamped()
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, goal)
        self.printed = -1e9
        sent = self.client.send_goal_async(FlyTo.Goal(pose=pose), feedback_callback=self._fb)
        spin_until(node, sent.done, 30.0)
        if not sent.done() or not sent.result().accepted:
            raise RuntimeError('the FlyTo goal was rejected:\n' + planner.output())
        print(f'FlyTo goal {np.round(goal, 3).tolist()} accepted')
        self.result = sent.result().get_result_async()

    def _fb(self, msg) -> None:
        f = msg.feedback
        now = time.monotonic()
        if now - self.printed >= 2.0:
            self.printed = now
            print(f'  FlyTo feedback: status {f.status}, {f.distance_remaining:.2f} m and '
                  f'{f.estimated_time_remaining:.1f} s remaining', flush=True)

    def done(self) -> bool:
        return self.result.done()

    def reached(self) -> bool:
        return self.result.done() and self.result.result().result.code == self.REACHED

    def report(self) -> None:
        if not self.result.done():
            print('  FlyTo result         none (time is up)')
            return
        r = self.result.result().result
        print(f'  FlyTo result          {self.codes.get(r.code, r.code)}: {r.message} '
              f'(position error {r.position_error:.2f} m)')


def with_flags(demo: dict, args) -> dict:
    """The demo's node parameters, then those of the SetParameter flags (sim_pkg.stack)."""
    flags = overrides(args)
    return {n: {**demo.get(n, {}), **flags.get(n, {})} for n in {**demo, **flags}}


def fleet_layout(layout: str, n: int, world: str) -> list[dict]:
    """The vehicles of `--drones n` as a fleet file has them: name, start, goal [m, map]."""
    if world not in CROSSINGS:
        raise ValueError(f'--drones has layouts for {", ".join(CROSSINGS)}; use --fleet FILE '
                         f'for {world}')
    centre, radius = np.array(CROSSINGS[world][0]), CROSSINGS[world][1]
    out = []
    for k in range(n):
        if layout == 'crossing':
            # each one CROSSING_STAGGER m farther out than the one before: they reach the
            # centre one after the other (a symmetric start would meet in a symmetric deadlock)
            a = 2.0 * np.pi * k / n
            offset = (radius + CROSSING_STAGGER * k) * np.array([np.cos(a), np.sin(a), 0.0])
            start, goal = centre + offset, centre - offset
        else:
            lane = centre + [-0.5 * LANE_LENGTH, (k - 0.5 * (n - 1)) * LANE_SPACING, 0.0]
            start, goal = lane, lane + [LANE_LENGTH, 0.0, 0.0]
        out.append({'name': f'drone{k + 1}', 'start': np.round(start, 6).tolist(),
                    'goal': np.round(goal, 6).tolist()})
    return out


class SetNamed(SetParameter):
    """``--set NODE.NAME=VALUE`` (VALUE read as YAML): any parameter of the simulator, the
    planner or the NMPC (campaign replays pass a flight's overrides this way)."""

    def __call__(self, parser, namespace, values, option_string=None):
        key, eq, value = values.partition('=')
        node, dot, name = key.partition('.')
        if not (eq and dot and name) or node not in (SIM, PLANNER, NMPC_NODE):
            parser.error(f'{option_string} {values!r}: expected NODE.NAME=VALUE with NODE one '
                         f'of {SIM}, {PLANNER}, {NMPC_NODE}')
        found = dict(getattr(namespace, 'node_overrides', {}))
        found[node] = {**found.get(node, {}), name: yaml.safe_load(value)}
        namespace.node_overrides = found


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--world', default='paper_obstacles', help='built-in world or world file')
    ap.add_argument('--goal', type=float, nargs=3, metavar=('X', 'Y', 'Z'),
                    help="goal in map (ENU) [m]; default: the world's goal")
    ap.add_argument('--set', action=SetNamed, metavar='NODE.NAME=VALUE',
                    help=f'a parameter of {SIM}, {PLANNER} or {NMPC_NODE} (VALUE in YAML), e.g. '
                    f'{NMPC_NODE}.v_cruise=1.5; campaign replays use it')
    ap.add_argument('--clock', choices=('lockstep', 'real_time'), default='lockstep')
    ap.add_argument('--disturbance', action=SetParameter, dest=f'{SIM}.disturbance',
                    choices=profile_names(), help='disturbance profile of the simulator '
                    '(sim_pkg/config/disturbance_profiles.yaml; default calm)')
    ap.add_argument('--duration', type=float, default=60.0, help='simulated seconds at most')
    ap.add_argument('--namespace', default='', help='e.g. /drone1 (every node is remapped)')
    ap.add_argument('--out', type=Path, help='bag folder (default bags/runs/<world>_<time>)')
    ap.add_argument('--no-figures', action='store_true')
    ap.add_argument('--uncompiled', action=SetParameter, nargs=0, const={NMPC_NODE: {
        'compiled': False}}, help='NMPC without the compiled solver')
    ap.add_argument('--spiral', action='store_true',
                    help="the paper's Section 4.1: helix reference in 'empty', no planner")
    ap.add_argument('--netns', action='append', default=[], metavar='NODE=NAMESPACE',
                    help='run NODE (quadrotor_sim, hlt_planner, nmpc_controller, bag_record) '
                         'in that network namespace, e.g. another "host" (tools/netns.py)')
    ap.add_argument('--fly-to', action='store_true',
                    help="send the goal as a FlyTo action goal (planner_pkg's fly_to) after the "
                         "start, print its feedback and result (default: the planner's goal "
                         'parameter, planned at step 0)')
    ap.add_argument('--drones', type=int, metavar='N',
                    help='a fleet of N drones (drone1..N) in one simulator, see --layout')
    ap.add_argument('--layout', choices=('crossing', 'lanes'), default='crossing',
                    help='--drones: on a circle swapping places through its centre, or in '
                         'parallel lanes')
    ap.add_argument('--fleet', type=Path, help='fleet file (YAML): vehicles with name, start, '
                                               'goal')
    ap.add_argument('--no-bag', action='store_true', help='fleet: no recorder (benchmarks)')
    ap.add_argument('--no-map', action='store_true',
                    help='no map_cloud: the planner and the NMPC know only what the sensor sees')
    ap.add_argument('--sensor', choices=SENSOR_MODELS, default='surface',
                    help="the simulator's obstacle sensor (sensor_model); a depth_camera looks "
                    'along the heading the NMPC holds, so the vehicle then starts facing the goal')
    ap.add_argument('--lookahead', type=float, default=FLEET_LOOKAHEAD, metavar='S',
                    help="fleet: the simulator's vehicle_lookahead [s]")
    ap.add_argument('--cloud-rate', type=float, default=FLEET_CLOUD_RATE, metavar='HZ',
                    help="fleet: the simulator's obstacles_rate [Hz]")
    args = ap.parse_args()
    if args.drones or args.fleet:
        return fly_fleet(args)
    hosts = dict(item.split('=', 1) for item in args.netns)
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
    prefix = args.namespace.rstrip('/') + '/' if args.namespace else ''
    sim_time = args.clock == 'lockstep'
    # the goal as the planner's parameter: planned from the state of step 0, the same in every
    # run (a goal_pose message would arrive at a time that depends on the machine); with
    # --fly-to it comes as a FlyTo action goal once the simulator runs
    origin = world.start if world.start is not None else np.array([0.0, 0.0, 1.0])
    facing = ({'initial_yaw': float(np.arctan2(goal[1] - origin[1], goal[0] - origin[0]))}
              if args.sensor == 'depth_camera' else {})
    # a ray-cast sensor sees first surfaces: the planner's and the NMPC's maps clear along rays
    map_update = 'points' if args.sensor == 'surface' else 'rays'
    demo = {SIM: {**DEMO_SIM, 'sensor_model': args.sensor, 'publish_map': not args.no_map,
                  **facing},
            NMPC_NODE: {'spiral_duration': args.duration, 'map_update': map_update,
                        'mode': 'spiral' if args.spiral else 'path'}}
    if not args.spiral:
        demo[PLANNER] = {'use_goal_param': not args.fly_to, 'plan_without_map': args.no_map,
                         'map_update': map_update}
    specs = {s.name: s for s in stack(args.world, goal.tolist(), args.clock,
                                      namespace=args.namespace, planner=not args.spiral,
                                      overrides=with_flags(demo, args))}

    rclpy.init()
    node = rclpy.create_node('demo_monitor')
    flight = Flight(node, prefix, dt=DT, sim_time=sim_time)
    procs: list[RosProcess] = []

    def start(spec: NodeSpec, **kw):
        prefix = ['ip', 'netns', 'exec', hosts[spec.name]] if spec.name in hosts else None
        p = launch(spec, logs, prefix=prefix, **kw)
        procs.append(p)
        return p

    def wait(what: str, condition, proc: RosProcess, timeout: float) -> None:
        """Spin until `condition` holds; an error naming `what` if the process died first."""
        if not spin_until(node, lambda: condition() or proc.proc.poll() is not None, timeout) \
                or not condition():
            raise RuntimeError(f'{what}:\n' + proc.output())

    try:
        # The recorder first, then the simulator, paused: nothing steps (in lockstep it
        # re-announces step 0) until every node is up and the recorder has subscribed to every
        # topic, so the bag holds the flight from step 0.
        recorder = start(NodeSpec('sim_pkg', 'bag_record', params={
            'use_sim_time': sim_time, 'compression': 'zstd'}, namespace=args.namespace),
                         args=[out])
        wait('the recorder did not start', lambda: flight.recorder, recorder, 20.0)
        sim = start(specs[SIM])
        wait('the simulator did not start', lambda: flight.odom, sim, 30.0)
        # planner and NMPC are managed nodes: started unconfigured, then brought up in the
        # stack's order (its lifecycle manager's; the demo does what that manager does)
        managed = [start(specs[n]) for n in (PLANNER, NMPC_NODE) if n in specs]
        planner, nmpc = managed[0], managed[-1]
        try:
            bring_up(node, managed_nodes(list(specs.values()), args.namespace), timeout=600.0)
        except (RuntimeError, TimeoutError) as exc:
            raise RuntimeError(f'lifecycle bring-up: {exc}:\n' +
                               ''.join(p.output() for p in managed)) from exc
        if not args.spiral and not args.fly_to:
            wait('the planner did not plan', lambda: flight.results(), planner, 60.0)
            result = flight.results()[-1]
            spin_until(node, lambda: flight.paths, 5.0)
            print(f'goal {goal.tolist()} in {args.world}: planner {result.algorithm}: '
                  f'{PLANNER_CODES.get(result.result, result.result)}, '
                  f'{len(flight.paths[-1].poses) if flight.paths else 0} waypoints')
            if result.result not in (PlannerStatus.SUCCESS, PlannerStatus.SUCCESS_SNAPPED):
                raise RuntimeError('no path to fly:\n' + planner.output())
        wait('the NMPC did not start', lambda: flight.mpc, nmpc, 600.0)
        # lockstep: every topic of step 0 is in the bag (the paused simulator re-announces the
        # step and every node answers it again), so the recording holds the flight from its
        # first step; real time (nothing is published while paused): subscribed to every topic
        needed = [(prefix or '/') + t for t in STEP_TOPICS
                  if not (args.spiral and t in PLANNER_TOPICS)]
        received, subscribed = (['/clock'] + needed, []) if sim_time else ([], needed)
        wait('the recorder did not subscribe to every topic of the stack',
             lambda: recorder_ready(flight.recorder[-1] if flight.recorder else None, received,
                                    subscribed), recorder, 30.0)
        if args.spiral:
            print(f'spiral (Section 4.1) for {args.duration} s in the empty world')
        wall0 = time.monotonic()
        refused = [r.reason for r in set_parameters(node, f'{prefix or "/"}quadrotor_sim',
                                                    {'paused': False}) if not r.successful]
        if refused:
            raise RuntimeError(f'the simulator refused to start: {refused}')
        action = FlyToClient(node, prefix, goal, planner) if args.fly_to else None

        steps_max = int(round(args.duration / DT))
        next_print = 0.0
        deadline = time.monotonic() + 60.0 + 4.0 * args.duration
        while (not (action.done() if action else flight.goal_reached())
               and flight.last_step < steps_max and time.monotonic() < deadline):
            rclpy.spin_once(node, timeout_sec=0.05)
            if flight.odom and flight.last_step * DT >= next_print and flight.sim and flight.mpc:
                k = flight.last_step
                p = flight.odom[k].pose.pose.position
                s = flight.sim[max(flight.sim)]
                m = flight.mpc[max(flight.mpc)]
                to_goal = float(np.linalg.norm(np.array([p.x, p.y, p.z]) - goal))
                dist = '' if args.spiral else f'  to goal {to_goal:5.2f} m'
                print(f'  t={k * DT:5.1f} s  p=({p.x:6.2f},{p.y:6.2f},{p.z:5.2f}) m{dist}  '
                      f'clearance {min(s.clearance, 99.0):5.2f} m  solve {m.solve_time_ms:4.1f} ms'
                      f'  status {m.status}', flush=True)
                next_print = k * DT + 2.0
        if action is not None:
            action.report()
            # REACHED follows the NMPC's GOAL_REACHED, which may still be queued for us: the
            # verdict below judges the last mpc_status we took
            if action.reached():
                spin_until(node, flight.goal_reached, 30.0)
    except (RuntimeError, TimeoutError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        for p in procs:
            p.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    except BaseException:      # a bug or Ctrl-C: no node is left running (they have sessions)
        for p in procs:
            p.stop()
        raise
    wall = time.monotonic() - wall0
    # the simulator first (nothing steps any more), the recorder last (it drains what is sent)
    codes = {p.name: p.stop()[0] for p in [procs[1], *procs[2:][::-1], procs[0]]}
    node.destroy_node()
    rclpy.try_shutdown()
    ok = summarise(flight, None if args.spiral else goal, out, wall, codes)
    if not args.no_figures:
        figs = subprocess.run([str(executable('sim_pkg', 'plot_run')), str(out)],
                              capture_output=True, text=True)
        print(figs.stdout.strip() or figs.stderr.strip())
    return 0 if ok else 1


def fly_fleet(args) -> int:
    """The fleet flight: one simulator (vehicles = the drones), per drone a planner and an NMPC
    under /<name>; progress and summary per drone, and the fleet's minimum distance."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if args.clock != 'lockstep' or args.spiral or args.namespace or args.netns:
        print('error: a fleet flies in lockstep, without --spiral, --namespace, --netns',
              file=sys.stderr)
        return 2
    try:
        fleet = (read_fleet_file(args.fleet) if args.fleet
                 else fleet_layout(args.layout, args.drones, args.world))
    except (OSError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    names = [v['name'] for v in fleet]
    goals = {v['name']: np.array(v['goal'], dtype=float) for v in fleet}
    # the planner maps the static world only (static_obstacles: its map keeps every voxel it
    # senses, moving drones would leave walls); the NMPC's obstacles hold the other drones
    specs = stack(args.world, fleet=fleet, lookahead=args.lookahead, overrides=with_flags({
        SIM: {**DEMO_SIM, 'obstacles_rate': args.cloud_rate},
        NMPC_NODE: {'mode': 'path'}}, args))
    out = args.out or REPO / 'bags' / 'runs' / f'fleet{len(fleet)}_{datetime.now():%Y%m%d_%H%M%S}'
    out.parent.mkdir(parents=True, exist_ok=True)
    logs = out.parent / f'{out.name}_logs'
    logs.mkdir(parents=True, exist_ok=True)

    rclpy.init()
    node = rclpy.create_node('demo_monitor')
    flights = {n: Flight(node, f'/{n}/', dt=DT, sim_time=True) for n in names}
    recording: list[DiagnosticStatus] = []
    node.create_subscription(DiagnosticStatus, '/bag_record/recording', recording.append,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    procs: list[tuple[str, RosProcess]] = []

    def start(spec: NodeSpec, **kw):
        p = launch(spec, logs, **kw)
        procs.append((spec.fqn.lstrip('/'), p))
        return p

    def wait(what, condition, proc, timeout):
        if not spin_until(node, lambda: condition() or proc.proc.poll() is not None, timeout) \
                or not condition():
            raise RuntimeError(f'{what}:\n' + proc.output())

    try:
        if not args.no_bag:
            recorder = start(NodeSpec('sim_pkg', 'bag_record', params={
                'use_sim_time': True, 'compression': 'zstd'}), args=[out])
            wait('the recorder did not start', lambda: recording, recorder, 20.0)
        sim = start(specs[0])
        wait('the simulator did not start', lambda: all(f.odom for f in flights.values()), sim,
             30.0)
        # the demo brings the managed nodes up itself, in their managers' order
        started = {(s.namespace, s.name): start(s) for s in specs[1:] if s.name != MANAGER}
        planners = {n: started[f'/{n}', PLANNER] for n in names}
        nmpcs = {n: started[f'/{n}', NMPC_NODE] for n in names}
        try:       # the first NMPC's configure builds the compiled solver if need be
            bring_up(node, [m for n in names for m in managed_nodes(specs, f'/{n}')], 600.0)
        except (RuntimeError, TimeoutError) as exc:
            raise RuntimeError(f'lifecycle bring-up: {exc}:\n' +
                               ''.join(p.output() for p in started.values())) from exc
        for n in names:
            wait(f'the planner of {n} did not plan', lambda: flights[n].results(), planners[n],
                 60.0)
            result = flights[n].results()[-1]
            spin_until(node, lambda: flights[n].paths, 5.0)
            print(f'{n}: goal {goals[n].tolist()}: planner {result.algorithm}: '
                  f'{PLANNER_CODES.get(result.result, result.result)}, '
                  f'{len(flights[n].paths[-1].poses) if flights[n].paths else 0} waypoints')
            if result.result not in (PlannerStatus.SUCCESS, PlannerStatus.SUCCESS_SNAPPED):
                raise RuntimeError(f'no path to fly for {n}:\n' + planners[n].output())
        for n in names:
            wait(f'the NMPC of {n} did not start', lambda: flights[n].mpc, nmpcs[n], 120.0)
        if not args.no_bag:
            needed = ['/clock'] + [f'/{n}/{t}' for n in names for t in STEP_TOPICS]
            wait('the recorder did not subscribe to every topic of the fleet',
                 lambda: recorder_ready(recording[-1] if recording else None, needed, []),
                 recorder, 60.0)
        print(f'fleet of {len(names)}: ' + ', '.join(
            f'{n} {np.round(v["start"], 2).tolist()} -> {goals[n].tolist()}'
            for n, v in zip(names, fleet)), flush=True)
        wall0 = time.monotonic()
        refused = [r.reason for r in set_parameters(node, '/quadrotor_sim', {'paused': False})
                   if not r.successful]
        if refused:
            raise RuntimeError(f'the simulator refused to start: {refused}')
        steps_max = int(round(args.duration / DT))
        next_print = 0.0
        deadline = time.monotonic() + 60.0 + 10.0 * len(names) * args.duration
        # the flight: the EventsExecutor (rclpy.spin_once rebuilds a wait set of every
        # subscription, 6 per drone, at each of the ~40 messages of a step)
        flying = make_executor()
        flying.add_node(node)
        while (not all(f.goal_reached() for f in flights.values())
               and min(f.last_step for f in flights.values()) < steps_max
               and time.monotonic() < deadline):
            flying.spin_once(timeout_sec=0.05)
            k = min(f.last_step for f in flights.values())
            if k * DT >= next_print and all(f.sim for f in flights.values()):
                parts = []
                for n, f in flights.items():
                    p = f.odom[k].pose.pose.position if k in f.odom else None
                    if p is not None:
                        d = np.linalg.norm(np.array([p.x, p.y, p.z]) - goals[n])
                        parts.append(f'{n} to goal {d:5.2f} m')
                s = flights[names[0]].sim.get(k)
                fleet_d = f'  min distance {s.fleet_min_distance:5.2f} m' if s else ''
                print(f'  t={k * DT:5.1f} s  ' + ', '.join(parts) + fleet_d, flush=True)
                next_print = k * DT + 2.0
        flying.remove_node(node)
    except (RuntimeError, TimeoutError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        for _label, p in procs:
            p.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    wall = time.monotonic() - wall0
    stop_order = [x for x in procs if x[0] == 'quadrotor_sim'] + [
        x for x in procs[::-1] if x[0] not in ('quadrotor_sim', 'bag_record')] + [
        x for x in procs if x[0] == 'bag_record']
    codes = {label: p.stop()[0] for label, p in stop_order}
    node.destroy_node()
    rclpy.try_shutdown()
    ok = summarise_fleet(flights, goals, None if args.no_bag else out, wall, codes)
    if not args.no_figures and not args.no_bag:
        for n in names:
            figs = subprocess.run([str(executable('sim_pkg', 'plot_run')), str(out), '--ns',
                                   f'/{n}', '--out', str(out.parent / f'{out.name}_{n}_figures')],
                                  capture_output=True, text=True)
            print(figs.stdout.strip() or figs.stderr.strip())
    return 0 if ok else 1


def summarise_fleet(flights: dict, goals: dict, bag, wall: float, codes: dict) -> bool:
    """Per drone the summary of `summarise`, then the fleet: smallest distance between any two
    drones (centres, and bodies: minus 2 arm lengths), vehicle collisions, wall / sim."""
    ok = True
    for n, f in flights.items():
        print(f'\n{n}', end='')
        mine = {k: c for k, c in codes.items() if k.startswith(f'{n}/')}
        ok &= summarise(f, goals[n], bag, wall, mine)
    steps = sorted(set.intersection(*(set(f.sim) for f in flights.values())))
    first = next(iter(flights.values()))
    distance = min(first.sim[k].fleet_min_distance for k in steps)
    collisions = sum(f.sim[max(f.sim)].vehicle_collision_count for f in flights.values())
    t_end = max(max(f.odom) for f in flights.values()) * DT
    print('\nfleet')
    print(f'  drones                {len(flights)}; goals reached '
          f'{sum(f.goal_reached() for f in flights.values())} of {len(flights)}')
    print(f'  min distance          {distance:.3f} m between centres, '
          f'{distance - 2.0 * MODEL.arm_length:.3f} m between bodies (arm length '
          f'{MODEL.arm_length} m); vehicle collisions {collisions}')
    print(f'  wall / sim            {wall:.1f} s wall for {t_end:.2f} s simulated '
          f'(wall / sim = {wall / max(t_end, 1e-9):.2f})')
    print(f'  exit codes            {codes}')
    return ok and collisions == 0 and all(c == 0 for c in codes.values())


def summarise(flight: Flight, goal, bag: Path, wall: float, codes: dict) -> bool:
    """Print the flight summary, judged from the true state (true_odom; odom when a simulator
    does not publish it); True when it went well (goal reached, no collision, clean exits, no
    bound violated)."""
    states = flight.truth or flight.odom
    steps = sorted(set(states) & set(flight.sim))
    pos = np.array([[states[k].pose.pose.position.x, states[k].pose.pose.position.y,
                     states[k].pose.pose.position.z] for k in steps])
    flown = float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1))) if len(pos) > 1 else 0.0
    paths = [np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z]
                       for q in m.poses]) for m in flight.paths]
    planned = (float(np.linalg.norm(np.diff(paths[-1], axis=0), axis=1).sum())
               if paths and len(paths[-1]) > 1 else float('nan'))
    clearance = min(flight.sim[k].clearance for k in steps)
    collisions = flight.sim[steps[-1]].collision_count
    mpc = [flight.mpc[k] for k in sorted(flight.mpc)]
    err = np.array([[m.tracking_error.x, m.tracking_error.y, m.tracking_error.z] for m in mpc])
    solve = np.array([m.solve_time_ms for m in mpc])
    du = np.array([np.abs(np.array(flight.sim[k].applied_thrust) - HOVER).max() for k in steps])
    twists = [states[k].twist.twist for k in steps]       # body frame (FLU), as bounded
    v = np.array([max(abs(t.linear.x), abs(t.linear.y), abs(t.linear.z)) for t in twists])
    w = np.array([max(abs(t.angular.x), abs(t.angular.y), abs(t.angular.z)) for t in twists])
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
    if flight.wind:
        wind = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in flight.wind.values()])
        speed = np.linalg.norm(wind, axis=1)
        print(f'  wind (map ENU)        mean {np.round(wind.mean(axis=0), 2).tolist()} m/s, speed '
              f'mean {speed.mean():.2f}, max {speed.max():.2f} m/s')
    e_max = np.abs(err).max(axis=0)
    print(f'  max tracking error    x {e_max[0]:.3f}  y {e_max[1]:.3f}  z {e_max[2]:.3f} m '
          f"(bound {LIMITS['err']})")
    print(f'  bounds                max |du| {du.max():.3f} N, |v| {v.max():.3f} m/s, |omega| '
          f'{w.max():.3f} rad/s; violations {violations}; steps with slack {slack_steps}')
    p50, p95, p99 = np.percentile(solve, [50, 95, 99])
    print(f'  NMPC solve time       median {p50:.2f}, p95 {p95:.2f}, p99 {p99:.2f}, '
          f'max {solve.max():.2f} ms over {len(solve)} steps')
    print(f'  exit codes            {codes}')
    print(f'  bag                   {bag}')
    return (reached and collisions == 0 and all(c == 0 for c in codes.values())
            and not any(violations.values()))


if __name__ == '__main__':
    sys.exit(main())
