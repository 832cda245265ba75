"""Is the goal (or the start) walled in? A bounded flood fill, so that an enclosed endpoint is
reported as NO_PATH at once instead of after the search's time limit.

Sound, not complete: the fill runs over 26-neighbours on a copy of the grid coarsened by
`factor` per axis, where a coarse cell is free when any of its fine cells is free. Every path
the planners can return moves through free fine cells that are 26-neighbours of each other, so
it also moves through free coarse cells that are 26-neighbours; if the coarse component of one
endpoint is finite (the fill ends within `budget` cells) and does not hold the other endpoint,
no path exists. A fill that exceeds the budget proves nothing and the search runs as before.
Coarsening makes the fill cheaper but lets thin walls leak (again no proof): walls made of
inflated surfaces are at least 2 d_safe thick, and a wall tilted against the axes stays closed
for 26-neighbours when it is about 4 coarse cells thick, hence `factor` <= (2 d_safe /
resolution + 1) / 4 (``factor_for``; 2 for the defaults, checked on a sphere shell). Results
are cached on the grid (grids are immutable: one cache per map version).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from core_pkg.geometry.arrays import sorted_unique
from core_pkg.geometry.grid import OccupancyGrid

#: coarse cells a fill may visit before it gives up
DEFAULT_BUDGET = 20_000


def factor_for(d_safe: float, resolution: float) -> int:
    """The coarsening (1..4) that keeps shells of inflated surfaces closed (module docstring)."""
    return int(min(4, max(1, (2.0 * d_safe / resolution + 1.0) // 4)))

_OFFSETS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                     if (i, j, k) != (0, 0, 0)])


class _Coarse:
    """The coarsened free space of one grid, padded by a blocked border, flat indexed."""

    def __init__(self, grid: OccupancyGrid, factor: int) -> None:
        k = self.factor = int(factor)
        free = ~np.asarray(grid.blocked)
        pad = [(0, -s % k) for s in free.shape]
        free = np.pad(free, pad, constant_values=False)
        nx, ny, nz = (s // k for s in free.shape)
        coarse = free.reshape(nx, k, ny, k, nz, k).any(axis=(1, 3, 5))
        self.free = np.pad(coarse, 1, constant_values=False).ravel()
        self.dims = np.array(coarse.shape) + 2
        strides = np.array([self.dims[1] * self.dims[2], self.dims[2], 1])
        self.strides = strides
        self.offsets = _OFFSETS @ strides
        self.components: list[np.ndarray] = []     # finite components found so far (sorted)
        self.unbounded = np.zeros(self.free.shape, dtype=bool)   # cells of unfinished fills
        self._mark = np.zeros(self.free.shape, dtype=bool)

    def index(self, cell: tuple) -> int:
        return int(((np.asarray(cell) // self.factor + 1) * self.strides).sum())

    def component(self, start: int, target: int, budget: int) -> Optional[np.ndarray]:
        """Sorted flat indices of the finite component of `start`; None when the fill exceeds
        `budget` cells or reaches `target` (then nothing is proven or they are connected)."""
        for comp in self.components:
            i = np.searchsorted(comp, start)
            if i < len(comp) and comp[i] == start:
                return comp
        if self.unbounded[start]:
            return None
        frontier = np.array([start])
        visited = [frontier]
        count = 1
        self._mark[start] = True
        found = None
        while len(frontier):
            nb = (frontier[:, None] + self.offsets[None, :]).ravel()
            nb = sorted_unique(nb[self.free[nb] & ~self._mark[nb]])
            self._mark[nb] = True
            visited.append(nb)
            count += len(nb)
            if count > budget or self._mark[target] or np.any(self.unbounded[nb]):
                break
            frontier = nb
        else:
            found = np.sort(np.concatenate(visited))
            self.components.append(found)
        cells = np.concatenate(visited)
        self._mark[cells] = False
        if found is None:
            self.unbounded[cells] = True     # connected to a big component (or to target)
        return found


def separated(grid: OccupancyGrid, start_cell: tuple, goal_cell: tuple,
              budget: int = DEFAULT_BUDGET, factor: int = 2) -> Optional[str]:
    """Which endpoint ('goal' or 'start') is provably walled off from the other on `grid`
    (free fine cells `start_cell`, `goal_cell`), or None when no proof was found."""
    key = ('coarse_components', int(factor))
    coarse = grid.cache.get(key)
    if coarse is None:
        coarse = grid.cache[key] = _Coarse(grid, factor)
    s, g = coarse.index(start_cell), coarse.index(goal_cell)
    for name, here, there in (('goal', g, s), ('start', s, g)):
        comp = coarse.component(here, there, budget)
        if comp is not None:
            i = np.searchsorted(comp, there)
            if i >= len(comp) or comp[i] != there:
                return name
            return None         # a finite component holding both: connected
    return None
