#!/usr/bin/env python3
"""Scaling of the NMPC step (the default set-up, NmpcConfig()) with the number of obstacle
points k in the OCP (1 to 30, N = 25) and with the horizon N (10 to 50, k = 6): closed loop on
the obstacle course of nmpc_scenarios (the sim_pkg simulator as the plant), thread CPU time per
solve() (all Python included), median and p99 per run; every point runs --repeats times,
interleaved (a slow spell of the shared machine hits all points), and the plots show the median
of the run medians with their spread (the bars: smallest and largest run median) and the p99.

    source tools/bootstrap.sh
    python mpc_pkg/benchmarks/scaling_nmpc.py [--steps 200] [--repeats 2] [--out DIR]

Writes nmpc_scaling_k.png, nmpc_scaling_n.png and nmpc_scaling.json into --out (default
results/). A new N compiles its stage Jacobians once (cached); k needs no new code.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nmpc_scenarios as sc  # noqa: E402
from mpc_pkg.nmpc import NmpcController  # noqa: E402
from mpc_pkg.nmpc_config import NmpcConfig  # noqa: E402

K_VALUES = (1, 2, 4, 6, 10, 15, 20, 30)
N_VALUES = (10, 15, 20, 25, 30, 40, 50)


def run(controller: NmpcController, scenario, steps: int) -> dict:
    """One closed-loop run: CPU ms per solve (median, p99), 3-D RMSE, SQP iterations."""
    cpu = []

    def solve(x0, x_ref, obstacles):
        t0 = time.thread_time()
        result = controller.solve(x0, x_ref, obstacles)
        cpu.append(1e3 * (time.thread_time() - t0))
        return result
    controller.reset()
    log = sc.run_closed_loop(solve, scenario, steps=steps, horizon=controller.config.horizon)
    e = log.tracking_error
    return {'cpu_median_ms': float(np.median(cpu)), 'cpu_p99_ms': float(np.percentile(cpu, 99)),
            'rmse_3d': float(np.sqrt(np.mean(np.sum(e ** 2, axis=1)))),
            'sqp_iterations': float(log.iterations.mean()),
            'min_obstacle_m': float(log.obstacle_distance.min())}


def summarise(runs: list) -> dict:
    medians = [r['cpu_median_ms'] for r in runs]
    return {'cpu_median_ms': float(np.median(medians)), 'cpu_median_min_ms': min(medians),
            'cpu_median_max_ms': max(medians),
            'cpu_p99_ms': float(np.median([r['cpu_p99_ms'] for r in runs])),
            'rmse_3d': runs[0]['rmse_3d'], 'sqp_iterations': runs[0]['sqp_iterations'],
            'min_obstacle_m': runs[0]['min_obstacle_m'], 'runs': len(runs)}


def plot(rows: list, key: str, label: str, path: Path, title: str) -> None:
    x = np.array([r[key] for r in rows])
    med = np.array([r['cpu_median_ms'] for r in rows])
    lo = med - np.array([r['cpu_median_min_ms'] for r in rows])
    hi = np.array([r['cpu_median_max_ms'] for r in rows]) - med
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.errorbar(x, med, yerr=[lo, hi], marker='o', capsize=3, label='median (spread of runs)')
    ax.plot(x, [r['cpu_p99_ms'] for r in rows], marker='s', linestyle='--', label='p99')
    ax.set_xlabel(label)
    ax.set_ylabel('NMPC step, thread CPU time [ms]')
    ax.set_title(title)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--steps', type=int, default=200, help='closed-loop steps per run')
    ap.add_argument('--repeats', type=int, default=2, help='interleaved runs per point')
    ap.add_argument('--out', default=str(here / 'results'))
    ap.add_argument('--cache-dir', default='')
    args = ap.parse_args(argv)
    scenario = sc.obstacle_scenario()
    points = [('k', k, NmpcConfig(cache_dir=args.cache_dir, n_obstacles=k)) for k in K_VALUES]
    points += [('N', n, NmpcConfig(cache_dir=args.cache_dir, horizon=n)) for n in N_VALUES]
    controllers = {}
    for axis, value, config in points:
        controllers[axis, value] = NmpcController(config)
        print(f'[{axis} = {value}] ready', flush=True)
    runs = {key: [] for key in controllers}
    for repeat in range(args.repeats):
        for key, controller in controllers.items():
            runs[key].append(run(controller, scenario, args.steps))
            print(f'  run {repeat + 1} {key[0]} = {key[1]}: CPU median '
                  f'{runs[key][-1]["cpu_median_ms"]:.2f} ms', flush=True)
    rows = {'k': [], 'N': []}
    for (axis, value), r in runs.items():
        rows[axis].append(dict(summarise(r), **{axis: value}))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()
    note = f'obstacle course, {args.steps} steps, {args.repeats} runs; load {load[0]:.1f}'
    plot(rows['k'], 'k', 'obstacle points k in the OCP (N = 25)', out / 'nmpc_scaling_k.png',
         f'NMPC step vs k ({note})')
    plot(rows['N'], 'N', 'horizon N (k = 6)', out / 'nmpc_scaling_n.png',
         f'NMPC step vs N ({note})')
    meta = {'time': time.strftime('%Y-%m-%dT%H:%M:%S'), 'load_average': load,
            'argv': sys.argv[1:], 'clock': 'thread CPU time per solve()'}
    (out / 'nmpc_scaling.json').write_text(json.dumps({'meta': meta, **rows}, indent=2))
    for axis in ('k', 'N'):
        print(f'\n| {axis} | CPU median ms (run medians) | p99 ms | 3-D RMSE m | SQP it. |')
        print('|---|---|---|---|---|')
        for r in rows[axis]:
            print(f"| {r[axis]} | {r['cpu_median_ms']:.2f} ({r['cpu_median_min_ms']:.2f}-"
                  f"{r['cpu_median_max_ms']:.2f}) | {r['cpu_p99_ms']:.2f} | {r['rmse_3d']:.3f} | "
                  f"{r['sqp_iterations']:.2f} |")
    print(f'\nwrote {out}/nmpc_scaling_k.png, nmpc_scaling_n.png, nmpc_scaling.json')
    return 0


if __name__ == '__main__':
    sys.exit(main())
