"""Flights into worlds nobody mapped, in one process on the rclpy-free cores (no DDS).

Per control step k (dt = 0.05 s, t_k = k dt), in the order of the lockstep nodes:
the world events due at t_k; the sensor's cloud when due (``cloud_rate``; ``RangeSensor.scan``
of sim_pkg with its noise, from the true state k); the planner (``Replanner``, map_update
rays, no map_cloud, ``plan_without_map``) takes the cloud with its sensor origin, the position
and, at step 0, the goal, and steps; a new path is smoothed from the position and taken up by
the NMPC's ``ControlLoop`` (whose ``ObstacleMemory`` takes the same cloud), which computes the
command; the simulator (``QuadrotorSimulator``, RK4) flies it for dt. ``known_map=True`` flies
the paper's mode instead (the whole map as map_cloud, the surface sensor, map_update points):
the baseline the path length is compared with. Frames: map (ENU), metres, seconds.
"""
from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Callable, Optional

import numpy as np

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import POSITION, PSI, STATE_SIZE
from mpc_pkg.control_loop import ControlLoop
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcStatus
from mpc_pkg.nmpc_params import NmpcParameters
from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import Outcome, Replanner
from sim_pkg.sim.sensors.cloud_noise import CloudNoise
from sim_pkg.sim.sensors.range_sensor import RangeSensor, SensorConfig
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds.events import WorldEvents, parse_world_events

DT = 0.05
_CONTROLLERS: dict = {}


@dataclass
class Flight:
    """What one flight did (true geometry from the world, not from any map)."""

    world: str
    sensor: str
    reached: bool = False
    collided: bool = False
    flight_time: float = 0.0               # [s] simulated, to GOAL_REACHED (or the end)
    flown_length: float = 0.0              # [m] of the true trajectory
    planned_length: float = 0.0            # [m] of the first path planned
    min_clearance: float = float('inf')    # [m] true distance to the nearest obstacle surface
    map_cells: int = 0                     # planner grid cells at the end
    map_bytes: int = 0                     # planner map arrays at the end
    occupied_voxels: int = 0
    paths: int = 0                         # paths the planner sent
    ray_cells: int = 0                     # ray voxels the planner walked
    wall_time: float = 0.0                 # [s]
    positions: list = field(default_factory=list)
    planner: Optional[Replanner] = None
    loop: Optional[ControlLoop] = None
    outcomes: list = field(default_factory=list)     # (t, Outcome) of the planner
    scan: object = None                    # the newest sensor Scan
    scan_step: int = -1                    # the step it was taken at


def controller(values: NmpcParameters) -> NmpcController:
    """One compiled NMPC per configuration and process, reset for each flight."""
    key = (values.nmpc_config(), values.quadrotor())
    if key not in _CONTROLLERS:
        _CONTROLLERS[key] = NmpcController(*key)
    _CONTROLLERS[key].reset()
    return _CONTROLLERS[key]


def hover_state(position_enu, yaw_enu: float = np.pi / 2) -> np.ndarray:
    """Hover at `position_enu` [m, map] heading `yaw_enu` [rad, about map z from east]
    (NED psi = pi/2 - yaw)."""
    x = np.zeros(STATE_SIZE)
    x[POSITION] = frames.enu_to_ned(np.asarray(position_enu, dtype=float))
    x[PSI] = np.pi / 2 - yaw_enu
    return x


def estimate(x: np.ndarray) -> tuple:
    """(x, position, velocity, yaw) as the nodes read them from odometry of the true state."""
    pos, quat, lin, _ = frames.model_state_to_ros(x)
    r = frames.quaternion_to_matrix(quat)
    return x.copy(), pos, r @ lin, float(np.arctan2(r[1, 0], r[0, 0]))


