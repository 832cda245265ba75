"""The growing obstacle map: occupancy from points, known space, inflation cache."""
import numpy as np
import pytest

from planner_pkg.errors import EmptyMapError
from planner_pkg.occupancy_map import ObstacleMap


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
    from planner_pkg.occupancy_map import auto_bounds
    lo, hi = auto_bounds([[0.0, 0.0, 1.0], [10.0, 4.0, 2.0]], 5.0, 0.0)
    np.testing.assert_allclose(lo, [-5.0, -5.0, 0.0])
    np.testing.assert_allclose(hi, [15.0, 9.0, 10.0])          # at least 2 margins high
    lo, hi = auto_bounds([[0.0, 0.0, 1.0]], 0.1, -3.0)           # margin at least 0.5 m
    np.testing.assert_allclose(lo, [-0.5, -0.5, 0.5])
    np.testing.assert_allclose(hi, [0.5, 0.5, 1.5])


@pytest.mark.parametrize('d_safe, resolution', [(1.0, 0.25), (0.6, 0.25), (1.0, 0.5)])
def test_points_added_to_an_inflated_map_grow_it_as_inflating_it_again(d_safe, resolution):
    """The cached inflated grid is grown by the balls of new cells (no distance transform of
    the whole map per sensed cloud): exactly the grid a fresh inflation gives, floor included,
    and balls cut at the map's faces."""
    rng = np.random.default_rng(3)
    grown = ObstacleMap([0, 0, 0], [12, 10, 6], resolution, d_safe=d_safe, floor=1.0)
    grown.add_points(rng.uniform([0, 0, 0], [12, 10, 6], (40, 3)))
    first = grown.inflated()
    batches = [rng.uniform([0, 0, 0], [12, 10, 6], (30, 3)), [[0.0, 0.0, 0.0], [12, 10, 6]]]
    for batch in batches:
        assert grown.add_points(batch) > 0
    assert grown.inflated() is not first
    fresh = ObstacleMap([0, 0, 0], [12, 10, 6], resolution, d_safe=d_safe, floor=1.0)
    fresh.add_points(np.vstack([p for p in [grown.raw_grid().cell_to_world(
        np.argwhere(grown.raw_grid().occupied))]]))
    assert np.array_equal(grown.raw_grid().occupied, fresh.raw_grid().occupied)
    assert np.array_equal(grown.inflated().blocked, fresh.inflated().blocked)
