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
import pickle
import platform
import subprocess
import sys
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baselines import DoMpcBaseline, IpoptBaseline  # noqa: E402

import nmpc_scenarios as sc  # noqa: E402
from mpc_pkg.nmpc import NmpcController, NmpcResult  # noqa: E402
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus  # noqa: E402
from core_pkg.model.quadrotor_model import QuadrotorParams  # noqa: E402
from core_pkg.model.state import RATES, VELOCITY  # noqa: E402

HERE = Path(__file__).resolve().parent
ACADOS_VENV = Path(os.environ.get('ACADOS_VENV', HERE.parents[1] / '.venv-acados'))


class AcadosProcess:
    """Baseline (c): acados (acados_baseline.py) in its own venv (setup_acados.sh) and process;
    one request per step over a pipe. solve() returns an NmpcResult whose solve_time_ms is the
    acados process's wall time of the step; last_cpu_ms / last_c_ms are its thread CPU time and
    acados' own time_tot of that step (the pipe is outside all three)."""

    def __init__(self) -> None:
        python = ACADOS_VENV / 'bin' / 'python'
        if not python.is_file():
            raise FileNotFoundError(f'no acados venv at {ACADOS_VENV} (create it with '
                                    f'bash mpc_pkg/benchmarks/setup_acados.sh)')
        self._proc = subprocess.Popen([str(python), str(HERE / 'acados_baseline.py')],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self.info = pickle.load(self._proc.stdout)
        self.config, self.u_eq = NmpcConfig(), QuadrotorParams().hover_thrust
        self._cloud = None
        self.last_cpu_ms = self.last_c_ms = float('nan')

    def _call(self, **request) -> dict:
        pickle.dump(request, self._proc.stdin)
        self._proc.stdin.flush()
        return pickle.load(self._proc.stdout)

    def reset(self) -> None:
        self._call(cmd='reset')

    def solve(self, x0, x_ref, obstacles) -> NmpcResult:
        if obstacles is not self._cloud:
            self._call(cmd='cloud', points=np.asarray(obstacles, dtype=float))
            self._cloud = obstacles
        r = self._call(cmd='solve', x0=np.asarray(x0, dtype=float),
                       x_ref=np.asarray(x_ref, dtype=float))
        self.last_cpu_ms, self.last_c_ms = r['cpu_ms'], r['c_ms']
        du = np.clip(r['du'], -self.config.du_max, self.config.du_max)
        status = (NmpcStatus.SOLVER_FAILED_FALLBACK if r['status'] != 0 else
                  NmpcStatus.SLACK_ACTIVE if r['max_slack'] > self.config.slack_tolerance
                  else NmpcStatus.OK)
        return NmpcResult(thrust=self.u_eq + du, du=du, status=status,
                          solve_time_ms=r['wall_ms'], sqp_iterations=1, cost=0.0,
                          max_slack=max(r['max_slack'], 0.0),
                          predicted_states=np.zeros((self.config.horizon + 1, 12)))

    def converge(self, x0, x_ref, obstacles, iterations: int, tol: float) -> dict:
        return self._call(cmd='converge', x0=np.asarray(x0, dtype=float),
                          x_ref=np.asarray(x_ref, dtype=float),
                          points=np.asarray(obstacles, dtype=float), iterations=iterations,
                          tol=tol)

    def close(self) -> None:
        if self._proc.poll() is None:
            pickle.dump({'cmd': 'quit'}, self._proc.stdin)
            self._proc.stdin.close()
            self._proc.wait(timeout=10)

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
    # the QP warm start as HPIPM does it (lambda, t >= 0.1 each: the default before 2026-12-24)
    'nmpc_hpipm_warm': lambda cache: NmpcController(NmpcConfig(cache_dir=cache,
                                                               hpipm_warm_mu=0.0)),
    # the same SQP iterated to convergence (|d du_0| < 1e-4 N, QP tolerance 1e-6, at most 10
    # iterations)
    'sqp_converged': lambda cache: NmpcController(NmpcConfig(cache_dir=cache, sqp_iterations=10,
                                                             sqp_step_tolerance=1e-4,
                                                             hpipm_tolerance=1e-6)),
    'ipopt_exact': lambda cache: IpoptBaseline(NmpcConfig(compiled=False)),
    'do_mpc': lambda cache: DoMpcBaseline(NmpcConfig(compiled=False)),
    # baseline (c): acados SQP-RTI in its own venv and process (skipped without the venv)
    'acados': lambda cache: AcadosProcess(),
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
    cpu, c_time = [], []
    remote = isinstance(controller, AcadosProcess)

    def solve(x0, x_ref, obstacles):
        t0 = time.thread_time()
        result = controller.solve(x0, x_ref, obstacles)
        cpu.append(controller.last_cpu_ms if remote else 1e3 * (time.thread_time() - t0))
        c_time.append(controller.last_c_ms if remote else np.nan)
        return result
    controller.reset()
    log = sc.run_closed_loop(solve, scenario, steps=steps)
    e = log.tracking_error
    ms = log.solve_ms
    return {
        'setup': name, 'scenario': scenario.name, 'steps': len(ms),
        'median_ms': np.median(ms), 'p95_ms': np.percentile(ms, 95),
        'p99_ms': np.percentile(ms, 99), 'max_ms': ms.max(), 'cpu_median_ms': np.median(cpu),
        'cpu_p99_ms': np.percentile(cpu, 99), 'c_median_ms': np.median(c_time),
        'c_p99_ms': np.percentile(c_time, 99), 'iterations': log.iterations.mean(),
        'rmse_3d': np.sqrt(np.mean(np.sum(e ** 2, axis=1))),
        'rmse_x': np.sqrt(np.mean(e[:, 0] ** 2)), 'rmse_y': np.sqrt(np.mean(e[:, 1] ** 2)),
        'rmse_z': np.sqrt(np.mean(e[:, 2] ** 2)), 'max_ex': np.abs(e[:, 0]).max(),
        'max_ey': np.abs(e[:, 1]).max(), 'max_ez': np.abs(e[:, 2]).max(),
        'violations': violations(log), 'min_obstacle_m': log.obstacle_distance.min(),
        'slack_steps': int(np.sum(log.status == NmpcStatus.SLACK_ACTIVE)),
        'fallback_steps': int(np.sum(log.status == NmpcStatus.SOLVER_FAILED_FALLBACK)),
    }


def breakdown(cache: str, scenario, steps, name: str = 'nmpc') -> dict:
    """Where the time of a set-up of our NMPC (the default: nmpc) goes on `scenario` (wall
    time, median per step): the stage Jacobians (generated C), the HPIPM driver (QP set-up and
    interior-point iterations), and Python around them (warm start, obstacle selection,
    packing, result); and the interior-point iterations per step (deterministic: the load does
    not change them)."""
    ctl = SETUPS[name](cache)
    step, inner = ctl._step, ctl._step.__call__
    per_solve = {'jac': [], 'qp': [], 'its': [], 'sqp': []}
    current = {'jac': 0.0, 'qp': 0.0, 'its': 0}

    class Timed:
        def reset(self):
            step.reset()

        def finish(self, *args):
            return step.finish(*args)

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
    return {'setup': name, 'scenario': scenario.name, 'solve_ms': np.median(total),
            'jacobians_ms': np.median(jac), 'qp_ms': np.median(qp),
            'python_ms': np.median(total - jac - qp),
            'ipm_iterations_mean': float(its.mean()), 'ipm_iterations_max': int(its.max()),
            'ipm_iterations_p99': float(np.percentile(its, 99)),
            'ms_per_ipm_iteration': float(qp.sum() / max(its.sum(), 1)),
            'sqp_iterations_mean': float(np.mean(per_solve['sqp']))}


def agreement(acados: AcadosProcess, scenarios, cache: str, every: int = 40,
              steps: int = 160) -> list:
    """Same OCP on both sides: from the states of a closed-loop run of the default (every
    `every` steps), both solved to convergence from a cold start (full-step Gauss-Newton SQP,
    50 iterations, QP tolerance 1e-10); the converged plans' largest differences."""
    tight = dict(cache_dir=cache, sqp_iterations=50, sqp_step_tolerance=0.0,
                 hpipm_tolerance=1e-10, hpipm_iter_max=200)
    ours = NmpcController(NmpcConfig(**tight))
    rows = []
    for scenario in scenarios:
        states = []

        def record(x0, x_ref, obstacles, ctl=NmpcController(NmpcConfig(cache_dir=cache))):
            states.append((x0, x_ref, obstacles))
            return ctl.solve(x0, x_ref, obstacles)
        sc.run_closed_loop(record, scenario, steps=steps)
        for k in range(every, steps, every):
            x0, x_ref, obstacles = states[k]
            ours.reset()
            mine = ours.solve(x0, x_ref, obstacles)
            plan_du = ours._plan[ours.layout.du_index]
            theirs = acados.converge(x0, x_ref, obstacles, 50, 1e-10)
            rows.append({'scenario': scenario.name, 'step': k, 'status': int(mine.status),
                         'acados_status': theirs['status'],
                         'du_diff': float(np.abs(plan_du - theirs['du_plan']).max()),
                         'x_diff': float(np.abs(mine.predicted_states
                                                - theirs['x_plan']).max())})
            print(f'  agreement {scenario.name} step {k}: max |du| diff {rows[-1]["du_diff"]:.1e}'
                  f' N', flush=True)
    acados.reset()
    return rows


def summarise(runs: list) -> dict:
    """One row from repeated runs of a set-up on a scenario: the median of the runs' timing
    statistics, their spread, and the tracking metrics of the first run (every run of a
    deterministic set-up flies the same trajectory)."""
    row = dict(runs[0])
    for key in ('median_ms', 'p95_ms', 'p99_ms', 'max_ms', 'cpu_median_ms', 'cpu_p99_ms',
                'c_median_ms', 'c_p99_ms'):
        row[key] = float(np.median([r[key] for r in runs]))
    medians = [r['median_ms'] for r in runs]
    cpu_medians = [r['cpu_median_ms'] for r in runs]
    row.update(runs=len(runs), median_min_ms=min(medians), median_max_ms=max(medians),
               cpu_median_min_ms=min(cpu_medians), cpu_median_max_ms=max(cpu_medians))
    return row


COLUMNS = [('setup', '%s'), ('scenario', '%s'), ('steps', '%d'), ('runs', '%d'),
           ('median_ms', '%.2f'), ('median_min_ms', '%.2f'), ('median_max_ms', '%.2f'),
           ('p95_ms', '%.2f'), ('p99_ms', '%.2f'), ('max_ms', '%.1f'), ('cpu_median_ms', '%.2f'),
           ('cpu_median_min_ms', '%.2f'), ('cpu_median_max_ms', '%.2f'), ('cpu_p99_ms', '%.2f'),
           ('c_median_ms', '%.2f'), ('c_p99_ms', '%.2f'), ('iterations', '%.2f'),
           ('rmse_3d', '%.4f'), ('rmse_x', '%.3f'), ('rmse_y', '%.3f'), ('rmse_z', '%.3f'),
           ('max_ex', '%.2f'), ('max_ey', '%.2f'), ('max_ez', '%.2f'),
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
    ap.add_argument('--no-agreement', action='store_true',
                    help='skip the check that acados and ours converge to the same plans')
    args = ap.parse_args(argv)
    warnings.filterwarnings('ignore', module='do_mpc')              # its optional features
    warnings.filterwarnings('ignore', message='\ncasadi: a numpy function')  # raised for do-mpc
    steps = args.steps or (100 if args.quick else None)
    scenarios = [sc.spiral_scenario(), sc.obstacle_scenario(), sc.paper_obstacles_scenario()]
    names = args.setups.split(',')
    controllers, build = {}, {}
    for name in list(names):
        t0 = time.perf_counter()
        try:
            controllers[name] = SETUPS[name](args.cache_dir)
        except FileNotFoundError as exc:        # acados without its venv
            print(f'[{name}] skipped: {exc}', flush=True)
            names.remove(name)
            continue
        build[name] = time.perf_counter() - t0
        print(f'[{name}] constructed in {build[name]:.1f} s', flush=True)
    agreement_rows = []
    if 'acados' in controllers and not args.no_agreement:
        agreement_rows = agreement(controllers['acados'], scenarios[1:], args.cache_dir)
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
    for controller in controllers.values():
        if isinstance(controller, AcadosProcess):
            controller.close()
    rows = [summarise(r) for r in runs.values()]
    parts = [] if args.quick else [breakdown(args.cache_dir, s, steps, name)
                                   for name in ('nmpc', 'nmpc_hpipm_warm') if name in names
                                   for s in scenarios]
    print()
    print_table(rows)
    for a in agreement_rows:
        print(f"agreement with acados, {a['scenario']} step {a['step']}: converged plans differ "
              f"by max |du| {a['du_diff']:.1e} N, max |x| {a['x_diff']:.1e}")
    for b in parts:
        print(f"\nbreakdown {b['setup']}, {b['scenario']} (wall, median per step): solve "
              f"{b['solve_ms']:.2f} ms = stage Jacobians {b['jacobians_ms']:.2f} + HPIPM "
              f"{b['qp_ms']:.2f} + Python {b['python_ms']:.2f}; {b['sqp_iterations_mean']:.2f} "
              f"SQP iterations, {b['ipm_iterations_mean']:.2f} IPM iterations per step (p99 "
              f"{b['ipm_iterations_p99']:.0f}, max {b['ipm_iterations_max']}), "
              f"{b['ms_per_ipm_iteration']:.3f} ms each")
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
        {'meta': meta, 'rows': rows, 'breakdown': parts, 'acados_agreement': agreement_rows},
        indent=2, default=float))
    print(f'\nwrote {out / "benchmark_nmpc.csv"} and {out / "benchmark_nmpc.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
