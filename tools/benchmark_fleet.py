"""Wall time per simulated second of a lockstep fleet, for 1, 2, 4, 8 drones.

Each run is `tools/demo.py --drones N --layout lanes --no-bag --no-figures`: one simulator, a
planner and an NMPC per drone (compiled), every drone 8 m along its own lane (3 m apart, beside
paper_obstacles' cylinder and sphere), from the unpause until every drone reached its goal; the
demo prints wall / sim for that span. No recorder (it does not hold up lockstep, but it takes CPU).
The load average before each run is printed too (the machine may be shared).

With ``--profile`` each run also reports where the CPU went: CPU seconds (user + system, from
/proc) of the simulator, the planners, the NMPCs and the demo itself (its monitor node takes
every drone's odom, ground truth, sim_status and mpc_status) from the unpause until the
simulator exits, in ms per simulated step of the fleet (one step = N drone-steps); 1x real time
needs the sum under 2 x 50 ms on two free cores.

    python tools/benchmark_fleet.py                      # 1 2 4 8 drones, one run each
    python tools/benchmark_fleet.py --drones 1 2 --repeats 3
    python tools/benchmark_fleet.py --drones 8 --profile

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
import threading
import time
from collections import defaultdict
from pathlib import Path

from benchmark_closed_loop import cpu_s

REPO = Path(__file__).resolve().parent.parent
WALL = re.compile(r'wall / sim\s+([\d.]+) s wall for ([\d.]+) s simulated')
DT = 0.05                # [s] the lockstep step
KINDS = ('quadrotor_sim', 'hlt_planner', 'nmpc_controller')
MONITOR = 'demo monitor'


def node_kinds(demo_pid: int) -> dict[int, str]:
    """{pid: kind} of the demo's node processes (KINDS) and of the demo itself (MONITOR)."""
    found = {demo_pid: MONITOR}
    for entry in Path('/proc').iterdir():
        try:
            ppid = int((entry / 'stat').read_text().rsplit(')', 1)[1].split()[1])
            cmd = (entry / 'cmdline').read_bytes().split(b'\0')[:2]
        except (OSError, IndexError, ValueError):
            continue
        kind = next((k for k in KINDS for part in cmd if part.endswith(k.encode())), None)
        if ppid == demo_pid and kind:
            found[int(entry.name)] = kind
    return found


class CpuSampler:
    """CPU seconds per process kind from start() until the simulator exits (sampled every
    20 ms: the last sample before it is gone counts)."""

    def __init__(self) -> None:
        self.kinds: dict[int, str] = {}
        self.cpu0: dict[int, float] = {}
        self.cpu: dict[int, float] = {}
        self.t0 = self.t1 = 0.0
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def start(self, demo_pid: int) -> None:
        self.kinds = node_kinds(demo_pid)
        self.cpu0 = {p: cpu_s(p) for p in self.kinds}
        self.cpu, self.t0 = dict(self.cpu0), time.monotonic()
        self.t1 = self.t0
        self._thread.start()

    def _sample(self) -> None:
        sims = [p for p, k in self.kinds.items() if k == KINDS[0]]
        while sims:
            now = {p: cpu_s(p) for p in self.kinds}
            if now[sims[0]] != now[sims[0]]:       # NaN: the simulator exited
                return
            self.cpu, self.t1 = now, time.monotonic()
            time.sleep(0.02)

    def result(self) -> tuple[dict[str, float], float]:
        """({kind: CPU s}, wall s sampled)."""
        if self._thread.ident is not None:
            self._thread.join()
        out: dict[str, float] = defaultdict(float)
        for p, kind in self.kinds.items():
            if self.cpu.get(p) == self.cpu.get(p):           # not NaN
                out[kind] += self.cpu[p] - self.cpu0[p]
        return dict(out), self.t1 - self.t0


def run(n: int, layout: str, profile: bool = False) -> tuple[float, float, float, bool, dict]:
    """(wall s, simulated s, load average before, all goals reached, {kind: CPU s} with
    `profile`, else {}) of one fleet flight."""
    load = os.getloadavg()[0]
    sampler = CpuSampler() if profile else None
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(REPO / 'tools' / 'demo.py'), '--drones', str(n), '--layout',
               layout, '--no-bag', '--no-figures', '--out', str(Path(tmp) / 'bag')]
        with open(Path(tmp) / 'stderr', 'w+') as err:
            demo = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
            lines = []
            for line in demo.stdout:          # 'fleet of N: ...' comes just before the unpause
                lines.append(line)
                if sampler is not None and not sampler.kinds and line.startswith('fleet of'):
                    sampler.start(demo.pid)
            demo.wait(timeout=1800)
            err.seek(0)
            stderr = err.read()
    stdout = ''.join(lines)
    found = WALL.search(stdout)
    if not found:
        raise RuntimeError(f'{n} drones: no summary\n{stdout}\n{stderr}')
    reached = f'goals reached {n} of {n}' in stdout
    cpu = sampler.result()[0] if sampler is not None and sampler.kinds else {}
    return float(found.group(1)), float(found.group(2)), load, reached, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--drones', type=int, nargs='+', default=[1, 2, 4, 8])
    ap.add_argument('--repeats', type=int, default=1)
    ap.add_argument('--layout', choices=('lanes', 'crossing'), default='lanes')
    ap.add_argument('--plot', type=Path, help='write wall / sim against drones as a PNG')
    ap.add_argument('--profile', action='store_true',
                    help='CPU per process kind, ms per simulated step (module docstring)')
    args = ap.parse_args()
    print(f'{os.cpu_count()} CPUs; layout {args.layout}')
    print('| drones | simulated s | wall s | wall / sim | wall per drone-step ms | load before '
          '| all reached |')
    print('|---|---|---|---|---|---|---|')
    ratios: dict[int, list[float]] = {}
    profiles: list[tuple[int, float, dict]] = []
    for n in args.drones:
        for _ in range(args.repeats):
            wall, sim, load, reached, cpu = run(n, args.layout, args.profile)
            per = 1e3 * wall / (sim / DT) / n
            ratios.setdefault(n, []).append(wall / sim)
            if cpu:
                profiles.append((n, sim, cpu))
            print(f'| {n} | {sim:.2f} | {wall:.1f} | {wall / sim:.2f} | {per:.1f} | {load:.1f} '
                  f"| {'yes' if reached else 'NO'} |", flush=True)
    print('\n| drones | wall / sim: median (min-max) of runs |\n|---|---|')
    for n, r in ratios.items():
        print(f'| {n} | {statistics.median(r):.2f} ({min(r):.2f}-{max(r):.2f}) |')
    if profiles:
        _profile_table(profiles)
    if args.plot:
        _plot(ratios, args.plot, args.layout)
    return 0


def _profile_table(profiles: list[tuple[int, float, dict]]) -> None:
    """CPU ms per simulated step of the fleet, per process kind, one row per run."""
    kinds = (*KINDS, MONITOR)
    print('\nCPU per simulated step of the fleet, ms (from the unpause until the simulator exits)')
    print('| drones | ' + ' | '.join(kinds) + ' | all | all per drone-step |')
    print('|---|' + '---|' * (len(kinds) + 2))
    for n, sim, cpu in profiles:
        steps = sim / DT
        cells = [f'{1e3 * cpu.get(k, 0.0) / steps:.1f}' for k in kinds]
        total = 1e3 * sum(cpu.values()) / steps
        print(f"| {n} | {' | '.join(cells)} | {total:.1f} | {total / n:.2f} |")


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
