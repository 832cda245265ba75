#!/usr/bin/env python3
"""Benchmark A*, Lazy Theta* and HLT* side by side on Warframe 3D voxel maps (Moving AI).

For each map: N seeded random scenarios of the .3dscen file; for every scenario the three
planners run one after the other in this process (so machine load hits all of them
alike), through the ``planner.plan`` façade on the raw grid (inflation 0: the benchmark's
optimal lengths are for the raw grid), start/goal at the scenario's cell centres.

With ``--repeats R`` all scenarios are timed R times (R runs); the times reported are the
median of the R run medians (and of the run p95s), with every run's value in the JSON
(``run_medians_s``, ``run_p95s_s``): wall clock (``PlanResult.planning_time``), or with
``--clock cpu`` the CPU time of each call (steadier on a shared machine).
``--reference CSV`` takes the lengths of algorithms not run now from an earlier run of the same
scenarios (deterministic), e.g. to get HLT*/LT* without re-running Lazy Theta*.

Reported per map and algorithm: median / p95 planning time (s; one-time per-map
preprocessing excluded and reported separately), median expansions and line-of-sight
checks, path length / 26-neighbour optimum and / straight line, failures and timeouts,
peak Python memory of one plan() call (tracemalloc, on a separate small pass so that it
does not slow the timed runs), and the project's target checks.  Every returned path is
re-validated with exact line of sight outside the timed region.

    python3 planner_pkg/benchmarks/benchmark_planners.py --maps DA1 --scenarios 20
"""
import argparse
import csv
import json
import math
import os
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
try:  # the built package (with its compiled line-of-sight kernel, if built) ...
    import planner_pkg  # noqa: F401
except ImportError:  # ... else the source checkout (pure-Python line of sight)
    sys.path.insert(0, str(HERE.parent))

import planner_pkg  # noqa: E402
from core_pkg.geometry.errors import PlanningError, PlanningTimeoutError  # noqa: E402
from core_pkg.geometry.grid import OccupancyGrid  # noqa: E402
from planner_pkg.hierarchy import get_hierarchy  # noqa: E402
from planner_pkg.hlt_star import HLTParams, get_fine_grid  # noqa: E402
from planner_pkg.line_of_sight import BACKEND, visible  # noqa: E402
from planner_pkg.planner import plan  # noqa: E402
from planner_pkg.warframe import load_scenarios, sample_scenarios  # noqa: E402
from sim_pkg.sim.worlds import read_3dmap  # noqa: E402

ALGS = ('a_star', 'lazy_theta_star', 'hlt_star')
TARGETS = {
    'hlt_le_opt_frac': 0.99,      # HLT* length <= optimum on >= 99 % of problems
    'hlt_over_lt_mean': 1.02,     # mean HLT*/LT* length <= 1.02
    'speedup_vs_astar': 10.0,     # median A* time / median HLT* time >= 10
    'speedup_vs_lt': 3.0,         # median LT* time / median HLT* time >= 3
    'da1_median_s': 0.050,        # HLT* median <= 50 ms on DA1
}


def default_warframe_dir():
    env = os.environ.get('WARFRAME_DIR')
    if env:
        return Path(env)
    return HERE.parents[1] / '..' / 'shared' / 'benchmarks' / 'warframe'  # <repo>/../shared/...


