"""A growing voxel map of sensed obstacles, and its inflated grid for planning and smoothing.

Used by the planner's Replanner (to plan on, and to check that a path is still free when new
obstacles are sensed) and by the NMPC node (to keep the smoothed reference free on the same
inflated map the planner used). Frame: map (ENU), metres.

Unknown space: cells become *known* when they lie within `sensor_range` of a position the
obstacle sensor reported from (the simulator's sensor is omnidirectional and sees through
obstacles, so everything within r_det is observed). With `unknown_is_occupied` the planner
treats never-observed cells as obstacles (conservative); otherwise as free (optimistic,
replanning when obstacles appear).

The ground: with a `floor` [m, map z], every cell whose bottom face lies below it is blocked in
the inflated grid (the planner passes ground_z + d_safe), so no point of a path that passes the
segment checks lies lower than the floor.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from core_pkg.geometry.arrays import sorted_unique
from core_pkg.geometry.errors import InvalidInputError
from core_pkg.geometry.grid import GridBox, OccupancyGrid, _shape_from_bounds
from core_pkg.geometry.segment_check import path_free, segment_free


def auto_bounds(points: np.ndarray, margin: float,
                ground_z: float) -> tuple[np.ndarray, np.ndarray]:
    """Map bounds around what is known (obstacle points, start, goal; (N, 3) m): their box
    grown by `margin` (at least 0.5 m), never below `ground_z`, at least 2 margins high."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    margin = max(margin, 0.5)
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    lo[2] = max(lo[2], ground_z)
    hi[2] = max(hi[2], lo[2] + 2 * margin)
    return lo, hi



def ball_offsets(r: float) -> np.ndarray:
    """Cell offsets (M, 3) whose centre lies within `r` cells of a cell centre (with a 1e-9
    tolerance, the one of ``OccupancyGrid.inflate``)."""
    n = int(np.floor(r + 1e-9))
    a = np.arange(-n, n + 1)
    offs = np.stack(np.meshgrid(a, a, a, indexing='ij'), axis=-1).reshape(-1, 3)
    return offs[(offs * offs).sum(axis=1) <= r * r + 1e-9]

