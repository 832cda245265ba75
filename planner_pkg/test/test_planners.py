"""Path properties of the three planners on synthetic grids."""
import math

import numpy as np
import pytest
from los_reference import random_grid, ref_path_valid

from planner_pkg.a_star import octile
from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.hlt_star import HLTParams, hlt_star
from planner_pkg.planner import plan

ALGS = ('a_star', 'lazy_theta_star', 'hlt_star')


def centre(grid, cell):
    return grid.cell_to_world(np.array([cell], float))[0]


@pytest.mark.parametrize('alg', ALGS)
def test_empty_grid_lengths(alg):
    """Any-angle planners return the straight line; A* the octile (26-neighbour) length."""
    g = OccupancyGrid(np.zeros((40, 30, 20), bool), origin=(1.0, -2.0, 0.0), resolution=0.5)
    for s, t in [((0, 0, 0), (39, 29, 19)), ((3, 25, 2), (36, 4, 17)), ((5, 5, 5), (30, 12, 5))]:
        r = plan(g, centre(g, s), centre(g, t), alg)
        d = np.subtract(t, s)
        if alg == 'a_star':
            assert r.length == pytest.approx(octile(*d) * 0.5, abs=1e-9)
        else:
            assert r.length == pytest.approx(np.linalg.norm(d) * 0.5, abs=1e-9)
            assert len(r.waypoints) == 2


def test_exact_endpoints_inside_cells():
    g = OccupancyGrid(np.zeros((20, 20, 20), bool), resolution=0.1)
    s, t = np.array([0.013, 0.19, 0.5]), np.array([1.77, 1.01, 0.333])
    r = plan(g, s, t, 'hlt_star')
    assert r.start_exact and r.goal_exact
    assert np.array_equal(r.waypoints[0], s) and np.array_equal(r.waypoints[-1], t)
    assert r.length == pytest.approx(np.linalg.norm(t - s), abs=1e-12)


def _wall_grid():
    occ = np.zeros((30, 30, 12), bool)
    occ[14:16, :, :] = True
    occ[14:16, 20:23, 4:7] = False  # a 3x3 hole in a 2-thick wall
    return OccupancyGrid(occ)


@pytest.mark.parametrize('alg', ALGS)
def test_path_through_hole_is_valid(alg):
    g = _wall_grid()
    r = plan(g, centre(g, (2, 2, 2)), centre(g, (27, 3, 9)), alg)
    cells = [tuple(c) for c in r.cells.tolist()]
    assert ref_path_valid(g.blocked, cells)
    assert any(14 <= c[0] <= 15 for c in cells) or len(cells) >= 2
    straight = math.dist((2, 2, 2), (27, 3, 9))
    assert r.length > straight  # the wall forces a detour
    assert r.waypoints[0].tolist() == centre(g, (2, 2, 2)).tolist()


def test_every_segment_valid_on_random_grids(rng):
    """Each algorithm's path on random grids passes the independent reference checker."""
    n_paths = 0
    for trial in range(25):
        occ = random_grid(rng, tuple(int(v) for v in rng.integers(8, 20, 3)), rng.random() * 0.3)
        d_safe = 0.0 if trial % 2 else 0.25 * trial % 1.5  # half the trials on an inflated grid
        raw = OccupancyGrid(occ, resolution=0.5)
        grid = raw.inflate(d_safe)
        occ = grid.blocked
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        for _ in range(4):
            s = tuple(free[rng.integers(len(free))])
            t = tuple(free[rng.integers(len(free))])
            lengths = {}
            for alg in ALGS:
                try:
                    r = plan(raw, centre(grid, s), centre(grid, t), alg, d_safe=d_safe)
                except Exception as e:  # noqa: BLE001 - compare outcomes across algorithms
                    lengths[alg] = type(e).__name__
                    continue
                cells = [tuple(c) for c in r.cells.tolist()]
                assert cells[0] == s and cells[-1] == t
                assert ref_path_valid(occ, cells), (alg, cells)
                lengths[alg] = r.length
                n_paths += 1
            kinds = {type(v) for v in lengths.values()}
            assert len(kinds) == 1, lengths  # all found a path or all reported the same error
            if float in kinds:
                # any-angle paths are never longer than the optimal grid path by much
                assert lengths['lazy_theta_star'] <= lengths['a_star'] * 1.1 + 1e-9
                assert lengths['hlt_star'] <= lengths['a_star'] * 1.2 + 1e-9
    assert n_paths > 100


