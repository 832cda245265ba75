#!/usr/bin/env python3
"""Cost of the simulator's obstacle sensors: one 16 x 900 LiDAR scan and one 160 x 120 depth
image (``RangeSensor.scan``, as the node calls it, ground included) in paper_obstacles, forest
and city, against two baselines timed side by side at the same poses, interleaved:

- ``surface``: today's sensor (``World.points_within``, r_det 10 m, 0.25 m spacing);
- ``brute``: the same ray cast without the cone tests (every ray against every primitive in
  range): what the culling saves.

Then the Warframe voxel maps (``../shared/benchmarks/warframe`` or WARFRAME_DIR, 1 m voxels;
skipped when absent): the scan against ``dda``, the cell-by-cell 3-D DDA it replaced (one cell
per ray per numpy step), asserted equal at every pose; poses anywhere in the grid, 0.5-3 m from
the nearest voxel (something in view: surfaces next to the sensor are the costly rays).

Poses: ``--poses`` seeded random poses in each world's flight volume, 1.5-6 m up, at least
0.5 m clear of the obstacles, random heading, tilted up to 10 deg. Times are wall
clock (``time.perf_counter``) per scan on this shared machine: the load average is printed
with them, and the ratios are what count. Usage::

    python sim_pkg/benchmarks/benchmark_sensors.py                 # 20 poses x 5 repeats
    python sim_pkg/benchmarks/benchmark_sensors.py --poses 5 --repeats 2
    python sim_pkg/benchmarks/benchmark_sensors.py --worlds '' --voxel-maps Simple,Complex
"""
from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path
from datetime import datetime, timezone

import numpy as np

from core_pkg.model import frames
from sim_pkg.sim.sensors.range_sensor import RangeSensor, SensorConfig, rotate
from sim_pkg.sim.sensors.ray_cast import _slabs
from sim_pkg.sim.sensors.voxel_cast import skip_grid
from sim_pkg.sim.worlds import VoxelSet, load_world

WORLDS = ('paper_obstacles', 'forest', 'city')
VOXEL_MAPS = ('Simple', 'Complex', 'DA1', 'BC1')
WARFRAME = Path(os.environ.get('WARFRAME_DIR', Path(__file__).resolve().parents[2] /
                               '../shared/benchmarks/warframe'))
MODELS = ('lidar', 'depth_camera')


def poses(world, n: int, seed: int = 0, heights=(1.5, 6.0), within: float = math.inf
          ) -> list[np.ndarray]:
    """``n`` seeded model states (12,) in the world's flight volume, ``heights`` m up (None:
    anywhere) and 0.5 m to ``within`` m clear of the obstacles, random heading, tilted up to
    10 deg about a random axis."""
    rng = np.random.default_rng(seed)
    lo, hi = world.bounds_min.copy(), world.bounds_max.copy()
    if heights is not None:
        lo[2], hi[2] = heights
    out = []
    while len(out) < n:
        p = rng.uniform(lo, hi)
        if not 0.5 <= world.distance(p) <= within:
            continue
        axis = rng.standard_normal(3)
        axis *= math.sin(0.5 * math.radians(rng.uniform(0.0, 10.0))) / np.linalg.norm(axis)
        tilt = np.array([*axis, math.sqrt(1.0 - axis @ axis)])
        yaw = frames.quaternion_to_matrix(frames.enu_yaw_to_quaternion(rng.uniform(-3.14, 3.14)))
        q = frames.matrix_to_quaternion(yaw @ frames.quaternion_to_matrix(tilt))
        out.append(frames.ros_to_model_state(p, q, np.zeros(3), np.zeros(3)))
    return out


def brute_cast(sensor: RangeSensor, world, state) -> np.ndarray:
    """The sensor's ranges, every ray against every primitive within range (no cone tests)."""
    caster = sensor.caster(world)
    origin, r = sensor.pose(state)
    d = rotate(sensor.config.directions, r)
    best = np.where(d[:, 2] < 0.0, -origin[2] / np.where(d[:, 2] < 0.0, d[:, 2], -1.0), np.inf)
    near = np.flatnonzero(np.linalg.norm(caster._centre - origin, axis=1) - caster._radius
                          <= sensor.config.r_det)
    for j in near:
        solve = caster._solvers[caster._kind[j]]
        best = np.minimum(best, solve(origin, d, np.full(len(d), caster._row[j])))
    best[best > sensor.config.r_det] = np.inf
    return best


def dda_ranges(vs: VoxelSet, origin: np.ndarray, dirs: np.ndarray, max_range: float
                 ) -> np.ndarray:
    """The baseline of the voxel cast: the cell-by-cell 3-D DDA (Amanatides & Woo 1987), every
    ray one cell per numpy step (the simulator's cast before the empty-space skipping). (N,)
    range to the first occupied voxel (inf: none within max_range)."""
    r = vs.resolution
    shape = np.asarray(vs.occupancy.shape)
    out = np.full(len(dirs), np.inf)
    t0, t1 = _slabs(np.broadcast_to(origin - 0.5 * vs.extent, dirs.shape), dirs,
                    np.broadcast_to(0.5 * vs.extent, dirs.shape))
    t = np.maximum(t0, 0.0)
    limit = np.minimum(t1, max_range)
    idx = np.flatnonzero(t <= limit)
    if not len(idx):
        return out
    d, t, limit = dirs[idx], t[idx], limit[idx]
    cell = np.clip(np.floor((origin + t[:, None] * d) / r).astype(np.int64), 0, shape - 1)
    step = np.sign(d).astype(np.int64)
    with np.errstate(divide='ignore', invalid='ignore'):
        t_max = np.where(step != 0, ((cell + (step > 0)) * r - origin) / d, np.inf)
        t_delta = np.where(step != 0, r / np.abs(d), np.inf)
    rows = np.arange(len(idx))
    while len(idx):
        hit = vs.occupancy[cell[:, 0], cell[:, 1], cell[:, 2]]
        out[idx[hit]] = t[hit]
        axis = np.argmin(t_max, axis=1)
        rows = rows[:len(idx)]
        t = t_max[rows, axis]
        cell[rows, axis] += step[rows, axis]
        t_max[rows, axis] += t_delta[rows, axis]
        go = (~hit & (t <= limit) & np.all((cell >= 0) & (cell < shape), axis=1))
        idx, t, limit = idx[go], t[go], limit[go]
        cell, step, t_max, t_delta = cell[go], step[go], t_max[go], t_delta[go]
    return out


