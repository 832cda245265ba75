"""Closed-loop scenarios for the NMPC without ROS: references, obstacle clouds and a loop with the
model (sim_pkg.model.quadrotor_model.rk4_step, 10 substeps) in place of the simulator node.

All in the model frames: NED [m], body FRD, ZYX Euler [rad]. Used by the tests and by
mpc_pkg/benchmarks/benchmark_nmpc.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from mpc_pkg.bezier import smooth_waypoints
from mpc_pkg.reference import SpeedLimits, TimedPath, model_reference
from sim_pkg.model import frames
from sim_pkg.model.quadrotor_model import QuadrotorParams, rk4_step, rotation_world_to_body
from sim_pkg.sim.simulator import wrap_angle

Reference = Callable[[np.ndarray], np.ndarray]   # times (n,) [s] -> model states (n, 12)


def level_states(positions: np.ndarray, velocities: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(n, 12) reference states: level attitude with heading yaw [rad] (NED, 0 = north), the
    NED velocity rotated into the body frame, zero rates."""
    n = len(positions)
    out = np.zeros((n, 12))
    out[:, 0:3] = positions
    out[:, 8] = yaw
    for i in range(n):
        r = np.array(rotation_world_to_body(0.0, 0.0, yaw[i]))
        out[i, 3:6] = r @ velocities[i]
    return out


def helix_reference(start=(0.0, 0.0, -2.0), radius: float = 4.0, speed: float = 2.0,
                    climb_rate: float = 0.5) -> Reference:
    """The paper's Section 4.1 spiral: circle of `radius` [m] at `speed` [m/s] (horizontal),
    climbing at `climb_rate` [m/s], starting at `start` (NED) moving north, yaw 0 (with
    gamma = 2.17 mm the yaw authority is small: Q = I, R = I barely turns the nose)."""
    start = np.asarray(start, dtype=float)
    rate = speed / radius                      # angular speed about the helix axis [rad/s]
    center = start + np.array([0.0, radius, 0.0])

    def reference(t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        a = rate * t - math.pi / 2.0           # start at the centre's -y side, moving north
        pos = np.stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a),
                        center[2] - climb_rate * t], -1)
        vel = np.stack([-speed * np.sin(a), speed * np.cos(a), np.full_like(t, -climb_rate)], -1)
        return level_states(pos, vel, np.zeros_like(t))
    return reference


def polyline_reference(waypoints, speed: float) -> Reference:
    """Constant `speed` [m/s] along straight segments through `waypoints` (NED), yaw 0; holds the
    last waypoint at the end."""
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
        return level_states(pos, vel, np.zeros_like(t))
    return reference


def sphere_points(center, radius: float, spacing: float = 0.25) -> np.ndarray:
    """(M, 3) surface points of a sphere about `spacing` [m] apart (Fibonacci lattice)."""
    n = max(12, math.ceil(4.0 * math.pi * radius ** 2 / spacing ** 2))
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    rho = np.sqrt(1.0 - z * z)
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.asarray(center, dtype=float) + radius * np.column_stack(
        [rho * np.cos(phi), rho * np.sin(phi), z])


@dataclass(frozen=True)
class Scenario:
    """A reference, a start state and an obstacle cloud (NED points, may be empty)."""

    name: str
    reference: Reference
    x0: np.ndarray
    obstacles: np.ndarray
    duration: float                 # [s]


def spiral_scenario(duration: float = 20.0) -> Scenario:
    """Helix of radius 4 m at 2 m/s climbing 0.5 m/s, no obstacles; start hovering on it."""
    ref = helix_reference()
    x0 = ref(np.array([0.0]))[0]
    x0[3:6] = 0.0
    return Scenario('spiral', ref, x0, np.empty((0, 3)), duration)


def obstacle_scenario(duration: float = 20.0) -> Scenario:
    """After the paper's Fig. 5: a piecewise-linear path at 1.5 m/s with four sphere clouds on or
    next to it (each passable within the 2.5 m tracking bound with 1 m clearance)."""
    waypoints = [(0.0, 0.0, -2.0), (12.0, 0.0, -3.0), (20.0, 8.0, -4.0), (26.0, 8.0, -4.0)]
    spheres = [((4.0, 0.4, -2.3), 0.8), ((8.5, -0.6, -2.7), 1.0),
               ((15.0, 3.4, -3.4), 0.9), ((22.0, 7.6, -4.0), 0.8)]
    cloud = np.vstack([sphere_points(c, r) for c, r in spheres])
    ref = polyline_reference(waypoints, 1.5)
    x0 = ref(np.array([0.0]))[0]
    x0[3:6] = 0.0
    return Scenario('obstacles', ref, x0, cloud, duration)


