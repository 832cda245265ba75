"""Warframe (Moving AI 3D) benchmark samples: A* is exact, every planner's path is valid.

The scenario ``length`` is the optimal 26-neighbour length without corner cutting, so A*
must reproduce it; any-angle planners must return collision-free paths no longer than it
(allowing a small margin for HLT*, which is near-optimal only).  Short problems keep the
test fast; the benchmark script covers long ones.
"""
import numpy as np
import pytest
from los_reference import ref_path_valid

from planner_pkg.planner import plan
from planner_pkg.warframe import load_scenarios, sample_scenarios

# map -> (max scenario length used here, number of problems)
SAMPLES = {'Simple': (30.0, 8), 'Complex': (30.0, 8), 'DA1': (45.0, 6), 'BC1': (45.0, 6)}


def short_sample(warframe_dir, name, seed=7):
    max_len, n = SAMPLES[name]
    scen = load_scenarios(warframe_dir / f'{name}.3dmap.3dscen')
    pool = [s for s in scen if s.length <= max_len]
    return sample_scenarios(pool, n, seed)


def centres(grid, sc):
    return grid.cell_to_world(np.array([sc.start, sc.goal], float))


@pytest.mark.parametrize('name', list(SAMPLES))
def test_a_star_reproduces_optimal_lengths(warframe_dir, load_map, name):
    grid = load_map(name)
    for sc in short_sample(warframe_dir, name):
        s, g = centres(grid, sc)
        r = plan(grid, s, g, 'a_star')
        assert abs(r.length - sc.length) < 1e-6, (name, sc)


@pytest.mark.parametrize('name', list(SAMPLES))
@pytest.mark.parametrize('alg', ['lazy_theta_star', 'hlt_star'])
def test_any_angle_paths_valid_and_short(warframe_dir, load_map, name, alg):
    grid = load_map(name)
    for sc in short_sample(warframe_dir, name)[:4]:
        s, g = centres(grid, sc)
        r = plan(grid, s, g, alg)
        cells = [tuple(c) for c in r.cells.tolist()]
        assert cells[0] == sc.start and cells[-1] == sc.goal
        assert ref_path_valid(grid.blocked, cells), (name, alg, sc)
        assert r.length >= np.linalg.norm(np.subtract(sc.goal, sc.start)) - 1e-9
        limit = 1.0 if alg == 'lazy_theta_star' else 1.05
        assert r.length <= sc.length * limit + 1e-9, (name, alg, sc, r.length)
