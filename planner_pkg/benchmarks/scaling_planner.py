#!/usr/bin/env python3
"""HLT* scaling curves: planning time vs map cells, and vs path length (two PNGs + JSON).

1. Time vs map cells: seeded synthetic maps of growing size with the same clutter (random
   boxes, about 4 % of the cells) and the same query distribution (random free pairs 40-60 cells
   apart, seed 0); per map the median and p95 of HLT* (``planner.plan``, wall clock
   ``PlanResult.planning_time``, or the CPU time of the call with ``--clock cpu``, the
   default), the median of ``--repeats`` run medians, and the one-time
   hierarchy build (per-map preprocessing, excluded from the plan times).  With the map growing
   and the queries not, the plan time should stay flat: the search never touches the whole map.
2. Time vs path length: the HLT* rows of a Warframe results CSV of ``benchmark_planners.py``
   (``--csv``; default: the newest in ``benchmarks/results``), time against the benchmark's
   optimal length, per map, with binned medians.

    python planner_pkg/benchmarks/scaling_planner.py                # both plots, about 2 min
    python planner_pkg/benchmarks/scaling_planner.py --csv <a benchmark_planners.py CSV>
"""
import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
try:
    import planner_pkg  # noqa: F401
except ImportError:
    sys.path.insert(0, str(HERE.parent))

import matplotlib  # noqa: E402

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from core_pkg.geometry.grid import OccupancyGrid  # noqa: E402
from planner_pkg.hierarchy import get_hierarchy  # noqa: E402
from planner_pkg.hlt_star import get_fine_grid  # noqa: E402
from planner_pkg.planner import plan  # noqa: E402

SIZES = [(48, 48, 24), (96, 96, 48), (160, 160, 64), (240, 240, 96), (320, 320, 128)]


def box_map(shape, seed=0, fill=0.04):
    """Random axis-aligned boxes (edges 2-8 cells) until about `fill` of the cells is blocked."""
    rng = np.random.default_rng(seed)
    occ = np.zeros(shape, dtype=bool)
    n = int(fill * occ.size / 5.0 ** 3 * 1.3)
    lo = rng.integers(0, np.array(shape) - 2, size=(n, 3))
    size = rng.integers(2, 9, size=(n, 3))
    for a, s in zip(lo, size):
        occ[a[0]:a[0] + s[0], a[1]:a[1] + s[1], a[2]:a[2] + s[2]] = True
    return OccupancyGrid(occ)


def queries(grid, count, seed=0, dist=(40.0, 60.0)):
    rng = np.random.default_rng(seed)
    free = np.argwhere(~grid.blocked)
    out = []
    while len(out) < count:
        a, b = free[rng.integers(0, len(free), 2)]
        if dist[0] <= np.linalg.norm(a - b) <= dist[1]:
            out.append(grid.cell_to_world(np.array([a, b], dtype=float)))
    return out


def timed_plan(grid, start, goal, clock):
    """Seconds of one HLT* plan: wall (PlanResult.planning_time) or CPU of the call."""
    t = time.process_time()
    r = plan(grid, start, goal, 'hlt_star', verify=False)
    return r.planning_time if clock == 'wall' else time.process_time() - t


