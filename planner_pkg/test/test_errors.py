"""Each bad input gives its documented error; snapping works and is reported."""
import numpy as np
import pytest

from core_pkg.geometry.errors import (
    EmptyMapError, GoalOccupiedError, InvalidInputError, NoPathError,
    OutOfBoundsError, PlanningError, StartOccupiedError)
from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.planner import plan


@pytest.fixture
def grid():
    occ = np.zeros((20, 20, 10), bool)
    occ[8:12, 8:12, :] = True  # a pillar
    return OccupancyGrid(occ, origin=(0, 0, 0), resolution=0.5)


@pytest.mark.parametrize('bad', [(np.nan, 1, 1), (1, np.inf, 1), (1, 2), 'abc', None, (1, 2, 3, 4)])
def test_invalid_points(grid, bad):
    with pytest.raises(InvalidInputError):
        plan(grid, bad, (1, 1, 1))
    with pytest.raises(InvalidInputError):
        plan(grid, (1, 1, 1), bad)


def test_invalid_parameters(grid):
    with pytest.raises(InvalidInputError):
        plan(grid, (1, 1, 1), (9, 9, 1), algorithm='dijkstra')
    with pytest.raises(InvalidInputError):
        plan(grid, (1, 1, 1), (9, 9, 1), snap_radius=-1)
    with pytest.raises(InvalidInputError):
        plan(grid, (1, 1, 1), (9, 9, 1), 'hlt_star', no_such_param=3)
    with pytest.raises(InvalidInputError):
        plan(grid, (1, 1, 1), (9, 9, 1), 'a_star', heuristic_weight=2)


def test_out_of_bounds(grid):
    with pytest.raises(OutOfBoundsError):
        plan(grid, (-0.01, 1, 1), (9, 9, 1))
    with pytest.raises(OutOfBoundsError):
        plan(grid, (1, 1, 1), (9, 9, 5.01))


def test_occupied_endpoints(grid):
    inside = (5.0, 5.0, 2.0)  # in the pillar
    with pytest.raises(StartOccupiedError):
        plan(grid, inside, (1, 1, 1))
    with pytest.raises(GoalOccupiedError):
        plan(grid, (1, 1, 1), inside)
    # inflation makes a point next to the pillar occupied
    near = (3.8, 5.0, 2.0)
    plan(grid, near, (1, 1, 1))
    with pytest.raises(StartOccupiedError):
        plan(grid, near, (1, 1, 1), d_safe=0.6)


def test_snapping(grid):
    inside = (4.3, 5.0, 2.0)  # 0.3 m inside the pillar's face at x = 4.0 m
    r = plan(grid, inside, (1, 1, 1), snap_radius=1.0)
    assert r.start_snapped and not r.goal_snapped and not r.start_exact
    # the nearest free cell centres are just outside the face x = 4.0 m (4 ties in y, z)
    assert r.waypoints[0][0] == 3.75
    expected = np.sqrt(0.55 ** 2 + 2 * 0.25 ** 2)
    assert np.linalg.norm(r.waypoints[0] - inside) == pytest.approx(expected)
    with pytest.raises(StartOccupiedError):
        plan(grid, (5.0, 5.0, 2.0), (1, 1, 1), snap_radius=0.5)  # pillar centre: too far
    r = plan(grid, (1, 1, 1), (5.0, 5.0, 2.0), snap_radius=2.0)
    assert r.goal_snapped and not r.start_snapped


def test_no_path():
    occ = np.zeros((10, 10, 10), bool)
    occ[5, :, :] = True
    g = OccupancyGrid(occ)
    for alg in ('a_star', 'lazy_theta_star', 'hlt_star'):
        with pytest.raises(NoPathError):
            plan(g, (1.5, 1.5, 1.5), (8.5, 8.5, 8.5), alg)


def test_empty_map():
    with pytest.raises(EmptyMapError):
        plan(OccupancyGrid(np.ones((4, 4, 4), bool)), (1, 1, 1), (2, 2, 2))
    with pytest.raises(EmptyMapError):
        plan(None, (1, 1, 1), (2, 2, 2))


def test_error_hierarchy():
    for e in (EmptyMapError, GoalOccupiedError, InvalidInputError, NoPathError, OutOfBoundsError,
              StartOccupiedError):
        assert issubclass(e, PlanningError)


def test_same_cell(grid):
    r = plan(grid, (1.1, 1.1, 1.1), (1.2, 1.2, 1.2))
    assert len(r.cells) == 2 and r.length == pytest.approx(np.sqrt(3) * 0.1)
