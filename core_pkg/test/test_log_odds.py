"""Log-odds ray casting against exact geometry and OctoMap's update formula."""
import math

import numpy as np
import pytest

from core_pkg.geometry.errors import InvalidInputError
from core_pkg.geometry.log_odds import LogOddsGrid, SensorModel, cast_rays

SHAPE = (8, 8, 8)


def cells(flat, shape=SHAPE):
    return [tuple(int(v) for v in c) for c in np.stack(np.unravel_index(flat, shape), axis=1)]


def test_ray_cells_by_hand():
    # (0.5, 0.5) -> (3.5, 2.5): x faces at t = 1/6, 1/2, 5/6, y faces at t = 1/4, 3/4
    r = cast_rays([0.5, 0.5, 0.5], [[3.5, 2.5, 0.5]], [0, 0, 0], SHAPE, 1.0)
    assert cells(r.free) == [(0, 0, 0), (1, 0, 0), (1, 1, 0), (2, 1, 0), (2, 2, 0)]
    assert cells(r.hits) == [(3, 2, 0)]
    # the reverse ray crosses the same faces in the reverse order
    r = cast_rays([3.5, 2.5, 0.5], [[0.5, 0.5, 0.5]], [0, 0, 0], SHAPE, 1.0)
    assert cells(r.free) == [(3, 2, 0), (2, 2, 0), (2, 1, 0), (1, 1, 0), (1, 0, 0)]
    assert cells(r.hits) == [(0, 0, 0)]


def test_ray_cells_3d_with_origin_and_resolution():
    # grid origin (-1, -1, 0), 0.5 m voxels; (0.1, -0.9, 0.2) -> (0.6, -0.9, 1.7) m:
    # in cells (2.2, 0.2, 0.4) -> (3.2, 0.2, 3.4): x face at t = 0.8/1 = 0.8,
    # z faces at t = 0.6/3 = 0.2, 1.6/3 = 0.533, 2.6/3 = 0.867
    r = cast_rays([0.1, -0.9, 0.2], [[0.6, -0.9, 1.7]], [-1, -1, 0], SHAPE, 0.5)
    assert cells(r.free) == [(2, 0, 0), (2, 0, 1), (2, 0, 2), (3, 0, 2)]
    assert cells(r.hits) == [(3, 0, 3)]


def test_random_rays_match_dense_sampling():
    """Every voxel a ray's interior passes through, found by sampling it 20 000 times (random
    directions: no exact edge or corner crossings), is walked, and nothing else."""
    rng = np.random.default_rng(3)
    shape = (20, 20, 20)
    origin = rng.uniform(2, 18, 3)
    ends = rng.uniform(0.01, 19.99, (40, 3))
    for end in ends:
        r = cast_rays(origin, end[None], [0, 0, 0], shape, 1.0)
        t = np.linspace(0, 1, 20001)[:, None]
        sampled = {tuple(c) for c in np.floor(origin + t * (end - origin)).astype(int)}
        walked = cells(r.free, shape) + cells(r.hits, shape)
        assert len(walked) == len(set(walked))
        assert set(walked) == sampled
        assert walked[-1] == tuple(np.floor(end).astype(int))
        assert len(walked) == np.abs(np.floor(end) - np.floor(origin)).sum() + 1


def test_rays_clipped_to_the_box():
    # ends outside: clears to the face, no hit; origin outside: starts where it enters
    r = cast_rays([0.5, 0.5, 0.5], [[10.5, 0.5, 0.5]], [0, 0, 0], SHAPE, 1.0)
    assert cells(r.free) == [(i, 0, 0) for i in range(8)] and len(r.hits) == 0
    r = cast_rays([-3.5, 0.5, 0.5], [[2.5, 0.5, 0.5]], [0, 0, 0], SHAPE, 1.0)
    assert cells(r.free) == [(0, 0, 0), (1, 0, 0)] and cells(r.hits) == [(2, 0, 0)]
    r = cast_rays([-3.5, 0.5, 0.5], [[-1.0, 5.0, 0.5]], [0, 0, 0], SHAPE, 1.0)
    assert len(r.free) == 0 and len(r.hits) == 0
    r = cast_rays([0.5, 0.5, 0.5], [[np.nan, 1.0, 1.0]], [0, 0, 0], SHAPE, 1.0)
    assert r.cell_count == 0
    with pytest.raises(InvalidInputError):
        cast_rays([np.nan, 0, 0], [[1.0, 1.0, 1.0]], [0, 0, 0], SHAPE, 1.0)