def test_hlt_levels_and_fallback():
    """A passage narrower than the coarse lattice forces finer levels but still succeeds."""
    occ = np.zeros((64, 64, 16), bool)
    occ[30:34, :, :] = True
    occ[30:34, 41, 7] = False  # a single-voxel tunnel through a 4-thick wall
    g = OccupancyGrid(occ)
    s, t = (5, 5, 3), (60, 60, 12)
    tunnel = np.array([31.5, 41.5, 7.5])

    def passes_tunnel(path):  # some segment comes within one cell of the tunnel's axis
        for a, b in zip(path, path[1:]):
            a, b = np.add(a, 0.5), np.add(b, 0.5)
            t_ = np.clip(np.dot(tunnel - a, b - a) / np.dot(b - a, b - a), 0, 1)
            if np.linalg.norm(a + t_ * (b - a) - tunnel) <= 1.0:
                return True
        return False

    r = hlt_star(g, s, t)
    assert r.found and ref_path_valid(occ, r.path) and passes_tunnel(r.path)
    r2 = hlt_star(g, s, t, HLTParams(levels=2, cluster_size=3, refine_levels=(1, 0)))
    assert r2.found and ref_path_valid(occ, r2.path) and passes_tunnel(r2.path)


def test_hlt_statistics_reported():
    occ = np.zeros((48, 48, 24), bool)
    occ[10:38, 20:24, :20] = True
    g = OccupancyGrid(occ)
    # detour_ratio 2: accept the coarse route around the wall (default 1.15 would also run
    # the flat search, as the detour is 1.25 x the straight line)
    r = plan(g, centre(g, (24, 5, 5)), centre(g, (24, 44, 5)), 'hlt_star', detour_ratio=2.0)
    assert r.expansions > 0 and r.los_checks > 0 and r.planning_time > 0
    assert r.levels_used and r.levels_used[0] >= 1
    assert ref_path_valid(g.blocked, [tuple(c) for c in r.cells.tolist()])


def test_hlt_escapes_from_a_nook():
    """A start deep in a bent one-voxel tunnel sees no lattice point: HLT* connects it to
    the lattice by a short fine search instead of falling back to a flat search."""
    occ = np.zeros((64, 64, 64), bool)
    occ[20:30, 20:30, 20:30] = True          # a solid cube ...
    occ[25, 21:25, 25] = False               # ... with a bent 1-voxel tunnel to the outside
    occ[21:25, 21, 25] = False
    occ[21, 21, 25:30] = False
    g = OccupancyGrid(occ)
    s, t = (25, 24, 25), (60, 60, 60)
    r = hlt_star(g, s, t, detour_ratio=3.0)  # the tunnel is a detour: no flat look here
    assert r.found and ref_path_valid(occ, r.path)
    assert r.extra['top_level'] >= 1 and not r.extra['flat_search']


def test_hierarchy_levels_are_sound_and_lazy():
    """Every allowed lattice move is a visible fine segment; levels are built on first use."""
    from los_reference import ref_visible_cells

    from planner_pkg.hierarchy import Hierarchy
    from planner_pkg.search_grid import MOVES
    rng = np.random.default_rng(3)
    occ = rng.random((20, 17, 15)) < 0.06
    h = Hierarchy(occ, cluster_size=2, levels=2)
    assert h.lattice == {} and h.build_time == 0
    lv = h.level(1)
    assert set(h.lattice) == {1} and 0.0 < lv.connectivity <= 1.0
    checked = 0
    for c in zip(*np.nonzero(lv.free)):
        m = lv.mask[lv.node(c)]
        for i, d in enumerate(MOVES):
            if m >> i & 1:
                a = tuple(int(v) * 2 for v in c)
                b = tuple((int(v) + dv) * 2 for v, dv in zip(c, d))
                assert ref_visible_cells(occ, a, b)
                checked += 1
    assert checked > 1000
    assert set(h.build_all().lattice) == {1, 2}
