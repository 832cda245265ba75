"""The README table of flights into unmapped worlds: world x sensor -> success, flight time,
flown length against the known-map flight, min true clearance, planner map cells and memory.

Every flight is ``no_map_flight.fly`` (in-process cores, lockstep order); the known-map row is
the paper's mode (map_cloud + surface sensor). Prints a markdown table and the load average
(the machine is shared: times are simulated, only `wall` depends on the load).

    python tools/mapping_table.py                    # paper_obstacles, forest, city
    python tools/mapping_table.py --random 20        # + forest seeds 1..20 with the LiDAR
"""
from __future__ import annotations

import argparse
import datetime
import os

from no_map_flight import fly
from sim_pkg.sim.sensors.cloud_noise import CloudNoise
from sim_pkg.sim.worlds.loader import load_world

RUNS = (('known map', {'known_map': True}), ('lidar', {'sensor': 'lidar'}),
        ('depth_camera', {'sensor': 'depth_camera'}),
        ('lidar, 1 % outliers', {'sensor': 'lidar',
                                 'noise': CloudNoise(outlier_fraction=0.01, seed=1)}))


def row(world: str, label: str, f, baseline) -> str:
    known = baseline is not None and baseline.reached
    ratio = f.flown_length / baseline.flown_length if known else float('nan')
    return (f'| {world} | {label} | {"reached" if f.reached else "NOT reached"}'
            f'{", COLLIDED" if f.collided else ""} | {f.flight_time:.1f} | {f.flown_length:.1f} '
            f'({ratio:.2f}) | {f.min_clearance:.2f} | {f.map_cells / 1e6:.2f} M | '
            f'{f.map_bytes / 2**20:.0f} MB | {f.paths} | {f.wall_time:.0f} |')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--worlds', default='paper_obstacles,forest,city')
    ap.add_argument('--random', type=int, default=0, help='forest seeds 1..N with the LiDAR')
    args = ap.parse_args()
    print(f'{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average '
          f'{os.getloadavg()[0]:.1f} at the start')
    print('| world | sensor | result | flight time [s] | flown length [m] (÷ known map) | '
          'min clearance [m] | map cells | map memory | paths | wall [s] |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for name in [w for w in args.worlds.split(',') if w]:
        baseline = None
        for label, kwargs in RUNS:
            f = fly(load_world(name), duration=150.0, **kwargs)
            baseline = f if label == 'known map' else baseline
            print(row(name, label, f, baseline), flush=True)
    if args.random:
        ok = collided = 0
        worst = float('inf')
        for seed in range(1, args.random + 1):
            f = fly(load_world('forest', seed=seed), 'lidar', duration=120.0)
            ok += f.reached
            collided += f.collided
            worst = min(worst, f.min_clearance)
            print(row(f'forest seed {seed}', 'lidar', f, None), flush=True)
        print(f'\nrandom forests: {ok} / {args.random} reached, {collided} collided, min '
              f'clearance {worst:.2f} m')
    print(f'load average {os.getloadavg()[0]:.1f} at the end')


if __name__ == '__main__':
    main()
