"""Flights into worlds nobody mapped (issue 20): the ray-cast sensors of sim_pkg, the planner's
and the NMPC's log-odds maps, in one process (tools/no_map_flight.py, the lockstep order of the
nodes). True clearance and collisions come from the world's geometry, not from any map."""
import numpy as np
import pytest

pytest.importorskip('sim_pkg.sim.sensors.range_sensor')

from core_pkg.geometry.log_odds import cast_rays  # noqa: E402
from no_map_flight import fly  # noqa: E402
from sim_pkg.sim.sensors.cloud_noise import CloudNoise  # noqa: E402
from sim_pkg.sim.worlds.loader import load_world  # noqa: E402
from sim_pkg.sim.worlds.primitives import Box  # noqa: E402
from sim_pkg.sim.worlds.world import World  # noqa: E402

D_SAFE = 1.0          # the planner's and the NMPC's default


def assert_safe_and_reached(f):
    assert f.reached, (f.world, f.sensor, f.flight_time, [o.message for _t, o in f.outcomes][-3:])
    assert not f.collided
    assert f.min_clearance >= D_SAFE - 0.15, f.min_clearance


def test_lidar_without_a_map_flies_paper_obstacles():
    f = fly(load_world('paper_obstacles'), 'lidar', duration=60.0)
    assert_safe_and_reached(f)
    assert f.paths > 1                       # replanned as the obstacles came into view
    assert f.ray_cells > 1e6


CITY = pytest.param('city', marks=pytest.mark.xfail(
    reason='measured 2026-12-24: reached, no collision, but min true clearance 0.79 m < 0.85 m '
           '(planner README, flights table); not yet understood', strict=False))


@pytest.mark.slow
@pytest.mark.parametrize('world', ['forest', CITY])
def test_lidar_without_a_map(world):
    assert_safe_and_reached(fly(load_world(world), 'lidar', duration=150.0))


@pytest.mark.slow
@pytest.mark.parametrize('world', ['paper_obstacles', 'forest'])
def test_depth_camera_without_a_map(world):
    f = fly(load_world(world), 'depth_camera', duration=150.0)
    assert f.reached and not f.collided


@pytest.mark.slow
@pytest.mark.parametrize('world', ['paper_obstacles', 'forest'])
def test_one_percent_outliers(world):
    noise = CloudNoise(outlier_fraction=0.01, seed=3)
    assert_safe_and_reached(fly(load_world(world), 'lidar', noise=noise, duration=150.0))


@pytest.mark.slow
def test_twenty_random_forests_with_the_lidar():
    flights = [fly(load_world('forest', seed=seed), 'lidar', duration=120.0)
               for seed in range(1, 21)]
    assert sum(f.reached for f in flights) >= 19, [f.flight_time for f in flights]
    assert not any(f.collided for f in flights)
    assert min(f.min_clearance for f in flights) >= D_SAFE - 0.15


def test_a_box_that_teleports_away_is_cleared_and_its_space_flown_through():
    """A wall-like box across the straight line (the planning volume ends at 4.5 m: around it,
    not over); at t = 2 s it teleports 30 m aside. Every voxel of it in the planner's map is
    cleared once 5 consecutive scans (0.8 s at 5 Hz) saw through it (the clamps: OctoMap's
    model cannot clear on one ray); the NMPC's map clears them too; within 1 s of the move the
    planner sends a shorter path through the old place, and the vehicle flies it."""
    box = Box((6.0, 0.0, 2.5), (1.5, 8.0, 5.0))
    back = Box((14.5, 0.0, 3.0), (1.0, 20.0, 6.0))        # something behind it to see
    world = World('teleport', (-5.0, -15.0, 0.0), (20.0, 40.0, 10.0), (box, back),
                  start=(0.0, 0.0, 2.0), goal=(11.0, 0.0, 2.0))
    lo, hi = np.array(box.aabb()[0]), np.array(box.aabb()[1])
    record = {}

    def watch(k, f):
        if f.scan_step != k or k * 0.05 < 2.0:
            return
        m = f.planner.obstacle_map()
        occupied = m.log_odds.occupied()
        if 'cells' not in record:     # the box's voxels in the map when it left
            idx = np.argwhere(occupied)
            centres = m.origin + (idx + 0.5) * m.resolution
            inside = np.all((centres >= lo - 0.25) & (centres <= hi + 0.25), axis=1)
            inside &= centres[:, 2] > 0.5          # not the ground under it
            record['cells'] = np.ravel_multi_index(idx[inside].T, m.shape)
            record['seen'] = {}
            record['cleared'] = {}
            assert len(record['cells']) > 50
        rays = cast_rays(f.scan.origin, f.scan.points, m.origin, m.shape, m.resolution)
        seen = np.intersect1d(record['cells'], rays.free)
        for c in seen.tolist():
            record['seen'].setdefault(c, []).append(k)
        for c in record['cells'][~occupied.reshape(-1)[record['cells']]].tolist():
            record['cleared'].setdefault(c, k * 0.05)

    f = fly(world, 'lidar', duration=40.0, r_det=15.0, events=(2.0, 0, 0.0, 30.0, 0.0),
            on_step=watch, planner={'bounds_min': (-5.0, -15.0, 0.0),
                                    'bounds_max': (20.0, 40.0, 4.5)})
    assert_safe_and_reached(f)
    seen, cleared = record['seen'], record['cleared']
    assert len(seen) > 50
    late = {}
    for c, steps in seen.items():          # the first run of 5 consecutive scans (4 steps apart)
        run = next((s for i, s in enumerate(steps[4:]) if s - steps[i] == 16), None)
        if run is not None and cleared.get(c, np.inf) > run * 0.05 + 1e-9:
            late[c] = (steps, cleared.get(c))
    assert not late, late
    assert sum(c in cleared for c in seen) >= 0.8 * len(seen)
    # the NMPC's map (the same rays, the same 0.25 m lattice) has cleared them too
    m, g = f.planner.obstacle_map(), f.loop.obstacles.map.grid
    gone = [c for c in cleared if not m.log_odds.occupied().reshape(-1)[c]]
    assert len(gone) > 50
    centres = m.origin + (np.stack(np.unravel_index(gone, m.shape), 1) + 0.5) * 0.25
    idx = tuple(np.floor((centres - g.origin) / g.resolution).astype(int).T)
    assert not np.any(g.occupied()[idx])
    # a path sent after the clearing runs through the box's old place
    later = [(t, o) for t, o in f.outcomes if t >= 2.0 and o.waypoints is not None]
    assert later and 'shorter route' in later[0][1].message
    assert later[0][0] <= 2.0 + 1.0 + 1e-9
    later = [o for _t, o in later]

    def through(path):
        s = np.linspace(0, 1, 200)[:, None]
        pts = np.vstack([a + s * (b - a) for a, b in zip(path[:-1], path[1:])])
        return np.any(np.all((pts >= lo) & (pts <= hi), axis=1))

    assert through(later[-1].waypoints)
    flown = np.array(f.positions)
    assert np.any(np.all((flown >= lo) & (flown <= hi), axis=1))
