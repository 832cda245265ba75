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
    args = ap.parse_args()
    print(f'{os.cpu_count()} CPUs; layout {args.layout}')
    print('| drones | simulated s | wall s | wall / sim | wall per drone-step ms | load before '
          '| all reached |')
    print('|---|---|---|---|---|---|---|')
    for n in args.drones:
        for _ in range(args.repeats):
            wall, sim, load, reached = run(n, args.layout)
            per = 1e3 * wall / (sim / 0.05) / n
            print(f'| {n} | {sim:.2f} | {wall:.1f} | {wall / sim:.2f} | {per:.1f} | {load:.1f} '
                  f"| {'yes' if reached else 'NO'} |", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
