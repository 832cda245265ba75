"""Wall time per simulated second of a lockstep fleet, for 1, 2, 4, 8 drones.

Each run is `tools/demo.py --drones N --layout lanes --no-bag --no-figures`: one simulator, a
planner and an NMPC per drone (compiled), every drone 8 m along its own lane (3 m apart, beside
paper_obstacles' cylinder and sphere), from the unpause until every drone reached its goal; the
demo prints wall / sim for that span. No recorder (it does not hold up lockstep, but it takes CPU).
The load average before each run is printed too (the machine may be shared).

    python tools/benchmark_fleet.py                      # 1 2 4 8 drones, one run each
    python tools/benchmark_fleet.py --drones 1 2 --repeats 3

Run it in a sourced workspace (source tools/bootstrap.sh) with its own ROS_DOMAIN_ID.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
WALL = re.compile(r'wall / sim\s+([\d.]+) s wall for ([\d.]+) s simulated')


def run(n: int, layout: str) -> tuple[float, float, float, bool]:
    """(wall s, simulated s, load average before, all goals reached) of one fleet flight."""
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(REPO / 'tools' / 'demo.py'), '--drones', str(n), '--layout',
               layout, '--no-bag', '--no-figures', '--out', str(Path(tmp) / 'bag')]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    found = WALL.search(done.stdout)
    if not found:
        raise RuntimeError(f'{n} drones: no summary\n{done.stdout}\n{done.stderr}')
    reached = f'goals reached {n} of {n}' in done.stdout
    return float(found.group(1)), float(found.group(2)), load, reached


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--drones', type=int, nargs='+', default=[1, 2, 4, 8])
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--layout', choices=('lanes', 'crossing'), default='lanes')
    ap.add_argument('--plot', type=Path, help='write wall / sim against drones as a PNG')
    args = ap.parse_args()
    print(f'{os.cpu_count()} CPUs; layout {args.layout}')
    print('| drones | simulated s | wall s | wall / sim | wall per drone-step ms | load before '
          '| all reached |')
    print('|---|---|---|---|---|---|---|')
    ratios: dict[int, list[float]] = {}
    for n in args.drones:
        for _ in range(args.repeats):
            wall, sim, load, reached = run(n, args.layout)
            per = 1e3 * wall / (sim / 0.05) / n
            ratios.setdefault(n, []).append(wall / sim)
            print(f'| {n} | {sim:.2f} | {wall:.1f} | {wall / sim:.2f} | {per:.1f} | {load:.1f} '
                  f"| {'yes' if reached else 'NO'} |", flush=True)
    print('\n| drones | wall / sim: median (min-max) of runs |\n|---|---|')
    for n, r in ratios.items():
        print(f'| {n} | {statistics.median(r):.2f} ({min(r):.2f}-{max(r):.2f}) |')
    if args.plot:
        _plot(ratios, args.plot, args.layout)
    return 0


def _plot(ratios: dict[int, list[float]], path: Path, layout: str) -> None:
    """Median wall / sim per fleet size with the runs' spread; 1.0 is real time."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    n = sorted(ratios)
    med = [statistics.median(ratios[k]) for k in n]
    low = [m - min(ratios[k]) for m, k in zip(med, n)]
    high = [max(ratios[k]) - m for m, k in zip(med, n)]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.errorbar(n, med, yerr=[low, high], marker='o', capsize=3, label='lockstep fleet')
    ax.axhline(1.0, color='grey', ls='--', label='real time')
    ax.set_xlabel('drones in one world')
    ax.set_ylabel('wall s per simulated s')
    ax.set_xticks(n)
    ax.set_title(f'closed loop, {layout} layout, 2 vCPU')
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f'wrote {path}')

if __name__ == '__main__':
    sys.exit(main())
