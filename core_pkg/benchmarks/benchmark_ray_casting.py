"""Ray-casting speed of the log-odds map (core_pkg.geometry.log_odds), in ray voxels per second.

A LiDAR-like scan (16 rings x 900 rays, +-15 deg, returns at 3-10 m) from the centre of a
40 x 40 x 16 m map at 0.25 m (the planner's resolution): ``cast_rays`` alone (the DDA) and
``LogOddsGrid.integrate`` (DDA + the log-odds update), and the whole ``ClearingMap.integrate``
(with the inflation counts), each the median of --repeats scans. Prints the load average: the
machine is shared, so compare runs made side by side.

    python core_pkg/benchmarks/benchmark_ray_casting.py --repeats 20
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from core_pkg.geometry.clearing_map import ClearingMap
from core_pkg.geometry.log_odds import LogOddsGrid, cast_rays


def scan(rng: np.random.Generator, origin: np.ndarray, rings: int = 16,
         samples: int = 900) -> np.ndarray:
    el = np.radians(np.linspace(-15.0, 15.0, rings))
    az = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    el, az = np.meshgrid(el, az, indexing='ij')
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1)
    r = rng.uniform(3.0, 10.0, el.shape)[..., None]
    return (origin + r * d).reshape(-1, 3)


def timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=20)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    origin = np.array([20.0, 20.0, 8.0])
    shape, res = (160, 160, 64), 0.25
    pts = scan(rng, origin)
    rays = cast_rays(origin, pts, np.zeros(3), shape, res)
    grid = LogOddsGrid(np.zeros(3), shape, res)
    cmap = ClearingMap(LogOddsGrid(np.zeros(3), shape, res), d_safe=1.0, floor=1.0)
    cmap.inflated()
    scans = [scan(rng, origin) for _ in range(args.repeats)]
    it = iter(scans * 3)
    rows = [('cast_rays (DDA)', timed(lambda: cast_rays(origin, pts, np.zeros(3), shape, res),
                                      args.repeats)),
            ('LogOddsGrid.integrate', timed(lambda: grid.integrate(origin, next(it)),
                                            args.repeats)),
            ('ClearingMap.integrate', timed(lambda: cmap.integrate(origin, next(it)),
                                            args.repeats))]
    print(f'{len(pts)} rays, {rays.cell_count} ray voxels per scan '
          f'({rays.cell_count / len(pts):.1f} per ray); load average {os.getloadavg()[0]:.2f}')
    for name, t in rows:
        print(f'{name:24s} {1e3 * t:7.1f} ms/scan  {rays.cell_count / t / 1e6:6.2f} M ray voxels/s')


if __name__ == '__main__':
    main()
