#!/usr/bin/env python3
"""Closed-loop benchmark of the NMPC set-ups and the baselines, side by side in one run.

Each set-up flies the spiral (no obstacles) and the obstacle course of mpc_pkg.nmpc_scenarios
with the model in the loop (RK4, 10 substeps); the table reports solve time per step (wall and
thread CPU time: the machine is shared, CPU time is the steadier number), iterations, tracking,
constraint violations on the simulated state and the closest approach to the obstacle cloud.
A breakdown shows where the time of the chosen set-up (rti_compiled) goes.

    source tools/bootstrap.sh
    pip install do-mpc==5.1.2            # baseline only
    python mpc_pkg/benchmarks/benchmark_nmpc.py [--quick] [--steps N] [--out DIR]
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

from mpc_pkg import codegen, nmpc_scenarios as sc, ocp as ocp_module  # noqa: E402
from mpc_pkg.nmpc import NmpcController  # noqa: E402
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus  # noqa: E402
from mpc_pkg.ocp import Ocp  # noqa: E402
from sim_pkg import quadrotor_model  # noqa: E402
from mpc_pkg.sqp_step import hpipm_options  # noqa: E402

SETUPS = {
    # the chosen one: one Gauss-Newton SQP iteration per step (RTI), compiled, hpipm speed_abs
    'rti_compiled': lambda cache: NmpcController(NmpcConfig(cache_dir=cache)),
    'rti_uncompiled': lambda cache: NmpcController(NmpcConfig(compiled=False)),
    # the same with a second iteration on the steps whose first step max |dw| >= 0.05
    'rti2_compiled': lambda cache: NmpcController(NmpcConfig(cache_dir=cache, sqp_iterations=2,
                                                             sqp_step_tolerance=0.05)),
    # the same SQP run to convergence (|step| < 1e-4, at most 10 iterations), compiled
    'sqp_compiled': lambda cache: NmpcController(NmpcConfig(cache_dir=cache, sqp_iterations=10)),
    'ipopt_exact': lambda cache: IpoptBaseline(NmpcConfig(compiled=False)),
    'do_mpc': lambda cache: DoMpcBaseline(NmpcConfig(compiled=False)),
}
CONFIG = NmpcConfig()
TOL = 1e-6


def violations(log) -> int:
    """Steps at which any bound of Table 1 / Eq. (10) is exceeded on the simulated state."""
    c = CONFIG
    x, e = log.x[1:], log.tracking_error[1:]
    bad = (np.any(np.abs(log.du) > c.du_max + TOL, axis=1)
           | np.any(np.abs(x[:, 3:6]) > c.v_max + TOL, axis=1)
           | np.any(np.abs(x[:, 9:12]) > c.omega_max + TOL, axis=1)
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
        'rmse_x': np.sqrt(np.mean(e[:, 0] ** 2)), 'rmse_y': np.sqrt(np.mean(e[:, 1] ** 2)),
        'rmse_z': np.sqrt(np.mean(e[:, 2] ** 2)), 'max_ex': np.abs(e[:, 0]).max(),
        'max_ey': np.abs(e[:, 1]).max(), 'max_ez': np.abs(e[:, 2]).max(),
        'violations': violations(log), 'min_obstacle_m': log.obstacle_distance.min(),
        'slack_steps': int(np.sum(log.status == NmpcStatus.SLACK_ACTIVE)),
        'fallback_steps': int(np.sum(log.status == NmpcStatus.SOLVER_FAILED_FALLBACK)),
    }


def breakdown(cache: str, scenario, steps) -> dict:
    """Where the time of rti_compiled goes on `scenario`: Python around the compiled step, the
    compiled linearisation alone, the rest of the step (hpipm QP incl. CasADi's interface),
    and hpipm's interior-point iterations (replayed through the uncompiled plugin)."""
    ctl = NmpcController(NmpcConfig(cache_dir=cache))
    step, calls, step_ms, total_ms = ctl._step, [], [], []

    def timed_step(w, x0, p):
        calls.append((w.copy(), x0.copy(), p.copy()))
        t0 = time.thread_time()
        out = step(w, x0, p)
        step_ms.append(1e3 * (time.thread_time() - t0))
        return out
    ctl._step = timed_step

    def solve(*args):
        t0 = time.thread_time()
        result = ctl.solve(*args)
        total_ms.append(1e3 * (time.thread_time() - t0))
        return result
    sc.run_closed_loop(solve, scenario, steps=steps)
    ocp = Ocp(CONFIG, ctl.params)
    key = codegen.cache_key(dict(CONFIG.problem_dict(), part='linearization'),
                            [ocp_module.__file__, quadrotor_model.__file__])
    lin, _ = codegen.load_or_build('nmpc_linearization', key, ctl.config.cache_path,
                                   lambda: ocp.linearization, CONFIG.hpipm_mode,
                                   CONFIG.compiler_flags)
    lin_ms = []
    for w, _x0, p in calls:
        t0 = time.thread_time()
        lin(w, p)
        lin_ms.append(1e3 * (time.thread_time() - t0))
    opts = hpipm_options(CONFIG, ocp)
    qp = ca.conic('qp', 'hpipm', {'h': ocp.hessian.sparsity(), 'a': ocp.jacobian_sparsity}, opts)
    iters, per_iter = [], []
    for w, x0, p in calls:
        grad, g, jac = ocp.linearization(w, p)
        g = g.full().reshape(-1)
        lbw, ubw = ocp.lbw.copy(), ocp.ubw.copy()
        lbw[:12] = ubw[:12] = x0
        qp(h=ocp.hessian, g=grad, a=jac, lba=ocp.lbg - g, uba=ocp.ubg - g,
           lbx=lbw - w, ubx=ubw - w)
        st = qp.stats()
        iters.append(st['iter_count'])
        per_iter.append(1e3 * st['t_proc_solver'] / max(st['iter_count'], 1))
    out = {'scenario': scenario.name, 'solve_cpu_ms': np.median(total_ms),
           'step_cpu_ms': np.median(step_ms), 'linearization_cpu_ms': np.median(lin_ms),
           'python_overhead_ms': np.median(np.array(total_ms) - np.array(step_ms)),
           'hpipm_iterations_mean': float(np.mean(iters)),
           'hpipm_iterations_max': int(np.max(iters)),
           'hpipm_ms_per_iteration': np.median(per_iter)}
    out['qp_cpu_ms'] = out['step_cpu_ms'] - out['linearization_cpu_ms']
    return out


COLUMNS = [('setup', '%s'), ('scenario', '%s'), ('steps', '%d'), ('median_ms', '%.2f'),
           ('p95_ms', '%.2f'), ('p99_ms', '%.2f'), ('max_ms', '%.1f'), ('cpu_median_ms', '%.2f'),
           ('cpu_p99_ms', '%.2f'), ('iterations', '%.1f'), ('rmse_x', '%.3f'), ('rmse_y', '%.3f'),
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
    ap.add_argument('--out', default=str(here / 'results'), help='directory for CSV and JSON')
    ap.add_argument('--cache-dir', default='', help='compiled-solver cache (default: XDG cache)')
    args = ap.parse_args(argv)
    warnings.filterwarnings('ignore', module='do_mpc')              # its optional features
    warnings.filterwarnings('ignore', message='\ncasadi: a numpy function')  # raised for do-mpc
    steps = args.steps or (100 if args.quick else None)
    scenarios = [sc.spiral_scenario(), sc.obstacle_scenario()]
    rows, build = [], {}
    for name in args.setups.split(','):
        t0 = time.perf_counter()
        controller = SETUPS[name](args.cache_dir)
        build[name] = time.perf_counter() - t0
        print(f'[{name}] constructed in {build[name]:.1f} s', flush=True)
        baseline = name in ('ipopt_exact', 'do_mpc')
        n = min(steps or 10 ** 6, 40) if args.quick and baseline else steps
        for scenario in scenarios:
            rows.append(run_setup(name, controller, scenario, n))
            print(f'  {scenario.name}: median {rows[-1]["median_ms"]:.2f} ms', flush=True)
    parts = [] if args.quick else [breakdown(args.cache_dir, s, steps) for s in scenarios]
    print()
    print_table(rows)
    for b in parts:
        print(f"\nbreakdown rti_compiled, {b['scenario']} (thread CPU, median per step): "
              f"solve {b['solve_cpu_ms']:.2f} ms = Python {b['python_overhead_ms']:.2f} + "
              f"linearisation {b['linearization_cpu_ms']:.2f} + QP {b['qp_cpu_ms']:.2f}; "
              f"hpipm {b['hpipm_iterations_mean']:.1f} iterations (max "
              f"{b['hpipm_iterations_max']}), {b['hpipm_ms_per_iteration']:.2f} ms each")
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
