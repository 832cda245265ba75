"""The enclosure check (connectivity.separated) against an independent breadth-first search on
the fine grid: it never calls connected cells separated, and it finds closed pockets."""
from collections import deque

import numpy as np
import pytest

from planner_pkg.connectivity import factor_for, separated
from core_pkg.geometry.grid import OccupancyGrid


def reachable(blocked, start):
    """Fine free cells 26-connected to `start` (plain Python BFS)."""
    seen = {start}
    queue = deque([start])
    shape = blocked.shape
    while queue:
        c = queue.popleft()
        for d in np.ndindex(3, 3, 3):
            n = tuple(c[i] + d[i] - 1 for i in range(3))
            if n not in seen and all(0 <= n[i] < shape[i] for i in range(3)) \
                    and not blocked[n]:
                seen.add(n)
                queue.append(n)
    return seen


@pytest.mark.parametrize('factor', [1, 2, 3])
def test_never_separates_connected_cells(rng, factor):
    for trial in range(6):
        occ = rng.random((18, 17, 16)) < 0.25
        grid = OccupancyGrid(occ).inflate(1.0)
        free = [tuple(int(v) for v in c) for c in np.argwhere(~grid.blocked)]
        for _ in range(15):
            s, g = (free[i] for i in rng.integers(len(free), size=2))
            if s == g:
                continue
            walled = separated(grid, s, g, budget=500, factor=factor)
            connected = g in reachable(grid.blocked, s)
            if walled is not None:
                assert not connected, (trial, s, g, walled)
            if factor == 1:      # exact on the fine grid: every disconnected pair is found
                assert separated(grid, s, g, budget=10 ** 6, factor=1) is None or not connected
                assert connected or separated(grid, s, g, budget=10 ** 6, factor=1) is not None


def test_finds_a_closed_box_and_names_the_walled_endpoint():
    occ = np.zeros((40, 40, 40), dtype=bool)
    occ[10:30, 10:30, 10:30] = True
    occ[13:27, 13:27, 13:27] = False             # a hollow box, walls 3 cells thick
    grid = OccupancyGrid(occ, resolution=0.25).inflate(0.25)
    inside, outside = (20, 20, 20), (2, 2, 2)
    assert separated(grid, outside, inside, factor=1) == 'goal'
    assert separated(grid, inside, outside, factor=1) == 'start'
    assert separated(grid, (2, 2, 2), (37, 37, 37), factor=1) is None
    occ[20, 20, 10:13] = False                   # a hole in the wall
    grid = OccupancyGrid(occ, resolution=0.25)
    assert separated(grid, outside, inside, factor=1) is None


def test_factor_keeps_inflated_shells_closed():
    assert factor_for(1.0, 0.25) == 2 and factor_for(0.0, 0.25) == 1
    assert factor_for(10.0, 0.25) == 4
