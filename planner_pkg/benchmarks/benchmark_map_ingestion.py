#!/usr/bin/env python3
"""Map ingestion benchmark: a big ``map_cloud`` and a flood of ``obstacles`` clouds, timed the
way the planner node takes them in.

Each measurement runs in a fresh subprocess (``--child``), so its peak RSS
(``resource.getrusage``, the process high-water mark) is its own; the traced peak (tracemalloc,
numpy allocations included) is that of the ingestion alone, the input message excluded.

- ``map_cloud``: a seeded synthetic cloud of N points (default 5 million, float32 PointCloud2)
  on the faces of random boxes in a 100 x 100 x 30 m volume, ingested by
  ``cloud_voxels.voxelize`` (what the node runs in its worker thread) and
  ``Replanner.add_map_voxels``, then the dense map over the node's automatic bounds
  (``Replanner.obstacle_map()``: occupancy grid, no inflation), then
  the first inflation (d_safe, the planning grid) reported separately;
- ``obstacles``: K clouds of P points each (default 100 x 2000, as a 100 Hz sensor floods it,
  each cloud partly new obstacles), on top of that map with a path being checked: the time per
  cloud of ``add_sensed_points`` + the step (incremental inflation and the check of the
  remaining path; ``replan_on_obstacles`` off, so no replanning is timed).

Times are wall clock (``time.perf_counter``) and CPU (``time.process_time``, all threads) on
this shared machine; say the load with the numbers.  Usage::

    python planner_pkg/benchmarks/benchmark_map_ingestion.py            # 5 M points, 3 repeats
    python planner_pkg/benchmarks/benchmark_map_ingestion.py --points 1000000 --repeats 1
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
try:
    import planner_pkg  # noqa: F401
except ImportError:
    sys.path.insert(0, str(HERE.parent))


def synthetic_cloud_bytes(n: int, seed: int = 0) -> bytes:
    """Little-endian float32 x, y, z of n points on the faces of 80 random boxes in
    [0, 100] x [0, 100] x [0, 30] m, generated in chunks (the input's memory is the buffer)."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform([0, 0, 0], [92, 92, 0], size=(80, 3)).astype(np.float32)
    size = rng.uniform([2, 2, 5], [8, 8, 30], size=(80, 3)).astype(np.float32)
    out = bytearray()
    for i in range(0, n, 1 << 18):
        m = min(1 << 18, n - i)
        box = rng.integers(0, 80, m)
        face = rng.integers(0, 6, m)
        u = rng.random((m, 3), dtype=np.float32)
        u[np.arange(m), face // 2] = (face % 2).astype(np.float32)
        out += (lo[box] + u * size[box]).astype('<f4').tobytes()
    return bytes(out)


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def ingest(r, msg) -> int:
    """What the node does with a map_cloud: voxelise it in place (its worker thread), then hand
    the voxels to the Replanner (its executor thread)."""
    from planner_pkg.cloud_voxels import voxelize, xyz_layout
    layout = xyz_layout([(f.name, f.offset, f.datatype, f.count) for f in msg.fields],
                        msg.point_step, msg.row_step, msg.width, msg.height, msg.is_bigendian,
                        len(msg.data))
    p = r.params
    return r.add_map_voxels(voxelize(msg.data, layout, p.resolution, p.max_extent))


def child(args) -> dict:
    from dataclasses import replace

    from sensor_msgs.msg import PointCloud2, PointField

    from planner_pkg.planner_params import PlannerParameters
    from planner_pkg.replanner import Replanner
    msg = PointCloud2(height=1, width=args.points, point_step=12, row_step=12 * args.points,
                      is_bigendian=False, is_dense=True)
    msg.header.frame_id = 'map'
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate('xyz')]
    msg.data = synthetic_cloud_bytes(args.points, args.seed)
    params = replace(PlannerParameters(), plan_without_map=True, replan_on_obstacles=False)
    out = {'points': args.points, 'rss_before_mb': rss_mb()}
    r = Replanner(params)
    tracemalloc.start()
    c0 = time.process_time()
    t0 = time.perf_counter()
    added = ingest(r, msg)
    t1 = time.perf_counter()
    occupancy = r.obstacle_map()
    t2 = time.perf_counter()
    out['ingest_cpu_s'] = time.process_time() - c0
    out['ingest_traced_peak_mb'] = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    out['rss_after_ingest_mb'] = rss_mb()
    t3 = time.perf_counter()
    grid = r.inflated()
    t4 = time.perf_counter()
    out.update(voxels=int(added), cells=int(np.prod(occupancy.shape)),
               cloud_to_voxels_s=t1 - t0, dense_map_s=t2 - t1, ingest_s=t2 - t0,
               inflate_s=t4 - t3, rss_after_inflate_mb=rss_mb())
    # obstacle flood: a path across the map being checked, new points near it in every cloud
    start, goal = np.array([1.0, 1.0, 3.0]), np.array([99.0, 99.0, 3.0])
    r.set_position(start)
    r.set_goal(goal)
    first = r.step()
    rng = np.random.default_rng(args.seed + 1)
    times, cpu = [], []
    for k in range(args.clouds):
        centre = rng.uniform([10, 10, 1], [90, 90, 25])
        cloud = (centre + rng.normal(0.0, 1.5, size=(args.cloud_points, 3))).astype(np.float32)
        t, c = time.perf_counter(), time.process_time()
        r.add_sensed_points(cloud, centre)
        r.step()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    out.update(first_plan=first[0].code.name if first else None, cloud_points=args.cloud_points,
               clouds=args.clouds, obstacles_median_ms=1e3 * float(np.median(times)),
               obstacles_p95_ms=1e3 * float(np.percentile(times, 95)),
               obstacles_cpu_median_ms=1e3 * float(np.median(cpu)),
               grid_cells=int(np.prod(grid.shape)), rss_peak_mb=rss_mb())
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--points', type=int, default=5_000_000)
    ap.add_argument('--clouds', type=int, default=100)
    ap.add_argument('--cloud-points', type=int, default=2000)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--repeats', type=int, default=3, help='fresh subprocesses per measurement')
    ap.add_argument('--out', type=Path, default=HERE / 'results' / 'benchmark_map_ingestion.json')
    ap.add_argument('--child', action='store_true', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args)))
        return None
    runs = []
    for k in range(args.repeats):
        cmd = [sys.executable, __file__, '--child', '--points', str(args.points), '--clouds',
               str(args.clouds), '--cloud-points', str(args.cloud_points), '--seed', str(args.seed)]
        res = subprocess.run(cmd, capture_output=True, text=True, check=True, env=os.environ)
        runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
        print(f'run {k + 1}: ' + ', '.join(f'{key} {v:.3g}' if isinstance(v, float) else
                                          f'{key} {v}' for key, v in runs[-1].items()), flush=True)
    keys = [k for k, v in runs[0].items() if isinstance(v, float)]
    summary = {k: {'median': float(np.median([r[k] for r in runs])),
                   'min': float(min(r[k] for r in runs)), 'max': float(max(r[k] for r in runs))}
               for k in keys}
    load = os.getloadavg()
    result = {'args': {k: v for k, v in vars(args).items() if k not in ('out', 'child')},
              'clock': 'wall (time.perf_counter)', 'loadavg_1_5_15': load, 'runs': runs,
              'summary': summary, 'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}
    print(f'\nmedian over {len(runs)} runs [min .. max], load {load[0]:.1f}:')
    for k, s in summary.items():
        print(f"  {k:26} {s['median']:10.3f}  [{s['min']:.3f} .. {s['max']:.3f}]")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f'wrote {args.out}')
    return result


if __name__ == '__main__':
    main()
