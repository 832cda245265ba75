#!/usr/bin/env python3
"""Closed-loop benchmark of the NMPC set-ups and the baselines, side by side in one run.

Each set-up flies the spiral (no obstacles), the obstacle course and paper_obstacles of
nmpc_scenarios (beside this script) with sim_pkg's QuadrotorSimulator as the plant (RK4,
10 substeps); the table reports solve time per step (wall and
thread CPU time: the machine is shared, CPU time is the steadier number), iterations, tracking,
constraint violations on the simulated state and the closest approach to the obstacle cloud.
Every set-up but the two baselines runs --repeats times, interleaved, and the table gives the
median of the runs' statistics with the spread of the run medians (this machine is noisy).
A breakdown shows where the time of the default set-up (nmpc) goes.

    source tools/bootstrap.sh
    pip install do-mpc==5.1.2            # baseline only
    python mpc_pkg/benchmarks/benchmark_nmpc.py [--quick] [--repeats R] [--steps N] [--out DIR]
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baselines import DoMpcBaseline, IpoptBaseline  # noqa: E402

import nmpc_scenarios as sc  # noqa: E402
from mpc_pkg.nmpc import NmpcController  # noqa: E402
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus  # noqa: E402
from sim_pkg.model.state import RATES, VELOCITY

SETUPS = {
    # the default (NmpcConfig()): compiled, HPIPM driver with warm-started multipliers, up to
    # two Gauss-Newton SQP iterations per step (the second when the first step max |dw| >= 0.05)
    'nmpc': lambda cache: NmpcController(NmpcConfig(cache_dir=cache)),
    # ablations of the default: one iteration (pure real-time iteration); cold-started QPs;
    # the uncompiled path (CasADi's virtual machine and its hpipm interface, no compiler)
    'rti': lambda cache: NmpcController(NmpcConfig(cache_dir=cache, sqp_iterations=1)),
    'nmpc_cold_qp': lambda cache: NmpcController(NmpcConfig(cache_dir=cache,
                                                            hpipm_warm_start=False)),
    'nmpc_uncompiled': lambda cache: NmpcController(NmpcConfig(compiled=False)),
    # the same SQP iterated to convergence (|step| < 1e-4, at most 10 iterations)
    'sqp_converged': lambda cache: NmpcController(NmpcConfig(cache_dir=cache, sqp_iterations=10,
                                                             sqp_step_tolerance=1e-4)),
    'ipopt_exact': lambda cache: IpoptBaseline(NmpcConfig(compiled=False)),
    'do_mpc': lambda cache: DoMpcBaseline(NmpcConfig(compiled=False)),
}
BASELINES = ('ipopt_exact', 'do_mpc')
CONFIG = NmpcConfig()
TOL = 1e-6


def violations(log) -> int:
    """Steps at which any bound of Table 1 / Eq. (10) is exceeded on the simulated state."""
    c = CONFIG
    x, e = log.x[1:], log.tracking_error[1:]
    bad = (np.any(np.abs(log.du) > c.du_max + TOL, axis=1)
           | np.any(np.abs(x[:, VELOCITY]) > c.v_max + TOL, axis=1)
           | np.any(np.abs(x[:, RATES]) > c.omega_max + TOL, axis=1)
           | np.any(np.abs(e) > c.tracking_error_max + TOL, axis=1))
    return int(bad.sum())


def run_setup(name, controller, scenario, steps):
    cpu = []

    def solve(x0, x_ref, obstacles):
        t0 = time.thread_time()
        result = controller.solve(x0, x_ref, obstacles)
        cpu.append(1e3 * (time.thread_time() - t0))
        return result
    controller.reset()
    log = sc.run_closed_loop(solve, scenario, steps=steps)
    e = log.tracking_error
    ms = log.solve_ms
    return {
        'setup': name, 'scenario': scenario.name, 'steps': len(ms),
        'median_ms': np.median(ms), 'p95_ms': np.percentile(ms, 95),
        'p99_ms': np.percentile(ms, 99), 'max_ms': ms.max(), 'cpu_median_ms': np.median(cpu),
        'cpu_p99_ms': np.percentile(cpu, 99), 'iterations': log.iterations.mean(),
        'rmse_3d': np.sqrt(np.mean(np.sum(e ** 2, axis=1))),
        'rmse_x': np.sqrt(np.mean(e[:, 0] ** 2)), 'rmse_y': np.sqrt(np.mean(e[:, 1] ** 2)),
        'rmse_z': np.sqrt(np.mean(e[:, 2] ** 2)), 'max_ex': np.abs(e[:, 0]).max(),
        'max_ey': np.abs(e[:, 1]).max(), 'max_ez': np.abs(e[:, 2]).max(),
        'violations': violations(log), 'min_obstacle_m': log.obstacle_distance.min(),
        'slack_steps': int(np.sum(log.status == NmpcStatus.SLACK_ACTIVE)),
        'fallback_steps': int(np.sum(log.status == NmpcStatus.SOLVER_FAILED_FALLBACK)),
    }


def breakdown(cache: str, scenario, steps) -> dict:
    """Where the time of the default set-up goes on `scenario` (wall time, median per step):
    the stage Jacobians (generated C), the HPIPM driver (QP set-up and interior-point
    iterations), and Python around them (warm start, obstacle selection, packing, result)."""
    ctl = NmpcController(NmpcConfig(cache_dir=cache))
    step, inner = ctl._step, ctl._step.__call__
    per_solve = {'jac': [], 'qp': [], 'its': [], 'sqp': []}
    current = {'jac': 0.0, 'qp': 0.0, 'its': 0}

    class Timed:
        def reset(self):
            step.reset()

        def __call__(self, *args):
            out = inner(*args)
            current['jac'] += step.jacobian_ms
            current['qp'] += step.qp_ms
            current['its'] += step.qp_iterations
            return out
    ctl._step = Timed()
    total_ms = []

    def solve(*args):
        current.update(jac=0.0, qp=0.0, its=0)
        t0 = time.perf_counter()
        result = ctl.solve(*args)
        total_ms.append(1e3 * (time.perf_counter() - t0))
        for key in ('jac', 'qp', 'its'):
            per_solve[key].append(current[key])
        per_solve['sqp'].append(result.sqp_iterations)
        return result
    sc.run_closed_loop(solve, scenario, steps=steps)
    total, jac, qp = (np.array(v) for v in (total_ms, per_solve['jac'], per_solve['qp']))
    its = np.array(per_solve['its'])
    return {'scenario': scenario.name, 'solve_ms': np.median(total),
            'jacobians_ms': np.median(jac), 'qp_ms': np.median(qp),
            'python_ms': np.median(total - jac - qp),
            'ipm_iterations_mean': float(its.mean()), 'ipm_iterations_max': int(its.max()),
            'ms_per_ipm_iteration': float(qp.sum() / max(its.sum(), 1)),
            'sqp_iterations_mean': float(np.mean(per_solve['sqp']))}


def summarise(runs: list) -> dict:
    """One row from repeated runs of a set-up on a scenario: the median of the runs' timing
    statistics, their spread, and the tracking metrics of the first run (every run of a
    deterministic set-up flies the same trajectory)."""
    row = dict(runs[0])
    for key in ('median_ms', 'p95_ms', 'p99_ms', 'max_ms', 'cpu_median_ms', 'cpu_p99_ms'):
        row[key] = float(np.median([r[key] for r in runs]))
    medians = [r['median_ms'] for r in runs]
    row.update(runs=len(runs), median_min_ms=min(medians), median_max_ms=max(medians))
    return row


COLUMNS = [('setup', '%s'), ('scenario', '%s'), ('steps', '%d'), ('runs', '%d'),
           ('median_ms', '%.2f'), ('median_min_ms', '%.2f'), ('median_max_ms', '%.2f'),
           ('p95_ms', '%.2f'), ('p99_ms', '%.2f'), ('max_ms', '%.1f'), ('cpu_median_ms', '%.2f'),
           ('cpu_p99_ms', '%.2f'), ('iterations', '%.1f'), ('rmse_3d', '%.4f'), ('rmse_x', '%.3f'),
           ('rmse_y', '%.3f'),
           ('rmse_z', '%.3f'), ('max_ex', '%.2f'), ('max_ey', '%.2f'), ('max_ez', '%.2f'),
           ('violations', '%d'), ('min_obstacle_m', '%.3f'), ('slack_steps', '%d'),
           ('fallback_steps', '%d')]


def print_table(rows) -> None:
    print('| ' + ' | '.join(c for c, _ in COLUMNS) + ' |')
    print('|' + '---|' * len(COLUMNS))
    for r in rows:
        print('| ' + ' | '.join(f % r[c] for c, f in COLUMNS) + ' |')


def main(argv=None) -> int:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--steps', type=int, default=None,
                    help='closed-loop steps per scenario (default: the 20 s scenarios, 400)')
    ap.add_argument('--quick', action='store_true',
                    help='100 steps, baselines on 40 steps, no breakdown')
    ap.add_argument('--setups', default=','.join(SETUPS), help='comma-separated subset')
    ap.add_argument('--repeats', type=int, default=3,
                    help='interleaved runs of each non-baseline set-up (baselines run once)')
    ap.add_argument('--out', default=str(here / 'results'), help='directory for CSV and JSON')
    ap.add_argument('--cache-dir', default='', help='compiled-solver cache (default: XDG cache)')
    args = ap.parse_args(argv)
    warnings.filterwarnings('ignore', module='do_mpc')              # its optional features
    warnings.filterwarnings('ignore', message='\ncasadi: a numpy function')  # raised for do-mpc
    steps = args.steps or (100 if args.quick else None)
    scenarios = [sc.spiral_scenario(), sc.obstacle_scenario(), sc.paper_obstacles_scenario()]
    names = args.setups.split(',')
    controllers, build = {}, {}
    for name in names:
        t0 = time.perf_counter()
        controllers[name] = SETUPS[name](args.cache_dir)
        build[name] = time.perf_counter() - t0
        print(f'[{name}] constructed in {build[name]:.1f} s', flush=True)
    runs = {(name, s.name): [] for name in names for s in scenarios}
    for repeat in range(args.repeats):          # interleaved: load changes hit every set-up
        for name in names:
            baseline = name in BASELINES
            if baseline and repeat > 0:
                continue                        # slow and ~30x off: one run is enough
            n = min(steps or 10 ** 6, 40) if args.quick and baseline else steps
            for scenario in scenarios:
                runs[name, scenario.name].append(run_setup(name, controllers[name], scenario, n))
                print(f'  run {repeat + 1} {name} {scenario.name}: median '
                      f'{runs[name, scenario.name][-1]["median_ms"]:.2f} ms', flush=True)
    rows = [summarise(r) for r in runs.values()]
    parts = [] if args.quick else [breakdown(args.cache_dir, s, steps) for s in scenarios]
    print()
    print_table(rows)
    for b in parts:
        print(f"\nbreakdown nmpc, {b['scenario']} (wall, median per step): solve "
              f"{b['solve_ms']:.2f} ms = stage Jacobians {b['jacobians_ms']:.2f} + HPIPM "
              f"{b['qp_ms']:.2f} + Python {b['python_ms']:.2f}; {b['sqp_iterations_mean']:.2f} "
              f"SQP iterations, {b['ipm_iterations_mean']:.1f} IPM iterations per step (max "
              f"{b['ipm_iterations_max']}), {b['ms_per_ipm_iteration']:.3f} ms each")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / 'benchmark_nmpc.csv', 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=[c for c, _ in COLUMNS])
        writer.writeheader()
        writer.writerows(rows)
    meta = {'casadi': ca.__version__, 'python': platform.python_version(),
            'machine': platform.processor() or platform.machine(), 'cpus': os.cpu_count(),
            'load_average': os.getloadavg(), 'time': time.strftime('%Y-%m-%dT%H:%M:%S'),
            'argv': sys.argv[1:], 'construction_s': build}
    (out / 'benchmark_nmpc.json').write_text(json.dumps(
        {'meta': meta, 'rows': rows, 'breakdown': parts}, indent=2, default=float))
    print(f'\nwrote {out / "benchmark_nmpc.csv"} and {out / "benchmark_nmpc.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
