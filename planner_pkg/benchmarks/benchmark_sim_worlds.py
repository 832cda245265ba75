#!/usr/bin/env python3
"""Benchmark A*, Lazy Theta* and HLT* side by side on the simulator's worlds at 0.25 m.

The planning grid is built exactly as the planner node builds it: ``replanner.Replanner`` with
the node's parameters (d_safe = 1 m, the ground an obstacle) fed the world's surface points at
0.25 m spacing (the simulator's map_cloud); scenarios are seeded random pairs of free voxels at
least
`--min-distance` apart. There is no published optimum here, so lengths are reported against
the straight line and against flat Lazy Theta*. Every returned path is re-checked with the
exact segment test outside the timed region.

    python3 planner_pkg/benchmarks/benchmark_sim_worlds.py --worlds paper_obstacles,forest \
        --scenarios 50
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
try:  # the built package (with its compiled line-of-sight kernel, if built) ...
    import planner_pkg  # noqa: F401
except ImportError:  # ... else the source checkout (pure-Python line of sight)
    sys.path.insert(0, str(HERE.parent))

from planner_pkg.connectivity import factor_for, separated  # noqa: E402
from core_pkg.geometry.errors import PlanningError, PlanningTimeoutError  # noqa: E402
from core_pkg.geometry.grid import OccupancyGrid  # noqa: E402
from planner_pkg.line_of_sight import BACKEND  # noqa: E402
from planner_pkg.planner import ALGORITHMS, plan  # noqa: E402
from planner_pkg.planner_params import PlannerParameters  # noqa: E402
from planner_pkg.replanner import Replanner  # noqa: E402
from core_pkg.geometry.segment_check import path_free  # noqa: E402
from sim_pkg.sim.worlds import load_world  # noqa: E402


def scenarios(grid: OccupancyGrid, n: int, seed: int, min_distance: float,
              factor: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seeded random pairs of free cells, at least `min_distance` [m] apart and not walled off
    from each other (a map of surface points leaves building interiors free but closed: a
    complete flood fill rejects such pairs)."""
    rng = np.random.default_rng(seed)
    free = np.argwhere(~grid.blocked)
    out = []
    while len(out) < n:
        cells = free[rng.integers(len(free), size=2)]
        a, b = grid.cell_to_world(cells)
        if np.linalg.norm(a - b) >= min_distance and separated(
                grid, tuple(cells[0]), tuple(cells[1]), budget=grid.blocked.size,
                factor=factor) is None:
            out.append((a, b))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--worlds', default='paper_obstacles,forest,city')
    ap.add_argument('--resolution', type=float, default=0.25)
    ap.add_argument('--d-safe', type=float, default=1.0)
    ap.add_argument('--scenarios', type=int, default=50)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--min-distance', type=float, default=10.0)
    ap.add_argument('--time-limit', type=float, default=30.0)
    ap.add_argument('--out', type=Path, default=HERE / 'results')
    args = ap.parse_args(argv)
    report = {}
    print(f'line-of-sight backend: {BACKEND}')
    for name in args.worlds.split(','):
        world = load_world(name)
        t = time.perf_counter()
        replanner = Replanner(PlannerParameters(resolution=args.resolution, d_safe=args.d_safe))
        replanner.add_map_points(world.surface_points(0.25))
        grid = replanner.inflated()
        factor = factor_for(args.d_safe, args.resolution)    # the node's enclosure check
        prep = time.perf_counter() - t
        warm = scenarios(grid, 1, args.seed + 99, args.min_distance, factor)[0]
        plan(grid, *warm, 'hlt_star')  # warm caches
        rows = {alg: [] for alg in ALGORITHMS}
        for start, goal in scenarios(grid, args.scenarios, args.seed, args.min_distance, factor):
            for alg in ALGORITHMS:
                try:
                    r = plan(grid, start, goal, alg, time_limit=args.time_limit, verify=False,
                             component_factor=factor)
                except PlanningTimeoutError:
                    rows[alg].append({'status': 'timeout', 'time': args.time_limit})
                    continue
                except PlanningError as e:
                    rows[alg].append({'status': type(e).__name__, 'time': float('nan')})
                    continue
                rows[alg].append({'status': 'found', 'time': r.planning_time, 'length': r.length,
                                  'straight': float(np.linalg.norm(goal - start)),
                                  'expansions': r.expansions, 'los': r.los_checks,
                                  'valid': path_free(grid, r.waypoints)})
        lt = rows['lazy_theta_star']
        print(f'\n{name}: grid {grid.shape} at {args.resolution} m, map + inflate {prep:.2f} s, '
              f'{args.scenarios} scenarios')
        print(f'{"algorithm":18s} {"med ms":>8s} {"p95 ms":>8s} {"exp":>8s} {"LOS":>8s} '
              f'{"L/str":>7s} {"L/LT*":>7s} {"t/o":>4s} {"bad":>4s}')
        summary = {}
        for alg, rs in rows.items():
            ok = [r for r in rs if r['status'] == 'found']
            times = [r['time'] for r in rs if np.isfinite(r['time'])]
            ratio = [r['length'] / q['length'] for r, q in zip(rs, lt)
                     if r['status'] == 'found' and q['status'] == 'found']
            summary[alg] = {
                'time_median_ms': 1e3 * float(np.median(times)) if times else float('nan'),
                'time_p95_ms': 1e3 * float(np.percentile(times, 95)) if times else float('nan'),
                'expansions_median': float(np.median([r['expansions'] for r in ok])) if ok else 0,
                'los_median': float(np.median([r['los'] for r in ok])) if ok else 0,
                'len_over_straight_mean': float(np.mean([r['length'] / r['straight'] for r in ok])),
                'len_over_lt_mean': float(np.mean(ratio)) if ratio else float('nan'),
                'timeouts': sum(r['status'] == 'timeout' for r in rs),
                'invalid_paths': sum(not r['valid'] for r in ok)}
            s = summary[alg]
            print(f'{alg:18s} {s["time_median_ms"]:8.1f} {s["time_p95_ms"]:8.1f} '
                  f'{s["expansions_median"]:8.0f} {s["los_median"]:8.0f} '
                  f'{s["len_over_straight_mean"]:7.4f} '
                  f'{s["len_over_lt_mean"]:7.4f} {s["timeouts"]:4d} {s["invalid_paths"]:4d}')
        a, h = summary['a_star']['time_median_ms'], summary['hlt_star']['time_median_ms']
        print(f'HLT* speed-up: vs A* {a / h:.1f}x, vs Lazy Theta* '
              f'{summary["lazy_theta_star"]["time_median_ms"] / h:.1f}x')
        report[name] = summary
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / 'benchmark_sim_worlds.json'
    path.write_text(json.dumps({'args': {k: str(v) for k, v in vars(args).items()},
                                'line_of_sight_backend': BACKEND, 'worlds': report},
                               indent=1))
    print(f'\nwrote {path}')


if __name__ == '__main__':
    main()
