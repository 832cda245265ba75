"""Throughput of the headless runner (campaign_pkg.runner) against the DDS stack, side by side.

1. The DDS stack: ``tools/benchmark_closed_loop.py --worlds paper_obstacles --profile`` (the
   demo's processes in lockstep, recording; its window: first path step to GOAL_REACHED),
   `--runs` runs: sim / wall of the whole stack, and sim / CPU seconds of all its processes
   (real time per core, whatever else the machine runs).
2. The runner in this process (one core): the same flight (paper_obstacles, its start and
   goal), `--runs` times after a warm-up: sim / wall and sim / CPU of the flight (steps 0 to
   GOAL_REACHED; the world, map and NMPC set-up excluded: a campaign worker does them once).
3. With ``--workers 1 2``: a Ray campaign of `--flights` flights in paper_obstacles (starts
   and goals drawn, at least 12 m apart) on 1, then 2 local workers: flights per wall second
   and simulated seconds per wall second (Ray's and the workers' start-up included), i.e. the
   scaling with workers.

4. With ``--baseline DIR`` (a checkout of another commit, e.g. ``git worktree add DIR REV``):
   the runner of that checkout's sources and of this one, alternating, each in a fresh
   process (`--runs` flights after a warm-up): CPU s per flight side by side, their ratio, and
   whether the two flights' rotor thrusts are the same to the bit (a speed-up must not change
   the flight).

Runs alternate (DDS, runner; baseline, this) so a change of load hits both; the load average is
printed with every number. The machine is shared: compare the ratios of one session, not across
sessions.

    python tools/benchmark_runner.py --runs 3 --workers 1 2 --flights 40
    python tools/benchmark_runner.py --no-dds --runs 3 --baseline /tmp/base
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
START, GOAL = (0.0, 0.0, 2.0), (20.0, 15.0, 6.0)
DT = 0.05                      # simulator step [s]


def dds_speed(folder: Path) -> tuple[float, float]:
    """(sim / wall, sim / CPU) of one benchmark_closed_loop run of paper_obstacles: the CPU
    seconds of every process of the stack over the window (its --profile, /proc), so the second
    number is real time per core whatever else the machine runs."""
    out = folder / 'closed_loop.json'
    subprocess.run([sys.executable, str(REPO / 'tools' / 'benchmark_closed_loop.py'),
                    '--worlds', 'paper_obstacles', '--runs', '1', '--profile', '--json',
                    str(out)], check=True, capture_output=True, text=True)
    r = json.loads(out.read_text())['paper_obstacles'][0]
    prof = r['profile']
    steps = max(1, round(prof['wall_s'] / (r['wall_s'] / r['steps'])))   # in the profile
    return float(r['speed']), steps * DT / sum(prof['cpu_s'].values())


def runner_speed() -> tuple[float, float, int]:
    """(sim / wall, sim / CPU, steps) of one headless paper_obstacles flight (this process's
    CPU time: one core)."""
    from campaign_pkg.runner import FlightRunner, FlightSpec, VehicleSpec
    runner = FlightRunner(FlightSpec('paper_obstacles', (VehicleSpec('', START, GOAL),)))
    cpu0 = time.process_time()
    runner.run()
    cpu = time.process_time() - cpu0
    steps = len(runner.vehicles[0].steps)
    sim = (steps - 1) * runner.p.dt
    return sim / runner.wall, sim / cpu, steps


_FLIGHTS = """
import hashlib, json, sys, time
import numpy as np
from campaign_pkg.runner import FlightRunner, FlightSpec, VehicleSpec
spec = FlightSpec('paper_obstacles', (VehicleSpec('', %r, %r),))
FlightRunner(spec).run()
cpu = []
for _ in range(%d):
    runner = FlightRunner(spec)
    c0 = time.process_time()
    runner.run()
    cpu.append(time.process_time() - c0)
thrust = np.array([s.thrust for s in runner.vehicles[0].steps])
print(json.dumps({'cpu': cpu, 'steps': len(thrust),
                  'digest': hashlib.sha1(thrust.tobytes()).hexdigest()}))