def fly(world, sensor: str = 'lidar', noise: CloudNoise = CloudNoise(), duration: float = 90.0,
        events: tuple = (), known_map: bool = False, cloud_rate: float = 5.0,
        r_det: float = 10.0, planner: Optional[dict] = None, nmpc: Optional[dict] = None,
        on_step: Optional[Callable[[int, 'Flight'], None]] = None) -> Flight:
    """Fly `world` (a sim_pkg World with start and goal) from hover at its start to its goal."""
    t0 = time.perf_counter()
    update = 'points' if known_map else 'rays'
    p_params = replace(PlannerParameters(), map_update=update, plan_without_map=True,
                       **(planner or {}))
    n_values = replace(NmpcParameters(), map_update=update, **(nmpc or {}))
    config = SensorConfig(model='surface' if known_map else sensor, r_det=r_det,
                          ground=not known_map)
    scanner = RangeSensor(config, noise)
    pending = WorldEvents(parse_world_events(tuple(events), world))
    # a depth camera looks along the heading the NMPC holds: start facing the goal (as the demo)
    d = np.asarray(world.goal) - np.asarray(world.start)
    yaw = float(np.arctan2(d[1], d[0])) if sensor == 'depth_camera' else np.pi / 2
    sim = QuadrotorSimulator(QuadrotorParams(), world, hover_state(world.start, yaw), DT, 10)
    replanner = Replanner(p_params)
    loop = ControlLoop(n_values, controller(n_values))
    out = Flight(world.name, 'known map' if known_map else sensor, planner=replanner,
                 loop=loop)
    if known_map:
        surface = world.surface_points(0.25)
        replanner.add_map_points(surface)
        loop.obstacles.add_known(surface)
    every = max(1, int(round(1.0 / (cloud_rate * DT))))
    last = np.asarray(world.start, dtype=float)
    for k in range(int(round(duration / DT))):
        t = k * DT
        pending.apply_due(world, t)
        x, pos, vel, yaw = estimate(sim.state)
        if k % every == 0:
            scan = scanner.scan(world, sim.state, k)
            out.scan, out.scan_step = scan, k
            replanner.add_sensed_points(scan.points, scan.origin)
            loop.obstacles.add_sensed(scan.points, scan.origin)
        replanner.set_position(pos)
        if k == 0:
            replanner.set_goal(world.goal)
        for o in replanner.step():
            out.outcomes.append((t, o))
            if o.waypoints is None:
                continue
            if out.paths == 0:
                out.planned_length = float(np.linalg.norm(np.diff(o.waypoints, axis=0),
                                                          axis=1).sum())
            out.paths += 1
            test = loop.obstacles.segment_test(np.vstack([pos, o.waypoints]), n_values.d_safe,
                                               n_values.corner_distance)
            loop.adopt(loop.reference.prepare_path(o.waypoints, pos, vel, test))
        step = loop.step(x, pos, vel, yaw)
        sim.set_command(step.thrust)
        sim.step()
        here = sim.position_enu
        out.flown_length += float(np.linalg.norm(here - last))
        last = here
        out.positions.append(here)
        out.min_clearance = min(out.min_clearance, float(world.distance(here)))
        out.collided = out.collided or bool(sim.in_collision)
        out.flight_time = t + DT
        if on_step is not None:
            on_step(k, out)
        if step.status == NmpcStatus.GOAL_REACHED:
            out.reached = bool(np.linalg.norm(here - world.goal) <= 0.5)
            break
    m = replanner.map
    out.map_cells = 0 if m is None else m.cell_count
    out.map_bytes = replanner.map_bytes
    out.occupied_voxels = replanner.occupied_voxels
    out.ray_cells = replanner.ray_cells
    out.wall_time = time.perf_counter() - t0
    return out


def slim(f: Flight) -> Flight:
    """The flight without the live planner, controller and scan (for another process): the
    outcomes keep their code, message and waypoints."""
    return replace(f, planner=None, loop=None, scan=None,
                   outcomes=[(t, Outcome(o.code, o.message, o.waypoints)) for t, o in f.outcomes])


def _fly_slim(kwargs: dict) -> Flight:
    return slim(fly(**kwargs))


def fly_many(runs: list[dict], workers: int = 2) -> list[Flight]:
    """``fly(**kwargs)`` for each of `runs` in `workers` fresh processes (spawned: each
    compiles or loads its NMPC once), in order; each flight is deterministic, so the results
    are those of flying them one after the other."""
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as pool:
        return list(pool.map(_fly_slim, runs))
