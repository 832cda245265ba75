"""Segment test between arbitrary points: equals the exact supercover on cell centres, and
touches exactly the voxels whose closed boxes meet the segment."""
import numpy as np
import pytest

from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.line_of_sight import supercover
from core_pkg.geometry.segment_check import nearest_segment, path_free, segment_free, touched_cells

rng = np.random.default_rng(5)


def box_segment_distance(lo, hi, a, b, n=4001):
    t = np.linspace(0, 1, n)[:, None]
    p = a + t * (b - a)
    return np.min(np.linalg.norm(np.maximum(np.maximum(lo - p, 0), p - hi), axis=1))


def test_equals_integer_supercover_between_cell_centres():
    grid = OccupancyGrid(np.zeros((12, 12, 12), bool), origin=(-1.0, 2.0, 0.5), resolution=0.5)
    for _ in range(300):
        c0, c1 = rng.integers(0, 12, size=(2, 3))
        if rng.random() < 0.3:      # force diagonal / edge / corner cases
            c1 = c0 + rng.integers(-3, 4) * rng.integers(0, 2, size=3)
            c1 = np.clip(c1, 0, 11)
        mine = touched_cells(grid, grid.cell_to_world(c0[None])[0], grid.cell_to_world(c1[None])[0])
        ref = supercover(c0, c1)
        assert {tuple(c) for c in mine} == {tuple(c) for c in ref}, (c0, c1)


def test_arbitrary_segments_touch_exactly_the_meeting_boxes():
    grid = OccupancyGrid(np.zeros((6, 6, 6), bool), resolution=1.0)
    for _ in range(60):
        a, b = rng.uniform(0.2, 5.8, size=(2, 3))
        cells = {tuple(c) for c in touched_cells(grid, a, b)}
        for c in np.ndindex(6, 6, 6):
            d = box_segment_distance(np.array(c, float), np.array(c, float) + 1, a, b)
            if d > 1e-3:
                assert c not in cells
            elif d < 1e-12 and c not in cells:
                # the sampled distance can only overestimate: a box at sampled distance 0 is met
                pytest.fail(f'{c} meets the segment {a}->{b} but was not reported')


def test_blocked_cells_and_outside():
    occ = np.zeros((5, 5, 5), bool)
    occ[2, 2, 2] = True
    grid = OccupancyGrid(occ, resolution=1.0)
    assert not segment_free(grid, [0.5, 0.5, 0.5], [4.5, 4.5, 4.5])       # through the centre
    assert segment_free(grid, [0.5, 0.5, 0.5], [4.5, 0.5, 0.5])
    assert segment_free(grid, [2.0, 1.5, 2.5], [2.0, 1.5, 2.5])            # face of (1|2, 1, 2)
    assert not segment_free(grid, [2.0, 2.0, 2.5], [2.0, 2.0, 2.5])        # edge of (2, 2, 2)
    assert not segment_free(grid, [1.0, 2.5, 2.5], [1.999999999999, 2.5, 2.5])   # eps contact
    assert segment_free(grid, [0.5, 2.5, 2.5], [1.9, 2.5, 2.5])
    assert not segment_free(grid, [0.5, 0.5, 0.5], [6.0, 0.5, 0.5])        # leaves the grid
    assert segment_free(grid, [0.5, 0.5, 0.5], [6.0, 0.5, 0.5], outside_blocked=False)
    assert path_free(grid, [[0.5, 0.5, 0.5], [4.5, 0.5, 0.5], [4.5, 4.5, 0.5]])
    assert not path_free(grid, [[0.5, 0.5, 0.5], [4.5, 4.5, 4.5]])


def test_nearest_segment_and_foot_point():
    w = [[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 4.0, 0.0]]
    k, foot = nearest_segment([1.0, 0.5, 0.0], w)
    assert k == 0 and foot == pytest.approx([1.0, 0.0, 0.0])
    k, foot = nearest_segment([4.5, 3.0, 1.0], w)
    assert k == 1 and foot == pytest.approx([4.0, 3.0, 0.0])
    k, foot = nearest_segment([-2.0, 0.0, 0.0], w)             # before the start: clamped
    assert k == 0 and foot == pytest.approx([0.0, 0.0, 0.0])
    k, foot = nearest_segment([4.0, 9.0, 0.0], w)              # past the end
    assert k == 1 and foot == pytest.approx([4.0, 4.0, 0.0])
