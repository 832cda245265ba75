"""Flights into worlds nobody mapped (issue 20): the ray-cast sensors of sim_pkg, the planner's
and the NMPC's log-odds maps, in one process (tools/no_map_flight.py, the lockstep order of the
nodes; no DDS: the node plumbing is tested in test_no_map_demo.py). True clearance and
collisions come from the world's geometry, not from any map. The slow flights run two at a time
in worker processes (``fly_many``), each flown once per module and shared by the tests that
check it."""
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('sim_pkg.sim.sensors.range_sensor')

from core_pkg.geometry.log_odds import cast_rays  # noqa: E402
from no_map_flight import DT, fly, fly_many  # noqa: E402
from sim_pkg.sim.sensors.cloud_noise import CloudNoise  # noqa: E402
from sim_pkg.sim.worlds.loader import load_world  # noqa: E402
from sim_pkg.sim.worlds.primitives import Box  # noqa: E402
from sim_pkg.sim.worlds.world import World  # noqa: E402

D_SAFE = 1.0          # the planner's and the NMPC's default
SHORT_FOREST = Path(__file__).parent / 'worlds' / 'short_forest.yaml'
OUTLIERS = CloudNoise(outlier_fraction=0.01, seed=3)
NAMED = {             # (world, how) -> the flight; one process each, two at a time
    ('forest', 'lidar'): dict(sensor='lidar'),
    ('city', 'lidar'): dict(sensor='lidar'),
    ('paper_obstacles', 'depth_camera'): dict(sensor='depth_camera'),
    ('forest', 'depth_camera'): dict(sensor='depth_camera'),
    ('paper_obstacles', 'outliers'): dict(sensor='lidar', noise=OUTLIERS),
    ('forest', 'outliers'): dict(sensor='lidar', noise=OUTLIERS),
}


def assert_safe_and_reached(f):
    assert f.reached, (f.world, f.sensor, f.flight_time, [o.message for _t, o in f.outcomes][-3:])
    assert not f.collided
    assert f.min_clearance >= D_SAFE - 0.15, f.min_clearance


@pytest.fixture(scope='module')
def named_flights():
    """Every flight of NAMED, flown once (about 1 min on 2 cores, city the longest)."""
    keys = list(NAMED)
    runs = [dict(world=load_world(w), duration=150.0, **NAMED[(w, how)]) for w, how in keys]
    return dict(zip(keys, fly_many(runs)))


def test_lidar_without_a_map_flies_paper_obstacles():
    f = fly(load_world('paper_obstacles'), 'lidar', duration=60.0)
    assert_safe_and_reached(f)
    assert f.paths > 1                       # replanned as the obstacles came into view
    assert f.ray_cells > 1e6


@pytest.mark.slow
@pytest.mark.parametrize('world', ['forest', 'city'])
def test_lidar_without_a_map(world, named_flights):
    """City: the LiDAR cannot see above or below its +-15 deg fan, so a box's wall above the
    vehicle is unknown; planning optimistically through it (known_radius 0) flew up along the
    first block's wall, the NMPC seeing only the band of it in the fan: 0.42 m of clearance."""
    assert_safe_and_reached(named_flights[(world, 'lidar')])


@pytest.mark.slow
@pytest.mark.parametrize('world', ['paper_obstacles', 'forest'])
def test_depth_camera_without_a_map(world, named_flights):
    f = named_flights[(world, 'depth_camera')]
    assert f.reached and not f.collided


@pytest.mark.slow
@pytest.mark.parametrize('world', ['paper_obstacles', 'forest'])
def test_one_percent_outliers(world, named_flights):
    assert_safe_and_reached(named_flights[(world, 'outliers')])


@pytest.mark.slow
def test_twenty_random_forests_with_the_lidar():
    """The forest generator's columns (sizes, gaps, density of the forest) on a 27 m strip,
    seeds 1..20: at least 19 reach the goal, none collides, every clearance >= d_safe - 0.15."""
    runs = [dict(world=load_world(SHORT_FOREST, seed=seed), sensor='lidar', duration=80.0)
            for seed in range(1, 21)]
    flights = fly_many(runs)
    assert sum(f.reached for f in flights) >= 19, [f.flight_time for f in flights]
    assert not any(f.collided for f in flights)
    assert min(f.min_clearance for f in flights) >= D_SAFE - 0.15


def test_unknown_space_occupied_plans_only_through_what_was_seen():
    """unknown_space: occupied in the walled courtyard (r_det 15 m: every ray of the fan
    returns): every path the planner sends runs through voxels some ray had touched when it was
    sent (sampled every 5 cm, the vehicle's own voxel aside), and the flight reaches the goal
    safely."""
    unseen = []

    def watch(k, f):
        for t, o in f.outcomes:
            if o.waypoints is None or abs(t - k * DT) > 1e-9:
                continue
            m = f.planner.obstacle_map()
            pts = np.vstack([a + np.linspace(0, 1, 1 + int(np.linalg.norm(b - a) / 0.05))[:, None]
                             * (b - a) for a, b in zip(o.waypoints[:-1], o.waypoints[1:])])
            idx = np.floor((pts - m.origin) / m.resolution).astype(int)
            own = np.all(idx == idx[0], axis=1)
            known = m.log_odds.known()[tuple(idx[~own].T)]
            unseen.extend(pts[~own][~known].tolist())

    f = fly(load_world('courtyard'), 'lidar', duration=40.0, r_det=15.0, on_step=watch,
            planner={'unknown_space': 'occupied'})
    assert_safe_and_reached(f)
    assert f.paths >= 1
    assert not unseen, unseen[:5]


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