"""


def checkout_flights(checkout: Path, runs: int) -> dict:
    """CPU s of `runs` headless paper_obstacles flights flown by the sources of `checkout` (its
    packages first on PYTHONPATH), the steps and a digest of the rotor thrusts."""
    paths = [str(checkout / p) for p in ('core_pkg', 'sim_pkg', 'planner_pkg', 'mpc_pkg',
                                         'campaign_pkg')]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths + [os.environ.get('PYTHONPATH',
                                                                              '')]))
    out = subprocess.run([sys.executable, '-c', _FLIGHTS % (START, GOAL, runs)], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def baseline_side_by_side(baseline: Path, runs: int) -> None:
    """--baseline: this checkout's runner against `baseline`'s, alternating."""
    both: dict = {'baseline': [], 'this': []}
    digests = {}
    for i in range(runs):
        for name, checkout in (('baseline', baseline), ('this', REPO)):
            r = checkout_flights(checkout, 1)
            both[name] += r['cpu']
            digests[name] = r['digest']
            sim = (r['steps'] - 1) * DT
            print(f'{name} ({checkout}) run {i + 1}: {r["cpu"][0]:.3f} CPU s per flight, '
                  f'{sim / r["cpu"][0]:.1f}x real time per core; load '
                  f'{os.getloadavg()[0]:.2f}', flush=True)
    old, new = (statistics.median(both[k]) for k in ('baseline', 'this'))
    same = digests['baseline'] == digests['this']
    print(f'baseline {old:.3f} s, this {new:.3f} s CPU per paper_obstacles flight (median of '
          f'{runs}): {old / new:.2f}x faster; rotor thrusts '
          f"{'the same to the bit' if same else 'DIFFERENT'}")


def ray_throughput(workers: int, flights: int, folder: Path) -> tuple[float, float]:
    """(flights per wall s, simulated s per wall s) of a campaign of `flights` paper_obstacles
    flights on `workers` local Ray workers."""
    import yaml
    from campaign_pkg.campaign import run_campaign
    from campaign_pkg.campaign_file import read_campaign
    path = folder / f'bench_{workers}.yaml'
    path.write_text(yaml.safe_dump({
        'name': f'bench_{workers}', 'seed': 0, 'flights': flights, 'duration': 60.0,
        'wall_limit': 600.0, 'worlds': [{'builtin': 'paper_obstacles'}],
        'sampling': {'clearance': 1.5, 'min_distance': 12.0}}))
    c = read_campaign(path)
    t0 = time.monotonic()
    records = run_campaign(c, folder / f'out_{workers}', workers=workers,
                           stream=open(os.devnull, 'w'))
    wall = time.monotonic() - t0
    sim = sum(r['scores']['sim_time'] for r in records if r['outcome'] == 'ok')
    return len(records) / wall, sim / wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--no-dds', action='store_true', help='the runner only')
    ap.add_argument('--workers', type=int, nargs='*', default=[])
    ap.add_argument('--flights', type=int, default=40)
    ap.add_argument('--baseline', type=Path, help='a checkout to compare the runner with')
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    folder = Path(tempfile.mkdtemp(prefix='benchmark_runner_'))
    print(f'load average before: {os.getloadavg()}; {os.cpu_count()} cores', flush=True)
    runner_speed()                                   # warm-up: NMPC loaded, caches hot
    dds, ours = [], []
    for i in range(args.runs):
        if not args.no_dds:
            dds.append(dds_speed(folder))
            print(f'DDS stack run {i + 1}: {dds[-1][0]:.2f}x real time (wall, whole stack), '
                  f'{dds[-1][1]:.2f}x per core (CPU of its processes); load '
                  f'{os.getloadavg()[0]:.2f}', flush=True)
        wall, cpu, steps = runner_speed()
        ours.append((wall, cpu))
        print(f'runner run {i + 1}: {wall:.2f}x real time (wall), {cpu:.2f}x per core (CPU); '
              f'{steps} steps; load {os.getloadavg()[0]:.2f}', flush=True)
    print()
    wall, cpu = (statistics.median(x[j] for x in ours) for j in (0, 1))
    print(f'runner, paper_obstacles: {cpu:.1f}x real time per core (CPU), {wall:.1f}x wall '
          f'(median of {len(ours)}; target >= 50x per core)')
    if dds:
        d_wall, d_cpu = (statistics.median(x[j] for x in dds) for j in (0, 1))
        print(f'DDS stack, paper_obstacles: {d_cpu:.2f}x real time per core (CPU of its '
              f'processes), {d_wall:.2f}x wall on {os.cpu_count()} cores (median of '
              f'{len(dds)}): the runner needs {d_cpu and cpu / d_cpu:.1f}x less CPU per '
              f'simulated second, and is {wall / d_wall:.1f}x faster in wall time')
    if args.baseline:
        baseline_side_by_side(args.baseline, args.runs)
    for w in args.workers:
        rate, sim = ray_throughput(w, args.flights, folder)
        print(f'Ray, {w} worker(s), {args.flights} paper_obstacles flights: {rate:.3f} '
              f'flights/s, {sim:.1f} simulated s per wall s; load {os.getloadavg()[0]:.2f}',
              flush=True)
    print(f'load average after: {os.getloadavg()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
