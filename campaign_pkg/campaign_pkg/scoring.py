"""Scores of one flight (from the runner's records) and of a campaign (from the flights' scores),
without ROS. Units: m, s, ms; frame map (ENU).

A flight succeeds when every vehicle reports GOAL_REACHED (the NMPC's status: the end of its
path reached, within goal_tolerance) at its last step and no vehicle was ever in collision
(true clearance below vehicle_radius, or two vehicles closer than 2 vehicle_radius).

The campaign's success rate comes with the Wilson score interval (Wilson 1927; Brown, Cai and
DasGupta 2001 recommend it over the normal approximation for small n or rates near 0 or 1):

    centre = (p + z^2 / 2n) / (1 + z^2 / n),
    half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2),   z = 1.96 for 95 %.
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from mpc_pkg.nmpc_config import NmpcStatus
from planner_pkg.replanner import Code

TRAJECTORY_POINTS = 200          # positions kept per vehicle for the report's plots
WATCHED = (NmpcStatus.SLACK_ACTIVE, NmpcStatus.FAILSAFE, NmpcStatus.ODOM_JUMP)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a proportion (module docstring); (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def _percentile(values, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else float('nan')


def _polyline_length(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))) if len(points) > 1 \
        else 0.0


def score_vehicle(run, dt: float, vehicle_radius: float) -> dict:
    """The scores of one vehicle's records (runner.VehicleRun)."""
    steps = run.steps
    positions = np.array([s.position for s in steps])
    errors = np.linalg.norm(positions - np.array([s.reference for s in steps]), axis=1)
    statuses = Counter(s.status for s in steps)
    solves = [s.solve_ms for s in steps if s.solve_ms > 0.0]
    plans = [r for r in run.reports if r.waypoints is not None]
    start, goal = np.asarray(run.spec.start, dtype=float), np.asarray(run.spec.goal, dtype=float)
    reached_at = next((k for k, s in enumerate(steps) if s.status == NmpcStatus.GOAL_REACHED),
                      None)
    flown = positions if reached_at is None else positions[:reached_at + 1]
    keep = np.linspace(0, len(positions) - 1, min(len(positions), TRAJECTORY_POINTS)).astype(int)
    return {
        'goal_reached': bool(run.reached),
        'final_error': float(np.linalg.norm(positions[-1] - goal)),
        'collision_steps': int(sum(s.in_collision for s in steps)),
        'vehicle_collision_steps': int(sum(s.vehicle_distance < 2.0 * vehicle_radius
                                           for s in steps)),
        'min_clearance': float(min(s.clearance for s in steps)),
        'min_vehicle_distance': float(min(s.vehicle_distance for s in steps)),
        'tracking_p50': _percentile(errors, 50), 'tracking_p95': _percentile(errors, 95),
        'tracking_max': float(errors.max()),
        'flight_time': (reached_at if reached_at is not None else len(steps) - 1) * dt,
        'path_length': _polyline_length(flown),
        'straight_line': float(np.linalg.norm(goal - start)),
        'planned_length': float(plans[0].length) if plans else float('nan'),
        'plans': len(plans),
        'planning_ms_max': max((r.planning_ms for r in plans), default=float('nan')),
        'solve_ms_p50': _percentile(solves, 50), 'solve_ms_p95': _percentile(solves, 95),
        'solve_ms_max': max(solves, default=float('nan')),
        'slack_steps': int(statuses[NmpcStatus.SLACK_ACTIVE]),
        'failsafe_steps': int(statuses[NmpcStatus.FAILSAFE]),
        'odom_jump_steps': int(statuses[NmpcStatus.ODOM_JUMP]),
        'planner_codes': sorted({Code(r.code).name for r in run.reports}),
        'trajectory': np.round(positions[keep], 3).tolist(),
    }


def score_flight(runner) -> dict:
    """The scores of a flown runner.FlightRunner: per vehicle, and the flight's (worst vehicle:
    least clearance, largest errors; success only when every vehicle succeeded)."""
    p = runner.p
    vehicles = [score_vehicle(v, p.dt, p.vehicle_radius) for v in runner.vehicles]
    steps = len(runner.vehicles[0].steps)
    worst = {
        'success': all(v['goal_reached'] and not v['collision_steps']
                       and not v['vehicle_collision_steps'] for v in vehicles),
        'goal_reached': all(v['goal_reached'] for v in vehicles),
        'collisions': sum(v['collision_steps'] + v['vehicle_collision_steps'] for v in vehicles),
        'min_clearance': min(v['min_clearance'] for v in vehicles),
        'tracking_p50': max(v['tracking_p50'] for v in vehicles),
        'tracking_p95': max(v['tracking_p95'] for v in vehicles),
        'tracking_max': max(v['tracking_max'] for v in vehicles),
        'flight_time': max(v['flight_time'] for v in vehicles),
        'length_ratio_straight': max(v['path_length'] / max(v['straight_line'], 1e-9)
                                     for v in vehicles),
        'length_ratio_planned': max(v['path_length'] / v['planned_length']
                                    if v['planned_length'] > 0 else float('nan')
                                    for v in vehicles),
        'planning_ms_max': max(v['planning_ms_max'] for v in vehicles),
        'solve_ms_p95': max(v['solve_ms_p95'] for v in vehicles),
        'solve_ms_max': max(v['solve_ms_max'] for v in vehicles),
        'slack_steps': sum(v['slack_steps'] for v in vehicles),
        'failsafe_steps': sum(v['failsafe_steps'] for v in vehicles),
        'odom_jump_steps': sum(v['odom_jump_steps'] for v in vehicles),
        'steps': steps,
        'sim_time': (steps - 1) * p.dt,
        'wall_time': runner.wall,
    }
    return {**worst, 'vehicles': vehicles}


def summarise(records: list[dict]) -> dict:
    """The campaign's numbers from its result records (``campaign`` writes them: outcome
    'ok' with scores, or 'failed' / 'crashed' / 'hung' with an error)."""
    flown = [r for r in records if r['outcome'] == 'ok']
    successes = sum(r['scores']['success'] for r in flown)
    n = len(records)
    low, high = wilson_interval(successes, n)
    outcomes = Counter(r['outcome'] for r in records)
    sim = sum(r['scores']['sim_time'] for r in flown)
    wall = sum(r['scores']['wall_time'] for r in flown)
    return {
        'flights': n, 'successes': successes,
        'success_rate': successes / n if n else float('nan'),
        'wilson95': (low, high), 'outcomes': dict(outcomes),
        'collision_flights': sum(r['scores']['collisions'] > 0 for r in flown),
        'goal_missed': sum(not r['scores']['goal_reached'] for r in flown),
        'min_clearance_p5': _percentile([r['scores']['min_clearance'] for r in flown], 5),
        'tracking_p95_median': _percentile([r['scores']['tracking_p95'] for r in flown], 50),
        'sim_time': sim, 'flight_wall_time': wall,
        'sim_per_wall': sim / wall if wall > 0 else float('nan'),
    }


def worst(records: list[dict], count: int = 10) -> list[dict]:
    """The `count` worst flights: not flown (crashed, hung, failed) first, then failed ones by
    least clearance, then the successful ones by least clearance."""
    def key(r):
        if r['outcome'] != 'ok':
            return (0, 0.0)
        s = r['scores']
        return (1 if not s['success'] else 2, s['min_clearance'])
    return sorted(records, key=key)[:count]
