"""ClearingMap: the inflated grid follows the log-odds occupancy both ways, equal to a full
inflation of the current occupancy (ObstacleMap from scratch) at every step."""
import numpy as np

from core_pkg.geometry.clearing_map import ClearingMap, ball_counts
from core_pkg.geometry.log_odds import LogOddsGrid
from core_pkg.geometry.occupancy_map import ObstacleMap
from core_pkg.geometry.segment_check import segment_free


def scratch_inflation(m: ClearingMap) -> np.ndarray:
    ref = ObstacleMap(m.bounds_min, m.bounds_max, m.resolution, m.d_safe, floor=m.floor)
    occ = np.argwhere(m.log_odds.occupied())
    ref.add_points(m.origin + (occ + 0.5) * m.resolution)
    return np.asarray(ref.inflated().occupied)


def test_ball_counts_equal_a_loop_over_the_ball():
    rng = np.random.default_rng(1)
    occ = rng.random((9, 8, 7)) < 0.05
    m = ObstacleMap([0, 0, 0], [9, 8, 7], 1.0, d_safe=2.2)
    ball = m._ball()
    counts = ball_counts(occ, ball)
    ref = np.zeros(occ.shape, dtype=int)
    for c in np.argwhere(occ):
        for o in ball:
            t = c + o
            if np.all(t >= 0) and np.all(t < occ.shape):
                ref[tuple(t)] += 1
    assert np.array_equal(counts, ref)


def test_inflation_grows_and_shrinks_with_the_occupancy():
    g = LogOddsGrid([0, 0, 0], (40, 40, 16), 0.25)
    m = ClearingMap(g, d_safe=1.0, floor=0.5)
    origin = np.array([1.0, 5.0, 2.0])
    wall = np.array([[6.0, y, z] for y in np.arange(3.0, 7.0, 0.2) for z in np.arange(1, 3, 0.2)])
    held = m.inflated()                              # a plan holds this grid: never changed
    before = np.array(held.occupied)
    for _ in range(3):
        m.integrate(origin, wall)
        assert np.array_equal(m.inflated().occupied, scratch_inflation(m))
    assert m.path_free(np.array([[1.0, 5.0, 2.0], [9.0, 5.0, 2.0]])) is False
    assert np.array_equal(held.occupied, before)
    # the wall moved 2 m back (its projection from the sensor): the rays through its old place
    far = origin + (wall - origin) * 7.0 / 5.0
    cleared = 0
    for _ in range(12):
        cleared += m.integrate(origin, far)[1]
        assert np.array_equal(m.inflated().occupied, scratch_inflation(m))
    assert cleared > 0 and m.cleared_total == cleared
    idx = tuple(np.floor((wall - m.origin) / 0.25).astype(int).T)    # seen through: cleared
    assert not m.log_odds.occupied()[idx].any()
    assert m.path_free(np.array([[1.0, 5.0, 2.0], [6.5, 5.0, 2.0]]))
    assert not m.path_free(np.array([[1.0, 5.0, 2.0], [9.0, 5.0, 2.0]]))
    assert not m.segment_free(np.array([1.0, 5.0, 2.0]), np.array([1.0, 5.0, 0.3]))  # floor


def test_known_map_points_and_unknown_space():
    g = LogOddsGrid([0, 0, 0], (20, 20, 8), 0.5)
    m = ClearingMap(g, d_safe=0.5, unknown_is_occupied=True)
    assert m.add_points(np.array([[5.2, 5.2, 1.2]])) == 1
    assert m.occupied_count == 1
    # nothing seen yet: everything blocked
    assert not m.segment_free(np.array([1.2, 1.2, 1.2]), np.array([2.2, 1.2, 1.2]))
    m.integrate(np.array([1.2, 1.2, 1.2]), np.array([[8.7, 1.2, 1.2]]))
    assert m.segment_free(np.array([1.2, 1.2, 1.2]), np.array([7.2, 1.2, 1.2]))
    assert not m.segment_free(np.array([1.2, 1.2, 1.2]), np.array([1.2, 3.2, 1.2]))


def test_never_observed_voxels_near_the_vehicle_and_a_return_block():
    """near_unknown_blocked: the inflated grid plus the never-observed voxels whose centre lies
    within the radius of the position (its own voxel aside) and of an occupied voxel (a
    return); observed free voxels, far unknown ones and the map's own inflated grid stay as
    they were; before any scan, or with no return near, nothing blocks."""
    g = LogOddsGrid([0, 0, 0], (20, 20, 8), 0.5)
    m = ClearingMap(g, d_safe=0.5)
    p = np.array([2.25, 5.25, 2.25])                   # a voxel centre
    m.integrate(p, np.array([[9.25, 5.25, 2.25]]))    # one ray along +x, a return 7 m away
    assert m.near_unknown_blocked(p, 1.5) is m.inflated()            # open space: no zone
    m.integrate(p, np.array([[3.75, 5.25, 2.25]]))    # a return 1.5 m along +x
    before = np.array(m.inflated().occupied)
    grid = m.near_unknown_blocked(p, 1.5)
    centres = m.origin + (np.argwhere(np.ones(g.shape)) + 0.5) * 0.5
    near = (np.linalg.norm(centres - p, axis=1) <= 1.5).reshape(g.shape)
    by_return = (np.linalg.norm(centres - [3.75, 5.25, 2.25], axis=1) <= 1.5).reshape(g.shape)
    own = tuple(np.floor((p - m.origin) / 0.5).astype(int))
    assert g.occupied()[7, 10, 4] and np.count_nonzero(g.occupied()) == 2
    expect = before | (near & by_return & ~g.known())
    expect[own] = before[own]
    assert np.array_equal(grid.occupied, expect)
    assert g.known()[own] and not grid.occupied[own]
    assert grid.occupied[5, 12, 4] and not grid.occupied[3, 12, 4]  # unseen: 1.41 / 2.24 m from it
    assert not grid.occupied[5, 10, 4]                              # seen free, on the ray
    assert np.array_equal(m.inflated().occupied, before)             # the map's grid unchanged
    assert m.segment_free(p, p + [0.0, 1.0, 0.0])                   # the map itself: free
    assert segment_free(grid, p, p + [0.5, 0.0, 0.0])               # along the seen ray
    assert not segment_free(grid, p, p + [1.0, 1.0, 0.0])           # into the unseen
    fresh = ClearingMap(LogOddsGrid([0, 0, 0], (20, 20, 8), 0.5), d_safe=0.5)
    assert fresh.near_unknown_blocked(p, 1.5) is fresh.inflated()    # no scan yet: as before