class ObstacleMap(GridBox):
    """Occupancy over fixed bounds at a fixed resolution; inflated by d_safe on demand (cached)."""

    def __init__(self, bounds_min: np.ndarray, bounds_max: np.ndarray, resolution: float,
                 d_safe: float, unknown_is_occupied: bool = False,
                 floor: Optional[float] = None) -> None:
        self.origin, self.shape, self.resolution = _shape_from_bounds(bounds_min, bounds_max,
                                                                      resolution)
        if not np.isfinite(d_safe) or d_safe < 0.0:
            raise InvalidInputError(f'd_safe must be finite and >= 0, got {d_safe}')
        self.d_safe = float(d_safe)
        self.unknown_is_occupied = bool(unknown_is_occupied)
        self._occupied = np.zeros(self.shape, dtype=bool)
        self._known: Optional[np.ndarray] = (np.zeros(self.shape, dtype=bool)
                                             if unknown_is_occupied else None)
        self._inflated: Optional[OccupancyGrid] = None
        self._shared = False            # the inflated grid was handed out: copy before a change
        self.floor = None if floor is None else float(floor)

    @classmethod
    def from_grid(cls, grid: OccupancyGrid, d_safe: float) -> 'ObstacleMap':
        """A map whose occupancy starts as a complete known grid (a world file, a .3dmap)."""
        m = cls(grid.bounds_min, grid.bounds_max, grid.resolution, d_safe)
        m._occupied[...] = grid.occupied
        return m

    @property
    def cell_count(self) -> int:
        """Number of voxels of the map (memory: about 10 bytes each while inflating)."""
        return int(np.prod(self.shape))

    def add_points(self, points: np.ndarray, sensor_origin: Optional[np.ndarray] = None,
                   sensor_range: float = 0.0) -> int:
        """Mark the cells holding `points` (N, 3) as occupied; with a sensor origin, also mark the
        cells within `sensor_range` [m] of it as known. Returns how many cells became occupied."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if self._known is not None and sensor_origin is not None and sensor_range > 0.0:
            self._mark_known(np.asarray(sensor_origin, dtype=float), sensor_range)
        pts = pts[self.contains_points(pts)]
        if not len(pts):
            return 0
        idx = np.floor((pts - self.origin) / self.resolution).astype(np.int64)
        idx = np.minimum(idx, np.array(self.shape) - 1)      # the max faces: the last cells
        flat = np.ravel_multi_index(idx.T, self.shape)
        occupied = self._occupied.reshape(-1)                 # a view: C-contiguous
        new = sorted_unique(flat[~occupied[flat]])
        if len(new):
            occupied[new] = True
            self._grow_inflated(new)
        return int(len(new))

    def _ball(self) -> np.ndarray:
        """Cell offsets (M, 3) within d_safe of a cell centre: the inflation's ball, with the
        tolerance of ``OccupancyGrid.inflate`` (so stamping it equals inflating)."""
        return ball_offsets(self.d_safe / self.resolution)

    def _grow_inflated(self, new: np.ndarray) -> None:
        """New occupied cells (flat indices) only add blocked cells to the inflated grid: the
        ball around each of them. Stamping those balls onto the cached inflated grid gives
        exactly the grid a full inflation would, for work proportional to the new cells. A grid
        handed out by ``inflated()`` (a plan holds it, planners cache derived structures on it)
        is never changed: it is copied once first (copy on write). When the stamping would
        approach a full inflation, the cache is dropped instead."""
        if self._inflated is None:
            return
        ball = self._ball()
        if len(new) * len(ball) > self.cell_count // 8:
            self._changed()
            return
        old = self._inflated
        if self._shared:
            grid = OccupancyGrid(old.occupied, self.origin, self.resolution, known=old.known,
                                 unknown_is_occupied=old.unknown_is_occupied)
            self._inflated, self._shared = grid, False
        grid = self._inflated
        targets = [grid.occupied] + ([grid.blocked] if grid.blocked is not grid.occupied else [])
        cells = np.stack(np.unravel_index(new, self.shape), axis=1)
        top = np.array(self.shape)
        step = max(1, (1 << 20) // len(ball))
        for arr in targets:
            arr.setflags(write=True)
        for i in range(0, len(cells), step):
            t = (cells[i:i + step, None, :] + ball[None]).reshape(-1, 3)
            t = np.ravel_multi_index(t[np.all((t >= 0) & (t < top), axis=1)].T, self.shape)
            for arr in targets:
                arr.reshape(-1)[t] = True
        for arr in targets:
            arr.setflags(write=False)
        grid.cache.clear()

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """True where a point (N, 3) [m] lies in the closed box of the map."""
        p = np.asarray(points, dtype=float)
        return np.all((p >= self.origin) & (p <= self.bounds_max), axis=-1)

    def _mark_known(self, origin: np.ndarray, radius: float) -> None:
        lo = np.maximum(np.floor((origin - radius - self.origin) / self.resolution), 0).astype(int)
        hi = np.minimum(np.ceil((origin + radius - self.origin) / self.resolution),
                        np.array(self.shape)).astype(int)
        if np.any(hi <= lo):
            return
        axes = [self.origin[k] + (np.arange(lo[k], hi[k]) + 0.5) * self.resolution - origin[k]
                for k in range(3)]
        d2 = axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2 + axes[2][None, None, :] ** 2
        block = self._known[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
        seen = d2 <= radius * radius
        if np.any(seen & ~block):
            block |= seen
            self._changed()

    def _changed(self) -> None:
        self._inflated = None
        self._shared = False

    def raw_grid(self) -> OccupancyGrid:
        """The sensed occupancy (not inflated)."""
        return OccupancyGrid(self._occupied, self.origin, self.resolution, known=self._known,
                             unknown_is_occupied=self.unknown_is_occupied)

    def inflated(self) -> OccupancyGrid:
        """Obstacles (and unknown cells, if they count as occupied) grown by d_safe: a cell is
        blocked iff its centre is within d_safe of a blocked cell's centre (Euclidean ball).
        The grid returned never changes (later obstacles go into a copy)."""
        grid = self._current()
        self._shared = True
        return grid

    def _current(self) -> OccupancyGrid:
        """The inflated grid for a check that does not keep it (may change in place later)."""
        if self._inflated is None:
            grid = self.raw_grid().inflate(self.d_safe)
            if self.floor is not None:
                bottoms = self.origin[2] + np.arange(self.shape[2]) * self.resolution
                low = bottoms < self.floor - 1e-9
                if np.any(low):
                    blocked = np.array(grid.occupied)
                    blocked[:, :, low] = True
                    grid = OccupancyGrid(blocked, self.origin, self.resolution, known=grid.known,
                                         unknown_is_occupied=grid.unknown_is_occupied)
            self._inflated = grid
        return self._inflated

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Exact test of the segment a-b [m] against the inflated map (outside = blocked)."""
        return segment_free(self._current(), a, b)

    def path_free(self, waypoints: np.ndarray) -> bool:
        """Every segment of the polyline `waypoints` (N, 3) [m] is free on the inflated map."""
        return path_free(self._current(), waypoints)

    @property
    def occupied_count(self) -> int:
        return int(self._occupied.sum())
