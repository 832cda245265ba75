"""Several vehicles in one simulated world, without ROS: who is in the fleet, where each starts,
what each one's obstacle sensor sees of the others and how close they come (which of them has
answered the current lockstep step: ``core_pkg.lockstep.StepRound``).

Frame: map (REP-103 ENU), metres. A vehicle's body, as the other vehicles' sensors report it, is
a sphere of radius ``arm_length + vehicle_margin`` about its centre, given as points: the point
of that sphere nearest to the observer (exact, as the world's sensor query gives the closest
surface point of every obstacle) and the six points on its axes. Few points, because the NMPC
takes only the k (6) points nearest to its predicted trajectory into the OCP: a densely sampled
sphere would push the static obstacles out of it.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')       # one ROS name token (a namespace)
START_SIZE = 4                                       # x, y, z [m, map], yaw [rad] per vehicle
ROW_SPACING = 2.0                                    # [m] along map y, when no starts are given
LOOKAHEAD_STEP = 0.25                                # [s] between predicted neighbour bodies
AXES = np.vstack([np.eye(3), -np.eye(3)])


def fleet_errors(names: tuple, starts: tuple) -> list[str]:
    """Why `vehicles` / `vehicle_starts` are not a fleet ([] when they are)."""
    out = []
    bad = [n for n in names if not NAME.match(n)]
    if bad:
        out.append(f'vehicles must be ROS name tokens (letter, then letters, digits, _), got '
                   f'{bad}')
    if len(set(names)) != len(names):
        out.append(f'vehicles must be unique, got {list(names)}')
    if starts and len(starts) != START_SIZE * len(names):
        out.append(f'vehicle_starts must hold {START_SIZE} values (x, y, z, yaw) per vehicle: '
                   f'{START_SIZE * len(names)} for {len(names)} vehicles, got {len(starts)}')
    return out


def fleet_starts(names: tuple, starts: tuple, position: np.ndarray,
                 yaw: float) -> list[tuple[str, np.ndarray, float]]:
    """(name, start position [m, map], yaw [rad]) per vehicle; no names: the one default vehicle
    '' at `position`. Without `starts` vehicle k starts ROW_SPACING * k m north of `position`."""
    if not names:
        return [('', np.asarray(position, dtype=float), float(yaw))]
    if starts:
        s = np.asarray(starts, dtype=float).reshape(-1, START_SIZE)
        return [(n, s[k, :3].copy(), float(s[k, 3])) for k, n in enumerate(names)]
    return [(n, np.asarray(position, dtype=float) + [0.0, ROW_SPACING * k, 0.0], float(yaw))
            for k, n in enumerate(names)]


def simulator_starts(p, world_start) -> list[tuple[str, np.ndarray, float]]:
    """``fleet_starts`` of the simulator's parameters `p` (SimParameters): the world's start
    (`world_start`, None without one) when start_from_world, else initial_position."""
    position = np.asarray(p.initial_position, dtype=float)
    if p.start_from_world and world_start is not None:
        position = np.asarray(world_start, dtype=float)
    return fleet_starts(p.vehicles, p.vehicle_starts, position, p.initial_yaw)


def read_fleet_file(path: str | Path) -> list[dict]:
    """A fleet file (YAML): ``vehicles: [{name: drone1, start: [x, y, z], goal: [x, y, z]}, ...]``
    (map, ENU, m; optional ``yaw`` [rad] of the start), as read by tools/demo.py --fleet and
    flight.launch.py fleet:=FILE; ValueError naming what is wrong."""
    import yaml
    path = Path(path)
    vehicles = (yaml.safe_load(path.read_text()) or {}).get('vehicles')
    if not vehicles:
        raise ValueError(f'{path}: no vehicles')
    for v in vehicles:
        if not isinstance(v, dict) or set(v) - {'name', 'start', 'goal', 'yaw'} or not (
                len(v.get('start', ())) == 3 and len(v.get('goal', ())) == 3 and v.get('name')):
            raise ValueError(f'{path}: each vehicle needs name, start [x, y, z], goal [x, y, z] '
                             f'(and optionally yaw); got {v}')
    names = tuple(str(v['name']) for v in vehicles)
    problems = fleet_errors(names, ())
    if problems:
        raise ValueError(f'{path}: ' + '; '.join(problems))
    return vehicles


def fleet_start_values(vehicles: list[dict]) -> list[float]:
    """The simulator's vehicle_starts of a fleet file's vehicles (x, y, z, yaw each)."""
    return [float(x) for v in vehicles for x in (*v['start'], v.get('yaw', 0.0))]


def topic_prefix(name: str) -> str:
    """'drone1/' (relative to the simulator's namespace) or '' for the default vehicle."""
    return f'{name}/' if name else ''


def body_points(centre: np.ndarray, observer: np.ndarray, radius: float) -> np.ndarray:
    """(7, 3) points of the body sphere (radius [m]) about `centre` as seen from `observer`:
    the nearest point of the sphere first, then its six axis points."""
    d = np.asarray(observer, dtype=float) - centre
    n = float(np.linalg.norm(d))
    toward = d / n if n > 1e-9 else AXES[0]
    return centre + radius * np.vstack([toward, AXES])


def neighbour_points(positions: np.ndarray, i: int, r_det: float, radius: float,
                     velocities: np.ndarray | None = None, lookahead: float = 0.0) -> np.ndarray:
    """Body points of every vehicle other than i whose centre is within r_det + radius of
    vehicle i, and of those points the ones within r_det (the sensor's range) [m, map].

    With `lookahead` [s] > 0 and the vehicles' `velocities` [m/s, map], each neighbour is also
    where it will be if it keeps its velocity, every LOOKAHEAD_STEP s up to `lookahead`: the
    nearest point of its body sphere there (a moving obstacle as static points, for an NMPC
    that takes every point as static)."""
    p = np.asarray(positions, dtype=float)
    times = np.arange(1, int(np.floor(lookahead / LOOKAHEAD_STEP + 1e-9)) + 1) * LOOKAHEAD_STEP
    out = []
    for j in range(len(p)):
        if j != i and np.linalg.norm(p[j] - p[i]) <= r_det + radius:
            pts = body_points(p[j], p[i], radius)
            if len(times) and velocities is not None:
                ahead = p[j] + times[:, None] * np.asarray(velocities[j], dtype=float)
                pts = np.vstack([pts] + [body_points(c, p[i], radius)[:1] for c in ahead])
            out.append(pts[np.linalg.norm(pts - p[i], axis=1) <= r_det])
    return np.vstack(out) if out else np.empty((0, 3))


def sensed_clouds(sensor, world, sims: list, i: int, p, radius: float,
                  fleet: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(static, sensed, origin) of vehicle i's obstacle sensor (``RangeSensor`` `sensor`, the
    simulators `sims` of the fleet, SimParameters `p`) [m, map]: the scan of the world from
    vehicle i's state, that scan plus, in a fleet, the other vehicles' bodies of `radius`
    (``neighbour_points``; alone both are the scan), and the scan's sensor origin. The node's
    and the headless runner's (campaign_pkg) one definition of a vehicle's clouds."""
    sim = sims[i]
    scan = sensor.scan(world, sim.state, sim.counters.steps, i)
    if not fleet:
        return scan.points, scan.points, scan.origin
    others = neighbour_points(np.array([s.position_enu for s in sims]), i, p.r_det, radius,
                              [s.velocity_enu for s in sims], p.vehicle_lookahead)
    return scan.points, np.vstack([scan.points, others]), scan.origin


def nearest_vehicles(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per vehicle: the centre distance [m] to the nearest other vehicle (+inf alone) and its
    index (-1 alone)."""
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    if len(p) < 2:
        return np.full(len(p), np.inf), np.full(len(p), -1)
    return d.min(axis=1), d.argmin(axis=1)