def map_scaling(args):
    rows = []
    for shape in SIZES:
        grid = box_map(shape, args.seed)
        t = time.perf_counter()
        get_fine_grid(grid)
        get_hierarchy(grid, 2, 3).build_all()
        build = time.perf_counter() - t
        qs = queries(grid, args.queries, args.seed)
        meds, p95s = [], []
        for _ in range(args.repeats):
            times = [timed_plan(grid, s, g, args.clock) for s, g in qs]
            meds.append(float(np.median(times)))
            p95s.append(float(np.percentile(times, 95)))
        rows.append({'shape': shape, 'cells': int(np.prod(shape)), 'build_s': build,
                     'median_s': float(np.median(meds)), 'p95_s': float(np.median(p95s)),
                     'run_medians_s': meds, 'run_p95s_s': p95s})
        print(f"{shape}: {rows[-1]['cells']:.2e} cells, build {build:.2f} s, median "
              f"{rows[-1]['median_s'] * 1e3:.2f} ms, p95 {rows[-1]['p95_s'] * 1e3:.2f} ms",
              flush=True)
    cells = [r['cells'] for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(cells, [r['median_s'] * 1e3 for r in rows], 'o-', label='HLT* median')
    ax.plot(cells, [r['p95_s'] * 1e3 for r in rows], 's--', label='HLT* p95')
    lo = [min(r['run_medians_s']) * 1e3 for r in rows]
    hi = [max(r['run_medians_s']) * 1e3 for r in rows]
    ax.fill_between(cells, lo, hi, alpha=0.25, label=f'spread of {args.repeats} run medians')
    ax.plot(cells, [r['build_s'] * 1e3 for r in rows], 'x:', label='hierarchy build (once per map)')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('map cells')
    ax.set_ylabel(f'time [ms] (plans: {args.clock}; build: wall)')
    ax.set_title(f'HLT* vs map size ({args.queries} queries 40-60 cells long per map)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / 'hlt_time_vs_cells.png', dpi=110)
    plt.close(fig)
    return rows


def newest_csv():
    found = sorted((HERE / 'results').glob('benchmark-*.csv'))
    return found[-1] if found else HERE / 'results' / 'benchmark_warframe.csv'


def length_scaling(path):
    meta = path.with_suffix('.json')
    clock = 'wall'
    if meta.exists():
        clock = json.loads(meta.read_text()).get('clock', 'wall').split()[0]
    by_map = {}
    with open(path, newline='') as f:
        for r in csv.DictReader(f):
            if r['alg'] == 'hlt_star' and r['status'] == 'found':
                by_map.setdefault(r['map'], []).append((float(r['opt']), float(r['time'])))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    out = {}
    for name, pts in sorted(by_map.items()):
        pts = np.array(pts)
        sc = ax.scatter(pts[:, 0], pts[:, 1] * 1e3, s=6, alpha=0.35)
        edges = np.quantile(pts[:, 0], np.linspace(0, 1, 7))
        mids, meds = [], []
        for a, b in zip(edges, edges[1:]):
            sel = (pts[:, 0] >= a) & (pts[:, 0] <= b)
            if sel.any():
                mids.append(float(np.median(pts[sel, 0])))
                meds.append(float(np.median(pts[sel, 1])))
        ax.plot(mids, np.array(meds) * 1e3, '-o', color=sc.get_facecolor()[0][:3], label=name)
        out[name] = {'bin_length_median': mids, 'bin_time_median_s': meds}
    ax.set_yscale('log')
    ax.set_xlabel('optimal 26-neighbour path length [cells]')
    ax.set_ylabel(f'HLT* time [ms] ({clock})')
    ax.set_title('HLT* vs path length (lines: binned medians)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--queries', type=int, default=40)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--csv', type=Path, default=None, help='Warframe results CSV')
    ap.add_argument('--clock', choices=('cpu', 'wall'), default='cpu',
                    help='plan times: CPU of each call (steadier on a shared machine) or wall')
    ap.add_argument('--out', type=Path, default=HERE / 'results')
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = map_scaling(args)
    path = args.csv or newest_csv()
    fig, lengths = length_scaling(path)
    fig.savefig(args.out / 'hlt_time_vs_length.png', dpi=110)
    plt.close(fig)
    result = {'clock': f'plans: {args.clock}; hierarchy build: wall (time.perf_counter)',
              'loadavg_1_5_15': os.getloadavg(), 'map_scaling': rows,
              'length_scaling': {'csv': str(path), 'maps': lengths},
              'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}
    (args.out / 'scaling_planner.json').write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out / 'hlt_time_vs_cells.png'}, {args.out / 'hlt_time_vs_length.png'}")


if __name__ == '__main__':
    main()
