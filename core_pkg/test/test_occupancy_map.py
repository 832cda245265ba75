"""The growing obstacle map: occupancy from points, known space, inflation cache."""
import numpy as np
import pytest

from core_pkg.geometry.errors import EmptyMapError
from core_pkg.geometry.occupancy_map import ObstacleMap


def test_points_mark_cells_and_inflation_is_a_ball():
    m = ObstacleMap([0, 0, 0], [10, 10, 10], 0.5, d_safe=1.0)
    assert m.add_points([[5.1, 5.1, 5.1], [5.2, 5.2, 5.2], [50, 0, 0], [np.nan, 1, 1]]) == 1
    assert m.add_points([[5.1, 5.1, 5.1]]) == 0          # nothing new
    g = m.inflated()
    centres = g.cell_to_world(np.argwhere(g.blocked))
    d = np.linalg.norm(centres - [5.25, 5.25, 5.25], axis=1)
    assert d.max() <= 1.0 + 1e-9
    assert g.blocked.sum() == sum(1 for c in np.ndindex(*g.shape)
                                  if np.linalg.norm(g.cell_to_world(np.array([c]))[0]
                                                    - [5.25, 5.25, 5.25]) <= 1.0 + 1e-9)
    assert m.inflated() is g                                  # cached
    m.add_points([[1.0, 1.0, 1.0]])
    assert m.inflated() is not g


def test_segment_checks_use_the_inflated_map():
    m = ObstacleMap([0, 0, 0], [10, 10, 10], 0.25, d_safe=1.0)
    m.add_points([[5.0, 5.0, 5.0]])
    assert not m.segment_free([1, 5, 5], [9, 5, 5])            # through it
    assert not m.segment_free([1, 5.8, 5], [9, 5.8, 5])        # within d_safe
    assert m.segment_free([1, 6.6, 5], [9, 6.6, 5])            # beyond d_safe + cell
    assert m.path_free([[1, 1, 1], [9, 1, 1], [9, 9, 1]])


def test_unknown_space_counts_as_blocked_until_sensed():
    m = ObstacleMap([0, 0, 0], [20, 20, 10], 0.5, d_safe=0.5, unknown_is_occupied=True)
    assert not m.segment_free([2, 2, 2], [4, 2, 2])
    m.add_points(np.zeros((0, 3)), sensor_origin=[3, 2, 2], sensor_range=4.0)
    assert m.segment_free([2, 2, 2], [4, 2, 2])
    assert not m.segment_free([2, 2, 2], [12, 2, 2])           # beyond what was seen


def test_bad_parameters():
    with pytest.raises(ValueError):
        ObstacleMap([0, 0, 0], [10, 10, 10], 0.5, d_safe=float('nan'))
    with pytest.raises(EmptyMapError):
        ObstacleMap([0, 0, 0], [0, 10, 10], 0.5, d_safe=1.0)


def test_auto_bounds_grow_the_known_box_but_not_below_the_ground():
    from core_pkg.geometry.occupancy_map import auto_bounds
    lo, hi = auto_bounds([[0.0, 0.0, 1.0], [10.0, 4.0, 2.0]], 5.0, 0.0)
    np.testing.assert_allclose(lo, [-5.0, -5.0, 0.0])
    np.testing.assert_allclose(hi, [15.0, 9.0, 10.0])          # at least 2 margins high
    lo, hi = auto_bounds([[0.0, 0.0, 1.0]], 0.1, -3.0)           # margin at least 0.5 m
    np.testing.assert_allclose(lo, [-0.5, -0.5, 0.5])
    np.testing.assert_allclose(hi, [0.5, 0.5, 1.5])


def brute_force_inflation(occupied, shape, radius_cells):
    """Independent expectation: a cell is blocked iff some occupied cell's centre lies within
    radius_cells of its centre (plain loops over the occupied cells)."""
    out = np.zeros(shape, dtype=bool)
    idx = np.indices(shape).reshape(3, -1).T
    for c in np.argwhere(occupied):
        d2 = ((idx - c) ** 2).sum(axis=1)
        out.reshape(-1)[d2 <= radius_cells ** 2 + 1e-9] = True
    return out


@pytest.mark.parametrize('d_safe, floor, unknown', [(1.0, None, False), (0.6, 1.2, False),
                                                    (0.0, None, False), (0.75, None, True)])
def test_incremental_inflation_equals_a_build_from_scratch(d_safe, floor, unknown):
    """Obstacle updates stamp balls onto the cached inflated grid (work proportional to the new
    cells); after every batch the grid equals a map built from all points at once and the
    brute-force ball union."""
    rng = np.random.default_rng(3)
    lo, hi, res = [0, 0, 0], [10, 10, 6], 0.25
    live = ObstacleMap(lo, hi, res, d_safe, unknown_is_occupied=unknown, floor=floor)
    if unknown:
        live.add_points(np.zeros((0, 3)), sensor_origin=[5, 5, 3], sensor_range=7.0)
    seen = []
    live.inflated()
    for batch in range(6):
        pts = rng.uniform([0, 0, 0], [10, 10, 6], (rng.integers(1, 9), 3))
        seen.append(pts)
        before = live.inflated()
        frozen = before.blocked.copy()
        live.add_points(pts[::2])                       # copy on write (before is handed out)
        assert live._inflated is not None               # stamped, not dropped
        live.segment_free([0.1, 0.1, 0.1], [9.9, 9.9, 5.9])   # a check keeps no grid ...
        live.add_points(pts[1::2])                      # ... so this one stamps in place
        assert live._inflated is not None
        grid = live.inflated()
        assert np.array_equal(before.blocked, frozen)        # a grid handed out never changes
        scratch = ObstacleMap(lo, hi, res, d_safe, unknown_is_occupied=unknown, floor=floor)
        if unknown:
            scratch.add_points(np.zeros((0, 3)), sensor_origin=[5, 5, 3], sensor_range=7.0)
        scratch.add_points(np.vstack(seen))
        assert np.array_equal(grid.blocked, scratch.inflated().blocked)
        expect = brute_force_inflation(live.raw_grid().blocked, live.shape, d_safe / res)
        if floor is not None:
            expect[:, :, live.origin[2] + np.arange(live.shape[2]) * res < floor - 1e-9] = True
        if unknown:
            expect |= ~live.raw_grid().known
        assert np.array_equal(grid.blocked, expect)


def test_a_large_update_falls_back_to_a_full_inflation():
    m = ObstacleMap([0, 0, 0], [4, 4, 4], 0.25, d_safe=1.0)
    g = m.inflated()
    pts = np.random.default_rng(4).uniform(0, 4, (400, 3))
    m.add_points(pts)
    assert m._inflated is None                     # dropped, not stamped 400 x 257 times
    scratch = ObstacleMap([0, 0, 0], [4, 4, 4], 0.25, d_safe=1.0)
    scratch.add_points(pts)
    assert np.array_equal(m.inflated().blocked, scratch.inflated().blocked)
    assert not np.array_equal(g.blocked, m.inflated().blocked)