@dataclass(frozen=True)
class PaperFlight:
    """The ingredients of the paper_obstacles scenario, in the map frame (ENU) [m]."""

    world: object                   # sim_pkg.sim.worlds.World
    waypoints: np.ndarray           # HLT* waypoints (n, 3)
    timed: TimedPath                # the smoothed, time-parametrised path
    grid: object                    # the planner's inflated map the smoothing was checked on


def paper_flight(d_safe: float = 1.0, resolution: float = 0.25) -> PaperFlight:
    """Section 4.2 without ROS, as the stack plans it: the world's surface points (the
    simulator's map_cloud, 0.25 m apart) on a map built like hlt_planner's (bounds: points,
    start and goal grown by 5 m, not below z = 0; inflated by d_safe), HLT* with the node's
    defaults from the world's start to its goal, then the NMPC node's smoothing (corners checked
    on the same inflated map) and speed profile (default SpeedLimits: 2 m/s cruise)."""
    from planner_pkg.occupancy_map import ObstacleMap, auto_bounds
    from planner_pkg.planner import plan
    from planner_pkg.segment_check import segment_free
    from sim_pkg.sim.worlds import load_world
    world = load_world('paper_obstacles')
    points = world.surface_points(0.25)
    lo, hi = auto_bounds(np.vstack([points, world.start, world.goal]), 5.0, 0.0)
    obstacle_map = ObstacleMap(lo, hi, resolution, d_safe)
    obstacle_map.add_points(points)
    grid = obstacle_map.inflated()
    result = plan(grid, world.start, world.goal, algorithm='hlt_star', snap_radius=1.5,
                  levels=3, cluster_size=2)
    path = smooth_waypoints(result.waypoints,
                            segment_free=lambda a, b: segment_free(grid, a, b,
                                                                   outside_blocked=False))
    return PaperFlight(world, np.asarray(result.waypoints), TimedPath(path, SpeedLimits()), grid)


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
                    duration if duration is not None else timed.duration + 2.0)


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
        return self.x[:, 0:3] - self.p_ref


def run_closed_loop(solve: Callable, scenario: Scenario, steps: Optional[int] = None,
                    dt: float = 0.05, horizon: int = 25, substeps: int = 10,
                    params: QuadrotorParams = QuadrotorParams()) -> ClosedLoopLog:
    """Close the loop: each step solve(x, x_ref (N, 12), obstacles) -> result with .du,
    .status, .solve_time_ms, .sqp_iterations, .max_slack; the thrust u_eq + du is applied for dt
    with RK4 (substeps), and phi, psi are wrapped to [-pi, pi) as the simulator does."""
    steps = int(round(scenario.duration / dt)) if steps is None else steps
    x = scenario.x0.copy()
    xs, dus, status, ms, its, slack = [x.copy()], [], [], [], [], []
    for k in range(steps):
        t = k * dt
        x_ref = scenario.reference(t + dt * np.arange(1, horizon + 1))
        res = solve(x, x_ref, scenario.obstacles)
        du = np.asarray(res.du, dtype=float)
        x = rk4_step(x, params.hover_thrust + du, dt, params, substeps)
        x[6], x[8] = wrap_angle(x[6]), wrap_angle(x[8])
        xs.append(x.copy())
        dus.append(du)
        status.append(int(res.status))
        ms.append(res.solve_time_ms)
        its.append(res.sqp_iterations)
        slack.append(res.max_slack)
    xs = np.array(xs)
    t = dt * np.arange(steps + 1)
    if len(scenario.obstacles):
        diff = xs[:, None, 0:3] - scenario.obstacles[None, :, :]
        dist = np.sqrt(np.einsum('ijk,ijk->ij', diff, diff)).min(axis=1)
    else:
        dist = np.full(steps + 1, np.inf)
    return ClosedLoopLog(t=t, x=xs, p_ref=scenario.reference(t)[:, 0:3], du=np.array(dus),
                         status=np.array(status), solve_ms=np.array(ms),
                         iterations=np.array(its), max_slack=np.array(slack),
                         obstacle_distance=dist)