def test_log_odds_after_hits_and_misses_follow_the_formula_and_clamp():
    m = SensorModel()
    g = LogOddsGrid([0, 0, 0], SHAPE, 1.0, m)
    origin, wall = [0.5, 0.5, 0.5], [[5.5, 0.5, 0.5]]
    l_hit, l_miss = math.log(0.7 / 0.3), math.log(0.4 / 0.6)
    l_max, l_min = math.log(0.9 / 0.1), math.log(0.1192 / 0.8808)
    for n in range(1, 8):
        g.integrate(origin, wall)
        assert g.log_odds[5, 0, 0] == pytest.approx(min(n * l_hit, l_max), abs=1e-5)
        assert g.log_odds[2, 0, 0] == pytest.approx(max(n * l_miss, l_min), abs=1e-5)
    assert g.log_odds[5, 0, 0] == pytest.approx(l_max, abs=1e-5)      # clamped after 3 hits
    assert g.log_odds[2, 0, 0] == pytest.approx(l_min, abs=1e-5)      # clamped after 6 misses
    assert g.log_odds[6, 0, 0] == 0.0 and not g.known()[6, 0, 0]       # behind the hit: unseen
    # many returns in one voxel in one scan are one update (OctoMap's per-scan discretisation)
    h = LogOddsGrid([0, 0, 0], SHAPE, 1.0, m)
    h.integrate(origin, [[5.2, 0.5, 0.5], [5.5, 0.6, 0.5], [5.9, 0.1, 0.9]])
    assert h.log_odds[5, 0, 0] == pytest.approx(l_hit, abs=1e-6)
    assert h.log_odds[3, 0, 0] == pytest.approx(l_miss, abs=1e-6)


def test_a_stray_return_is_cleared_by_the_next_rays_through_it():
    g = LogOddsGrid([0, 0, 0], SHAPE, 1.0)
    became, cleared, _ = g.integrate([0.5, 0.5, 0.5], [[3.5, 0.5, 0.5]])   # the outlier
    assert cells(became) == [(3, 0, 0)] and g.occupied()[3, 0, 0]
    g.integrate([0.5, 0.5, 0.5], [[7.5, 0.5, 0.5]])           # 0.847 - 0.405 > l_occ 0.405
    assert g.occupied()[3, 0, 0]
    became, cleared, _ = g.integrate([0.5, 0.5, 0.5], [[7.5, 0.5, 0.5]])
    assert cells(cleared) == [(3, 0, 0)] and not g.occupied()[3, 0, 0]
    assert g.occupied()[7, 0, 0]


def test_a_saturated_obstacle_clears_after_the_number_of_scans_the_clamps_give():
    m = SensorModel()
    g = LogOddsGrid([0, 0, 0], SHAPE, 1.0, m)
    for _ in range(10):
        g.integrate([0.5, 0.5, 0.5], [[3.5, 0.5, 0.5]])
    expected = math.ceil((m.l_max - m.l_occ) / -m.l_miss + 1e-9)   # (2.197 - 0.405) / 0.405
    assert expected == 5
    for k in range(1, 20):
        _, cleared, _ = g.integrate([0.5, 0.5, 0.5], [[7.5, 0.5, 0.5]])
        if len(cleared):
            break
    assert k == expected and cells(cleared) == [(3, 0, 0)]


def test_a_hit_wins_over_a_miss_in_the_same_scan():
    g = LogOddsGrid([0, 0, 0], SHAPE, 1.0)
    g.integrate([0.5, 0.5, 0.5], [[3.5, 0.5, 0.5], [7.5, 0.5, 0.5]])
    assert g.log_odds[3, 0, 0] == pytest.approx(math.log(0.7 / 0.3), abs=1e-6)


def test_bad_sensor_models_are_refused():
    with pytest.raises(InvalidInputError):
        SensorModel(prob_hit=0.4)
    with pytest.raises(InvalidInputError):
        SensorModel(prob_free=0.7)
    with pytest.raises(InvalidInputError):
        SensorModel(clamp_max=1.0)


def test_copy_into_a_larger_box_keeps_the_voxels_in_place():
    a = LogOddsGrid([0, 0, 0], (4, 4, 4), 0.5)
    a.integrate([0.25, 0.25, 0.25], [[1.75, 0.25, 0.25]])
    b = LogOddsGrid([-1.0, 0, 0], (10, 4, 4), 0.5)
    a.copy_into(b)
    assert np.array_equal(b.log_odds[2:6], a.log_odds)
    assert np.count_nonzero(b.log_odds) == np.count_nonzero(a.log_odds)


def test_isolated_returns_are_found_by_their_neighbours():
    from core_pkg.geometry.log_odds import isolated
    wall = np.array([[5.0, y, z] for y in np.arange(0, 2, 0.1) for z in np.arange(0, 1, 0.1)])
    stray = np.array([[1.0, 1.0, 1.0], [1.6, 1.0, 1.0], [3.0, 3.0, 3.0]])   # 0.6 m apart: 2 cells
    pts = np.vstack([wall, stray])
    out = isolated(pts, 0.25, 1)
    assert not out[:len(wall)].any() and out[len(wall):].all()
    pair = np.array([[1.0, 1.0, 1.0], [1.3, 1.0, 1.0]])       # neighbouring cells: kept
    assert not isolated(pair, 0.25, 1).any()
    assert isolated(pair, 0.25, 2).all()
    assert not isolated(stray, 0.25, 0).any()