def timed(fn) -> tuple[float, float]:
    """(wall, CPU) seconds of one call: under load the wall time includes waiting for a core."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def voxel_table(args, maps: list[str]) -> None:
    """The scan in the Warframe voxel maps against the cell-by-cell DDA, at the same poses."""
    maps = [m for m in maps if (WARFRAME / f'{m}.3dmap').is_file()]
    if not maps:
        return
    print('\n| voxel map | voxels | sensor | returns | scan wall median / p95 [ms] | scan CPU '
          'median [ms] | DDA CPU median [ms] | DDA / scan | skip grid build [s] |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name in maps:
        world = load_world(str(WARFRAME / f'{name}.3dmap'))
        vs = next(o for o in world.obstacles if isinstance(o, VoxelSet))
        build = timed(lambda: skip_grid(vs))[0]
        states = poses(world, args.poses, heights=None, within=3.0)
        for model in MODELS:
            sensor = RangeSensor(SensorConfig(model, ground=False))
            for x in states:     # warm up; the skipping cast equals the DDA
                origin, r = sensor.pose(x)
                d = rotate(sensor.config.directions, r)
                got = sensor.caster(world).cast(origin, d, sensor.config.r_det)
                want = dda_ranges(vs, origin, d, sensor.config.r_det)
                want[want > sensor.config.r_det] = np.inf
                assert np.array_equal(np.isfinite(got), np.isfinite(want))
                assert np.allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-9)
            scan, dda, returns = [], [], []
            for k in range(args.repeats):
                for x in states:
                    scan.append(timed(lambda: returns.append(len(sensor.scan(world, x, k)
                                                                 .points))))
                    origin, r = sensor.pose(x)
                    d = rotate(sensor.config.directions, r)
                    dda.append(timed(lambda: dda_ranges(vs, origin, d, sensor.config.r_det)))
            wall = 1e3 * np.array(scan)[:, 0]
            cpu, base = (1e3 * float(np.median(np.array(t)[:, 1])) for t in (scan, dda))
            print(f'| {name} | {vs.count} | {model} | {int(np.median(returns))} | '
                  f'{np.median(wall):.2f} / {np.percentile(wall, 95):.2f} | {cpu:.2f} | '
                  f'{base:.2f} | {base / cpu:.1f} | {build:.2f} |', flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--poses', type=int, default=20)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--worlds', default=','.join(WORLDS))
    ap.add_argument('--voxel-maps', default=','.join(VOXEL_MAPS))
    args = ap.parse_args()
    print(f'{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, load average '
          f'{" ".join(f"{x:.2f}" for x in os.getloadavg())} on {os.cpu_count()} cores')
    print('| world | sensor | rays | returns | scan wall median / p95 [ms] | scan CPU median [ms] '
          '| surface [ms] | scan / surface | brute [ms] | brute / scan |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for name in [w for w in args.worlds.split(',') if w]:
        world = load_world(name)
        states = poses(world, args.poses)
        surface = RangeSensor(SensorConfig('surface'))
        for model in MODELS:
            sensor = RangeSensor(SensorConfig(model, ground=True))
            for x in states:     # warm up; the brute force agrees with the culled cast
                ranges = sensor.scan(world, x, 0).ranges
                brute = brute_cast(sensor, world, x)
                assert np.array_equal(np.isfinite(ranges), np.isfinite(brute))
                assert np.allclose(ranges[np.isfinite(ranges)], brute[np.isfinite(brute)])
            scan, surf, brute, returns = [], [], [], []
            for k in range(args.repeats):
                for x in states:
                    scan.append(timed(lambda: returns.append(len(sensor.scan(world, x, k)
                                                                 .points))))
                    surf.append(timed(lambda: surface.scan(world, x, k)))
                    brute.append(timed(lambda: brute_cast(sensor, world, x)))
            wall = {key: 1e3 * np.array(t)[:, 0] for key, t in
                    (('scan', scan), ('surface', surf), ('brute', brute))}
            med = {key: float(np.median(t)) for key, t in wall.items()}
            cpu = 1e3 * float(np.median(np.array(scan)[:, 1]))
            print(f'| {name} | {model} | {len(sensor.config.directions)} | '
                  f'{int(np.median(returns))} | {med["scan"]:.2f} / '
                  f'{np.percentile(wall["scan"], 95):.2f} | {cpu:.2f} | {med["surface"]:.2f} | '
                  f'{med["scan"] / med["surface"]:.2f} | {med["brute"]:.2f} | '
                  f'{med["brute"] / med["scan"]:.1f} |', flush=True)
    voxel_table(args, [m for m in args.voxel_maps.split(',') if m])
    print(f'load average at the end {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
