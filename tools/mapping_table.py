"""The README table of flights into unmapped worlds: world x sensor -> success, flight time,
flown length against the known-map flight, min true clearance, planner map cells and memory.

Every flight is ``no_map_flight.fly`` (in-process cores, lockstep order; ``--workers``
flights at a time in their own processes); the known-map row is the paper's mode (map_cloud +
surface sensor). The courtyard rows fly the LiDAR (r_det 15 m: every ray of its fan returns
from the walls) with ``unknown_space: occupied`` and ``free``. Prints a markdown table and the
load average (the machine is shared: times are simulated, only `wall` depends on the load).

    python tools/mapping_table.py                    # paper_obstacles, forest, city, courtyard
    python tools/mapping_table.py --random 20        # + forest seeds 1..20 with the LiDAR
"""
from __future__ import annotations

import argparse
import datetime
import os

from no_map_flight import fly_many
from sim_pkg.sim.sensors.cloud_noise import CloudNoise
from sim_pkg.sim.worlds.loader import load_world

RUNS = (('known map', {'known_map': True}), ('lidar', {'sensor': 'lidar'}),
        ('depth_camera', {'sensor': 'depth_camera'}),
        ('lidar, 1 % outliers', {'sensor': 'lidar',
                                 'noise': CloudNoise(outlier_fraction=0.01, seed=1)}))
COURTYARD = (('known map', {'known_map': True}),
             ('lidar, unknown occupied', {'sensor': 'lidar', 'r_det': 15.0,
                                          'planner': {'unknown_space': 'occupied'}}),
             ('lidar, unknown free', {'sensor': 'lidar', 'r_det': 15.0}))


def row(world: str, label: str, f, baseline) -> str:
    known = baseline is not None and baseline.reached
    ratio = f.flown_length / baseline.flown_length if known else float('nan')
    return (f'| {world} | {label} | {"reached" if f.reached else "NOT reached"}'
            f'{", COLLIDED" if f.collided else ""} | {f.flight_time:.1f} | {f.flown_length:.1f} '
            f'({ratio:.2f}) | {f.min_clearance:.2f} | {f.map_cells / 1e6:.2f} M | '
            f'{f.map_bytes / 2**20:.0f} MB | {f.paths} | {f.wall_time:.0f} |')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--worlds', default='paper_obstacles,forest,city,courtyard')
    ap.add_argument('--workers', type=int, default=2, help='flights at a time (processes)')
    ap.add_argument('--random', type=int, default=0, help='forest seeds 1..N with the LiDAR')
    args = ap.parse_args()
    print(f'{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, load average '
          f'{os.getloadavg()[0]:.1f} at the start')
    print('| world | sensor | result | flight time [s] | flown length [m] (÷ known map) | '
          'min clearance [m] | map cells | map memory | paths | wall [s] |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    runs = [(name, label, dict(world=load_world(name), duration=150.0, **kwargs))
            for name in [w for w in args.worlds.split(',') if w]
            for label, kwargs in (COURTYARD if name == 'courtyard' else RUNS)]
    runs += [(f'forest seed {seed}', 'lidar', dict(world=load_world('forest', seed=seed),
                                                   sensor='lidar', duration=120.0))
             for seed in range(1, args.random + 1)]
    flights = fly_many([kwargs for _n, _l, kwargs in runs], args.workers)
    baseline = {}
    for (name, label, _kw), f in zip(runs, flights):
        baseline.setdefault(name, f if label == 'known map' else None)
        print(row(name, label, f, baseline[name]), flush=True)
    forests = [f for (name, _l, _kw), f in zip(runs, flights) if name.startswith('forest seed')]
    if forests:
        print(f'\nrandom forests: {sum(f.reached for f in forests)} / {len(forests)} reached, '
              f'{sum(f.collided for f in forests)} collided, min clearance '
              f'{min(f.min_clearance for f in forests):.2f} m')
    print(f'load average {os.getloadavg()[0]:.1f} at the end')


if __name__ == '__main__':
    main()