def pct(values: list, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else float('nan')


def mean(values: list) -> float:
    return float(np.mean(values)) if len(values) else float('nan')


CLOCK = {'wall': time.perf_counter, 'cpu': time.process_time}
_clock = ['wall']


def run_one(grid, alg, sc, time_limit, params):
    """One plan() call; 'time' is its wall time (PlanResult.planning_time) or, with
    ``--clock cpu``, the CPU time of the call (less sensitive to other jobs on the machine)."""
    c = grid.cell_to_world(np.array([sc.start, sc.goal], dtype=float))
    now = CLOCK[_clock[0]]
    t = now()
    try:
        r = plan(grid, c[0], c[1], alg, time_limit=time_limit, verify=False, **params)
    except PlanningTimeoutError:
        return {'status': 'timeout', 'time': now() - t}
    except PlanningError as e:
        return {'status': 'error:' + type(e).__name__, 'time': now() - t}
    elapsed = now() - t
    return {'status': 'found', 'time': r.planning_time if _clock[0] == 'wall' else elapsed,
            'result': r}


def valid_path(grid, cells):
    fine = get_fine_grid(grid)
    return all(visible(fine, fine.node(a), fine.node(b)) for a, b in zip(cells, cells[1:]))


def summarise(rows, alg):
    rs = [r for r in rows if r['alg'] == alg]
    ok = [r for r in rs if r['status'] == 'found']
    times = [r['time'] for r in rs]  # timeouts count with their (censored) time
    out = {
        'n': len(rs), 'found': len(ok),
        'timeouts': sum(r['status'] == 'timeout' for r in rs),
        'errors': sum(r['status'].startswith('error') for r in rs),
        'invalid_paths': sum(not r['valid'] for r in ok),
        'time_median_s': pct(times, 50), 'time_p95_s': pct(times, 95),
        'expansions_median': pct([r['expansions'] for r in ok], 50),
        'los_checks_median': pct([r['los_checks'] for r in ok], 50),
        'len_over_opt_mean': mean([r['len_over_opt'] for r in ok]),
        'len_over_opt_max': float(np.max([r['len_over_opt'] for r in ok])) if ok else float('nan'),
        'frac_le_opt': mean([r['len_over_opt'] <= 1 + 1e-9 for r in ok]),
        'len_over_straight_mean': mean([r['len_over_straight'] for r in ok]),
    }
    if alg == 'a_star':
        out['opt_mismatches'] = sum(abs(r['len_over_opt'] - 1) * r['opt'] > 1e-6 for r in ok)
    return out


def memory_pass(grid, scens, params, time_limit):
    """Peak traced memory (MB) of single plan() calls, per algorithm (max over scens)."""
    peaks = {}
    for alg in ALGS:
        peak = 0
        for sc in scens:
            tracemalloc.start()
            run_one(grid, alg, sc, time_limit, params.get(alg, {}))
            peak = max(peak, tracemalloc.get_traced_memory()[1])
            tracemalloc.stop()
        peaks[alg] = peak / 1e6
    return peaks


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--warframe-dir', type=Path, default=default_warframe_dir())
    ap.add_argument('--maps', default='Complex,DA1,BC1')
    ap.add_argument('--scenarios', type=int, default=200)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--time-limit', type=float, default=60.0, help='per plan() call, s')
    ap.add_argument('--algorithms', default=','.join(ALGS))
    ap.add_argument('--memory-scenarios', type=int, default=5,
                    help='median-length scenarios of the tracemalloc pass (0: skip)')
    ap.add_argument('--hlt', default='{}', help='JSON dict of HLTParams overrides')
    ap.add_argument('--repeats', type=int, default=1,
                    help='timed runs over all scenarios; times are the median of the run medians')
    ap.add_argument('--reference', type=Path, default=None,
                    help='results CSV of an earlier run (same seed): lengths of the algorithms '
                         'not run now, for the HLT*/LT* ratio')
    ap.add_argument('--clock', choices=sorted(CLOCK), default='wall',
                    help='wall: PlanResult.planning_time; cpu: process time of the plan() call')
    ap.add_argument('--out', type=Path, default=HERE / 'results')
    args = ap.parse_args(argv)
    _clock[0] = args.clock
    reference = {}
    if args.reference is not None:
        with open(args.reference, newline='') as f:
            for r in csv.DictReader(f):
                if r['status'] == 'found':
                    reference[(r['map'], int(r['scenario']), r['alg'])] = float(r['length'])

    algs = [a for a in args.algorithms.split(',') if a]
    params = {'hlt_star': json.loads(args.hlt)}
    hp = {**HLTParams().__dict__, **params['hlt_star']}
    args.out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime('%Y%m%d-%H%M%S')
    all_rows, summary = [], {'clock': ('wall (time.perf_counter: PlanResult.planning_time)'
                                       if args.clock == 'wall' else
                                       'cpu (time.process_time of each plan() call)'),
                             'loadavg_1_5_15': os.getloadavg(),
                             'args': {k: str(v) for k, v in vars(args).items()}, 'hlt_params': hp,
                             'line_of_sight_backend': BACKEND, 'maps': {}}
    print(f'planner_pkg from {Path(planner_pkg.__file__).parent}; line-of-sight backend: {BACKEND} '
          '(PLANNER_PKG_PURE_PYTHON=1 forces python)')
    for name in [m for m in args.maps.split(',') if m]:
        t = time.perf_counter()
        grid = OccupancyGrid(read_3dmap(args.warframe_dir / f'{name}.3dmap'))
        t_load = time.perf_counter() - t
        t = time.perf_counter()
        get_fine_grid(grid)
        t_fine = time.perf_counter() - t
        t = time.perf_counter()
        get_hierarchy(grid, hp['cluster_size'], hp['levels']).build_all()  # not in timed runs
        t_hier = time.perf_counter() - t
        scens = sample_scenarios(load_scenarios(args.warframe_dir / f'{name}.3dmap.3dscen'),
                                 args.scenarios, args.seed)
        print(f'\n== {name} {grid.shape}: load {t_load:.2f} s, search grid {t_fine:.2f} s, '
              f'HLT* hierarchy {t_hier:.2f} s, {len(scens)} scenarios', flush=True)
        rows = []
        run_times = {alg: [] for alg in algs}          # per repeat: the times of all scenarios
        for repeat in range(1, args.repeats):           # extra timed runs (quality: the first)
            for alg in algs:
                run_times[alg].append([run_one(grid, alg, sc, args.time_limit,
                                               params.get(alg, {}))['time'] for sc in scens])
        for k, sc in enumerate(scens):
            straight = math.dist(sc.start, sc.goal)
            for alg in algs:
                o = run_one(grid, alg, sc, args.time_limit, params.get(alg, {}))
                row = {'map': name, 'scenario': sc.index, 'alg': alg, 'status': o['status'],
                       'time': o['time'], 'opt': sc.length, 'straight': straight,
                       'expansions': '', 'los_checks': '', 'length': '', 'len_over_opt': '',
                       'len_over_straight': '', 'valid': '', 'levels': ''}
                if o['status'] == 'found':
                    r = o['result']
                    row.update(expansions=r.expansions, los_checks=r.los_checks, length=r.length,
                               len_over_opt=r.length / sc.length,
                               len_over_straight=r.length / straight,
                               valid=valid_path(grid, [tuple(c) for c in r.cells.tolist()]),
                               levels='/'.join(map(str, r.levels_used)))
                rows.append(row)
            if (k + 1) % 20 == 0:
                print(f'  {k + 1}/{len(scens)} scenarios', flush=True)
        ms = {alg: summarise(rows, alg) for alg in algs}
        for alg in algs:
            runs = run_times[alg] + [[r['time'] for r in rows if r['alg'] == alg]]
            meds = [float(np.median(t)) for t in runs]
            p95s = [float(np.percentile(t, 95)) for t in runs]
            ms[alg].update(time_median_s=float(np.median(meds)), time_p95_s=float(np.median(p95s)),
                           run_medians_s=meds, run_p95s_s=p95s)
        if args.memory_scenarios > 0:  # the problems of median length: representative, not slowest
            by_len = sorted(scens, key=lambda sc: sc.length)
            mid = len(by_len) // 2
            lo = max(0, mid - args.memory_scenarios // 2)
            peaks = memory_pass(grid, by_len[lo:lo + args.memory_scenarios], params,
                                args.time_limit)
            for alg in algs:
                ms[alg]['peak_traced_mb'] = peaks[alg]
        # length ratio HLT*/LT* on problems both solved
        if 'hlt_star' in algs and ('lazy_theta_star' in algs or reference):
            by = {}
            for (m, scenario, alg), length in reference.items():
                if m == name and alg not in algs:
                    by.setdefault(scenario, {})[alg] = length
            for r in rows:
                if r['status'] == 'found':
                    by.setdefault(r['scenario'], {})[r['alg']] = r['length']
            ratios = [d['hlt_star'] / d['lazy_theta_star'] for d in by.values()
                      if 'hlt_star' in d and 'lazy_theta_star' in d]
            ms['hlt_star']['len_over_lt_mean'] = float(np.mean(ratios)) if ratios else float('nan')
            ms['hlt_star']['len_over_lt_max'] = float(np.max(ratios)) if ratios else float('nan')
        checks = {}
        if 'hlt_star' in algs:
            h = ms['hlt_star']
            checks['hlt_le_opt_frac>=0.99'] = h['frac_le_opt'] >= TARGETS['hlt_le_opt_frac']
            if 'len_over_lt_mean' in h:
                checks['hlt/lt_mean<=1.02'] = h['len_over_lt_mean'] <= TARGETS['hlt_over_lt_mean']
            if 'a_star' in algs:
                sp = ms['a_star']['time_median_s'] / h['time_median_s']
                h['speedup_vs_astar'] = sp
                checks['speedup_vs_astar>=10'] = sp >= TARGETS['speedup_vs_astar']
            if 'lazy_theta_star' in algs:
                sp = ms['lazy_theta_star']['time_median_s'] / h['time_median_s']
                h['speedup_vs_lt'] = sp
                checks['speedup_vs_lt>=3'] = sp >= TARGETS['speedup_vs_lt']
            if name == 'DA1':
                checks['median<=50ms'] = h['time_median_s'] <= TARGETS['da1_median_s']
        summary['maps'][name] = {'shape': grid.shape, 'load_s': t_load, 'search_grid_s': t_fine,
                                 'hierarchy_s': t_hier, 'algorithms': ms, 'targets': checks}
        print_table(name, ms, checks)
        all_rows.extend(rows)
    summary['max_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    csv_path = args.out / f'benchmark-{stamp}.csv'
    with open(csv_path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(all_rows[0].keys()) if all_rows else ['map'])
        w.writeheader()
        w.writerows(all_rows)
    json_path = args.out / f'benchmark-{stamp}.json'
    json_path.write_text(json.dumps(summary, indent=2, default=str))
    print(f"\nprocess peak RSS {summary['max_rss_mb']:.0f} MB; wrote {csv_path} and {json_path}")
    return summary


def print_table(name, ms, checks):
    hdr = (f"{'algorithm':16} {'med ms':>8} {'p95 ms':>8} {'exp':>8} {'LOS':>7} {'L/opt':>7} "
           f"{'max':>6} {'<=opt':>6} {'L/str':>6} {'L/LT*':>6} {'peakMB':>7} {'fail':>4} "
           f"{'t/o':>4} {'bad':>4}")
    print(f"\n{name}\n{hdr}\n{'-' * len(hdr)}")
    for alg, s in ms.items():
        if len(s['run_medians_s']) > 1:
            print(f"{alg}: median / p95 of {len(s['run_medians_s'])} runs: median ms "
                  + ' '.join(f'{v * 1e3:.2f}' for v in s['run_medians_s']) + '; p95 ms '
                  + ' '.join(f'{v * 1e3:.2f}' for v in s['run_p95s_s']))
        print(f"{alg:16} {s['time_median_s'] * 1e3:8.1f} {s['time_p95_s'] * 1e3:8.1f} "
              f"{s['expansions_median']:8.0f} {s['los_checks_median']:7.0f} "
              f"{s['len_over_opt_mean']:7.4f} "
              f"{s['len_over_opt_max']:6.3f} {s['frac_le_opt']:6.3f} "
              f"{s['len_over_straight_mean']:6.3f} "
              f"{s.get('len_over_lt_mean', float('nan')):6.3f} "
              f"{s.get('peak_traced_mb', float('nan')):7.1f} "
              f"{s['errors']:4d} {s['timeouts']:4d} {s['invalid_paths']:4d}")
    if 'a_star' in ms:
        print(f"A* length mismatches vs benchmark optimum: {ms['a_star']['opt_mismatches']}")
    h = ms.get('hlt_star', {})
    if 'speedup_vs_astar' in h or 'speedup_vs_lt' in h:
        print(f"HLT* speed-up: vs A* {h.get('speedup_vs_astar', float('nan')):.1f}x, "
              f"vs Lazy Theta* {h.get('speedup_vs_lt', float('nan')):.1f}x")
    print('targets: ' + ', '.join(f"{k} {'PASS' if v else 'FAIL'}" for k, v in checks.items()))


if __name__ == '__main__':
    main()
