#!/usr/bin/env python3
"""The offset-free NMPC against today's controller under real-world disturbances, side by side
in one run: each condition of disturbance_scenarios.CONDITIONS flies the paper_obstacles plan
(HLT*, the node's ControlLoop, compiled NMPC) with and without disturbance estimation, judged
from the true state.

Columns: goal error, mean / max tracking error (true position against the step's reference),
min true clearance, NMPC solve time median / p99 (wall, per step, NmpcResult.solve_time_ms)
and the estimator's share of the step median / p99 (wall). The machine is shared: the load
average is printed with the table; compare the two columns of one run.

    source tools/bootstrap.sh
    python mpc_pkg/benchmarks/benchmark_disturbances.py [--conditions 'a;b'] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import disturbance_scenarios as ds  # noqa: E402
from mpc_pkg.nmpc import NmpcController  # noqa: E402
from mpc_pkg.nmpc_config import NmpcConfig  # noqa: E402

HERE = Path(__file__).resolve().parent


def row(flight: ds.FlightLog) -> dict:
    """The statistics of one flight."""
    solve = flight.solve_ms[np.isfinite(flight.solve_ms)]
    return {'goal_error_m': flight.goal_error,
            'tracking_mean_m': float(flight.tracking_error.mean()),
            'tracking_max_m': float(flight.tracking_error.max()),
            'clearance_min_m': float(flight.clearance.min()),
            'solve_median_ms': float(np.median(solve)),
            'solve_p99_ms': float(np.percentile(solve, 99)),
            'estimator_median_ms': float(np.median(flight.estimator_ms)),
            'estimator_p99_ms': float(np.percentile(flight.estimator_ms, 99))}


def table(results: dict) -> str:
    """Markdown: one row per condition, without | with estimation in each cell."""
    lines = ['| condition | goal error m | mean / max tracking error m | min clearance m | '
             'solve median / p99 ms | estimator median / p99 ms |',
             '|---|---|---|---|---|---|']
    for name, pair in results.items():
        off, on = pair['without'], pair['with']

        def both(fmt, *keys):
            return ' \\| '.join('/'.join(fmt.format(r[k]) for k in keys) for r in (off, on))
        lines.append(f"| {name} | {both('{:.2f}', 'goal_error_m')} | "
                     f"{both('{:.2f}', 'tracking_mean_m', 'tracking_max_m')} | "
                     f"{both('{:.2f}', 'clearance_min_m')} | "
                     f"{both('{:.2f}', 'solve_median_ms', 'solve_p99_ms')} | "
                     f"{both('{:.3f}', 'estimator_median_ms', 'estimator_p99_ms')} |")
    return '\n'.join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--conditions', default=';'.join(ds.CONDITIONS),
                        help='names of disturbance_scenarios.CONDITIONS, separated by ;')
    parser.add_argument('--out', default=str(HERE / 'results'))
    parser.add_argument('--cache-dir', default='')
    args = parser.parse_args()
    names = [n for n in args.conditions.split(';') if n]
    unknown = [n for n in names if n not in ds.CONDITIONS]
    if unknown:
        parser.error(f"unknown conditions {unknown}; known: {', '.join(ds.CONDITIONS)}")
    nmpc = NmpcController(NmpcConfig(cache_dir=args.cache_dir))
    load_before = os.getloadavg()
    start = time.time()
    results = {}
    for name in names:
        condition = ds.CONDITIONS[name]
        # interleaved: a slow spell of the machine hits both columns of a condition
        results[name] = {label: row(ds.fly_paper(condition, nmpc, estimation=on))
                         for label, on in (('without', False), ('with', True))}
        print(f'{name}: goal {results[name]["without"]["goal_error_m"]:.2f} -> '
              f'{results[name]["with"]["goal_error_m"]:.2f} m', flush=True)
    load_after = os.getloadavg()
    text = table(results)
    stamp = time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(start))
    print(f'\n{stamp}, {time.time() - start:.0f} s, load average {load_before[0]:.1f} -> '
          f'{load_after[0]:.1f} ({os.cpu_count()} CPUs); cells: without \\| with estimation\n')
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'benchmark_disturbances.json').write_text(json.dumps({
        'date': stamp, 'load_average': [load_before, load_after], 'cpus': os.cpu_count(),
        'machine': platform.processor() or platform.machine(), 'results': results},
        indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
