"""Closed-loop scenarios for the NMPC without ROS: references, obstacle worlds and the loop, with
sim_pkg's simulator (``QuadrotorSimulator``, RK4 with 10 substeps, the same plant as the
simulator node) as the plant.

``run_closed_loop`` drives a bare solve(x, x_ref, obstacles) (the NMPC or a baseline) along a
time-indexed reference; ``run_control_loop`` drives the node's own step
(``mpc_pkg.control_loop.ControlLoop``: reference manager, obstacle memory, NMPC, safety layer)
with an optional fault on the estimate. Worlds and references are defined in map (ENU) with
sim_pkg's primitives and ``mpc_pkg.reference``; the logs are in the model frames (NED/FRD).
Used by the tests and by mpc_pkg/benchmarks/benchmark_nmpc.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from mpc_pkg.control_loop import ControlLoop
from mpc_pkg.reference import TimedPath, helix, model_reference
from mpc_pkg.tracking import ReferenceManager
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import POSITION, STATE_SIZE, VELOCITY
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds import Sphere, World

Reference = Callable[[np.ndarray], np.ndarray]   # times (n,) [s] -> model states (n, 12)
NORTH = math.pi / 2.0       # ENU heading of the model's psi = 0 [rad]


def _states(pos_enu: np.ndarray, vel_enu: np.ndarray) -> np.ndarray:
    """Model reference states, heading north (psi = 0)."""
    return model_reference(pos_enu, vel_enu, NORTH)


def helix_reference(start=(0.0, 0.0, 2.0), radius: float = 4.0, speed: float = 2.0,
                    climb_rate: float = 0.5) -> Reference:
    """The paper's Section 4.1 spiral (reference.helix): circle of `radius` [m] at `speed` [m/s]
    (horizontal), climbing at `climb_rate` [m/s], starting at `start` (map) moving north,
    clockwise seen from above, heading north (with gamma = 2.17 mm the yaw authority is small:
    Q = I, R = I barely turns the nose)."""
    center = np.asarray(start, dtype=float) + [radius, 0.0, 0.0]
    rate = speed / radius                      # angular speed about the helix axis [rad/s]

    def reference(t: np.ndarray) -> np.ndarray:
        return _states(*helix(t, center, radius, -rate, climb_rate, phase=math.pi))
    return reference


def polyline_reference(waypoints, speed: float) -> Reference:
    """Constant `speed` [m/s] along straight segments through `waypoints` (map), heading north;
    holds the last waypoint at the end."""
    wp = np.asarray(waypoints, dtype=float)
    seg = np.diff(wp, axis=0)
    length = np.linalg.norm(seg, axis=1)
    s_knots = np.concatenate([[0.0], np.cumsum(length)])

    def reference(t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = np.clip(speed * t, 0.0, s_knots[-1])
        i = np.clip(np.searchsorted(s_knots, s, side='right') - 1, 0, len(seg) - 1)
        direction = seg[i] / length[i, None]
        pos = wp[i] + direction * (s - s_knots[i])[:, None]
        vel = np.where((speed * t < s_knots[-1])[:, None], speed * direction, 0.0)
        return _states(pos, vel)
    return reference


def open_world(obstacles=(), name: str = 'open') -> World:
    """A large flight volume (map) with the given sim_pkg primitives."""
    return World(name, (-100.0, -100.0, -10.0), (100.0, 100.0, 100.0), tuple(obstacles))


@dataclass(frozen=True)
class Scenario:
    """A reference, a start state, the world the simulator flies in and its obstacle cloud
    (NED points as the sensor reports them, may be empty)."""

    name: str
    reference: Reference
    x0: np.ndarray
    obstacles: np.ndarray
    duration: float                 # [s]
    world: World = field(default_factory=open_world)


def _hover_start(reference: Reference) -> np.ndarray:
    x0 = reference(np.array([0.0]))[0]
    x0[VELOCITY] = 0.0
    return x0


def spiral_scenario(duration: float = 20.0) -> Scenario:
    """Helix of radius 4 m at 2 m/s climbing 0.5 m/s, no obstacles; start hovering on it."""
    ref = helix_reference()
    return Scenario('spiral', ref, _hover_start(ref), np.empty((0, 3)), duration)


def obstacle_scenario(duration: float = 20.0) -> Scenario:
    """After the paper's Fig. 5: a piecewise-linear path at 1.5 m/s with four spheres on or next
    to it (each passable within the 2.5 m tracking bound with 1 m clearance); the cloud is their
    surface 0.25 m apart."""
    waypoints = [(0.0, 0.0, 2.0), (0.0, 12.0, 3.0), (8.0, 20.0, 4.0), (8.0, 26.0, 4.0)]
    world = open_world([Sphere((0.4, 4.0, 2.3), 0.8), Sphere((-0.6, 8.5, 2.7), 1.0),
                        Sphere((3.4, 15.0, 3.4), 0.9), Sphere((7.6, 22.0, 4.0), 0.8)],
                       'obstacle_course')
    ref = polyline_reference(waypoints, 1.5)
    cloud = frames.enu_to_ned(world.surface_points(0.25))
    return Scenario('obstacles', ref, _hover_start(ref), cloud, duration, world)


@dataclass(frozen=True)
class PaperFlight:
    """The ingredients of the paper_obstacles scenario, in the map frame (ENU) [m]."""

    world: object                   # sim_pkg.sim.worlds.World
    waypoints: np.ndarray           # HLT* waypoints (n, 3)
    timed: TimedPath                # the smoothed, time-parametrised path
    grid: object                    # the planner's inflated map the smoothing was checked on


def paper_flight(d_safe: float = 1.0, resolution: float = 0.25) -> PaperFlight:
    """Section 4.2 without ROS, as the stack plans it: the world's surface points (the
    simulator's map_cloud, 0.25 m apart) planned on by the planner node's own Replanner
    (planner_pkg.replanner.plan_on_cloud: its map, bounds, ground and HLT* defaults) from the
    world's start to its goal, then the NMPC node's smoothing (ReferenceManager.prepare_path,
    corners checked on the same inflated map) and speed profile (its defaults: 2 m/s)."""
    from mpc_pkg.nmpc_params import NmpcParameters
    from planner_pkg.replanner import plan_on_cloud
    from core_pkg.geometry.segment_check import segment_free
    from sim_pkg.sim.worlds import load_world
    world = load_world('paper_obstacles')
    # the planner node's map and plan (Replanner with the node's defaults)
    out = plan_on_cloud(world.surface_points(0.25), world.start, world.goal, d_safe=d_safe,
                        resolution=resolution)
    if not out.ok:
        raise RuntimeError(f'paper_obstacles: the planner found no path: {out.message}')
    grid = out.grid
    # the NMPC node's smoothing and timing (ReferenceManager with the node's defaults)
    prepared = ReferenceManager(NmpcParameters(d_safe=d_safe)).prepare_path(
        out.waypoints, world.start, np.zeros(3),
        lambda a, b: segment_free(grid, a, b, outside_blocked=False))
    return PaperFlight(world, np.asarray(out.waypoints), prepared.timed, grid)


def paper_obstacles_scenario(duration: Optional[float] = None) -> Scenario:
    """The paper's Section 4.2 flight in sim_pkg's paper_obstacles world (paper_flight()),
    converted to the model frame; the obstacle cloud is the world's surface at 0.25 m, as the
    simulator's sensor reports it. Default duration: the reference's, plus 2 s of hover."""
    flight = paper_flight()
    timed = flight.timed

    def reference(t: np.ndarray) -> np.ndarray:
        pos, vel = timed.sample(t)
        return model_reference(pos, vel, 0.0)
    x0 = reference(np.array([0.0]))[0]
    cloud = frames.enu_to_ned(flight.world.surface_points(0.25))
    return Scenario('paper_obstacles', reference, x0, cloud,
                    duration if duration is not None else timed.duration + 2.0, flight.world)


@dataclass
class ClosedLoopLog:
    """Per-step record of a closed-loop run (k = 0..steps-1; x has steps + 1 rows)."""

    t: np.ndarray
    x: np.ndarray                   # simulated states (steps+1, 12), NED/FRD
    p_ref: np.ndarray               # reference position at each state's time (steps+1, 3)
    du: np.ndarray                  # applied thrust offsets (steps, 4) [N]
    status: np.ndarray              # (steps,) int
    solve_ms: np.ndarray            # (steps,)
    iterations: np.ndarray          # (steps,)
    max_slack: np.ndarray           # (steps,)
    obstacle_distance: np.ndarray   # min distance to the cloud per state (steps+1,), inf if none
    extra: dict = field(default_factory=dict)

    @property
    def tracking_error(self) -> np.ndarray:
        """p - p_ref per state (steps+1, 3) [m]."""
        return self.x[:, POSITION] - self.p_ref


def run_closed_loop(solve: Callable, scenario: Scenario, steps: Optional[int] = None,
                    dt: float = 0.05, horizon: int = 25, substeps: int = 10,
                    params: QuadrotorParams = QuadrotorParams()) -> ClosedLoopLog:
    """Close the loop: each step solve(x, x_ref (N, 12), obstacles) -> result with .du,
    .status, .solve_time_ms, .sqp_iterations, .max_slack; the thrust u_eq + du is applied for dt
    by the simulator (QuadrotorSimulator in scenario.world, `substeps` RK4 steps)."""
    steps = int(round(scenario.duration / dt)) if steps is None else steps
    sim = QuadrotorSimulator(params, scenario.world, scenario.x0, dt, substeps)
    xs, dus, status, ms, its, slack = [sim.state.copy()], [], [], [], [], []
    for k in range(steps):
        t = k * dt
        x_ref = scenario.reference(t + dt * np.arange(1, horizon + 1))
        res = solve(sim.state.copy(), x_ref, scenario.obstacles)
        du = np.asarray(res.du, dtype=float)
        sim.set_command(params.hover_thrust + du)
        sim.step()
        xs.append(sim.state.copy())
        dus.append(du)
        status.append(int(res.status))
        ms.append(res.solve_time_ms)
        its.append(res.sqp_iterations)
        slack.append(res.max_slack)
    xs = np.array(xs)
    t = dt * np.arange(steps + 1)
    if len(scenario.obstacles):
        diff = xs[:, None, POSITION] - scenario.obstacles[None, :, :]
        dist = np.sqrt(np.einsum('ijk,ijk->ij', diff, diff)).min(axis=1)
    else:
        dist = np.full(steps + 1, np.inf)
    return ClosedLoopLog(t=t, x=xs, p_ref=scenario.reference(t)[:, POSITION], du=np.array(dus),
                         status=np.array(status), solve_ms=np.array(ms),
                         iterations=np.array(its), max_slack=np.array(slack),
                         obstacle_distance=dist)


@dataclass
class LoopLog:
    """Per-step record of run_control_loop (k = 0..steps-1; x_true has steps + 1 rows)."""

    x_true: np.ndarray              # the simulator's (true) states (steps+1, 12), NED/FRD
    thrust: np.ndarray              # (steps, 4) commanded [N]
    status: np.ndarray              # (steps,) NmpcStatus
    p_ref: np.ndarray               # (steps, 3) reference position now, map [m]
    events: list                    # (step, text) of the loop's warnings

    @property
    def altitude(self) -> np.ndarray:
        """True height above the ground plane (map z) [m], per state."""
        return frames.ned_to_enu(self.x_true[:, POSITION])[:, 2]


def estimate(x: np.ndarray, offset_enu=(0.0, 0.0, 0.0)) -> tuple:
    """(x, position, velocity, yaw) the node hands the loop for the true state x, shifted by
    offset_enu [m] in map (a fake estimator error), as odometry_state() would give them."""
    x = np.asarray(x, dtype=float).copy()
    x[POSITION] = x[POSITION] + frames.enu_to_ned(np.asarray(offset_enu, dtype=float))
    pos, quat, lin, _ = frames.model_state_to_ros(x)
    velocity = frames.quaternion_to_matrix(quat) @ lin
    r = frames.quaternion_to_matrix(quat)
    return x, pos, velocity, math.atan2(r[1, 0], r[0, 0])


def run_control_loop(loop: ControlLoop, sim: QuadrotorSimulator, steps: int,
                     offset: Optional[Callable[[int], tuple]] = None,
                     before_step: Optional[Callable[[int], None]] = None,
                     control: Optional[Callable[[int], object]] = None,
                     after_step: Optional[Callable[[int, object], None]] = None) -> LoopLog:
    """The node's step in closed loop with the simulator: each step the estimate (true state
    plus offset(k), map [m]) goes to loop.step, its thrust to the simulator for dt.
    control(k): the step's StepOutput instead (a loop fed by sensors); after_step(k, out):
    called once the simulator has stepped."""
    xs, thrust, status, p_ref, events = [sim.state.copy()], [], [], [], []
    for k in range(steps):
        if before_step is not None:
            before_step(k)
        if control is not None:
            out = control(k)
        else:
            shift = (0.0, 0.0, 0.0) if offset is None else offset(k)
            out = loop.step(*estimate(sim.state, shift))
        if out.event:
            events.append((k, out.event))
        sim.set_command(out.thrust)
        sim.step()
        xs.append(sim.state.copy())
        thrust.append(out.thrust)
        status.append(out.status)
        p_ref.append(out.reference_position)
        if after_step is not None:
            after_step(k, out)
    return LoopLog(np.array(xs), np.array(thrust), np.array(status), np.array(p_ref), events)


def hover_state(position_enu) -> np.ndarray:
    """Model state hovering at position_enu (map) [m], heading north."""
    x = np.zeros(STATE_SIZE)
    x[POSITION] = frames.enu_to_ned(np.asarray(position_enu, dtype=float))
    return x
