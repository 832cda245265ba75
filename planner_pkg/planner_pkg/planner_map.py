"""The planner's map memory (no rclpy): the obstacle voxels it was given and the dense map it
plans on, built over a box that holds them and the anchors (start, goal).

Obstacle points are kept once per voxel (a lattice anchored at the map origin, so the voxels do
not depend on the bounds); the dense grid (``ObstacleMap``) is built when a plan or a check needs
it, over the box that holds the points and the anchors (plus ``bounds_margin``, aligned to the
coarsest HLT* lattice), and re-built larger when one of them lies outside; the result therefore
does not depend on the order in which map, odometry and goal arrived. Points with a coordinate
beyond ``max_extent`` are dropped; the grid never has more than ``max_cells`` cells (the box
shrinks towards the anchors; points outside are not used). Frame: map (ENU), metres.

With ``map_update: rays`` the sensed clouds are not points but rays from their sensor origin:
the map is a ``ClearingMap`` over a ``LogOddsGrid`` kept across maps (a box that grows copies it
into the larger one; a d_safe change re-inflates the same log-odds). map_cloud voxels (if any)
enter it at the upper clamp. The box grows to hold the returns too.

``flight_map(anchors)`` is the map being flown (kept, grown as needed); ``query_map(anchors)`` a
map for a one-off plan that leaves the memory as it was.
"""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from core_pkg.geometry import errors
from core_pkg.geometry.clearing_map import ClearingMap
from core_pkg.geometry.grid import _shape_from_bounds
from core_pkg.geometry.log_odds import LogOddsGrid, isolated
from core_pkg.geometry.occupancy_map import ObstacleMap, auto_bounds
from planner_pkg.cloud_voxels import KeySet, VoxelBatch, decode, points_batch
from planner_pkg.goals import finite_point
from planner_pkg.planner_params import PlannerParameters


class PlannerMap:
    """Obstacle voxels, sensing origins and (rays) the log-odds, and the map built from them."""

    def __init__(self, params: PlannerParameters, log: Callable[[str], None]) -> None:
        self.params = params
        self._log = log
        self._keys = KeySet()                         # voxel keys of the obstacles
        self._origins: list[np.ndarray] = []          # sensing positions (unknown_is_occupied)
        self.map: Optional[ObstacleMap] = None        # the map being flown
        self.dropped_points = 0                       # beyond max_extent, or outside max_cells
        # map_update rays: the log-odds (kept across maps), the box of the returns
        self._log_odds: Optional[LogOddsGrid] = None
        self._log_odds_box: Optional[np.ndarray] = None         # (2, 3) m the map_cloud went in
        self._sensed_box: Optional[np.ndarray] = None          # (2, 3) m: min, max
        self.ray_cells = 0               # ray voxels walked so far

    @property
    def rays(self) -> bool:
        """Sensed clouds update a log-odds map along their rays (map_update: rays)."""
        return self.params.map_update == 'rays'

    def voxels(self, points: np.ndarray) -> VoxelBatch:
        """The voxel keys of points (N, 3) m at the current resolution and max_extent."""
        return points_batch(points, self.params.resolution, self.params.max_extent)

    def set_params(self, params: PlannerParameters) -> None:
        """d_safe and the floor re-inflate the map on its next use; the sensor model applies to
        the log-odds kept."""
        old, self.params = self.params, params
        if (old.d_safe, old.ground_is_obstacle, old.min_altitude) != (
                params.d_safe, params.ground_is_obstacle, params.min_altitude):
            self.map = None
        if self._log_odds is not None and params.sensor_model() != old.sensor_model():
            self._log_odds.set_model(params.sensor_model())

    @property
    def occupied_voxels(self) -> int:
        """Obstacle voxels in the map (map_cloud and sensed clouds), for diagnostics."""
        if self.rays and self._log_odds is not None:
            return int(np.count_nonzero(self._log_odds.occupied()))
        return len(self._keys)

    @property
    def nbytes(self) -> int:
        """Bytes of the map's dense arrays (0 before the first map)."""
        if isinstance(self.map, ClearingMap):
            return self.map.nbytes
        if self.map is None:
            return 0
        inflated = self.map._inflated
        return int(self.map._occupied.nbytes + (0 if inflated is None
                                                else inflated.occupied.nbytes))

    # --- inputs ------------------------------------------------------------------------------
    def add(self, batch: VoxelBatch, origin: Optional[np.ndarray],
            anchors: np.ndarray) -> tuple[int, bool]:
        """Obstacle voxels (sensed from `origin`, or the map_cloud's when None): (new obstacle
        voxels, whether the map changed)."""
        changed = False
        if self.rays and self.map is None and self._log_odds is not None:
            try:            # the log-odds exist: map_cloud voxels must go into them now
                self.flight_map(anchors)
            except errors.PlanningError:
                pass
        if batch.far:
            self._dropped(batch.far, f'obstacle points farther than max_extent '
                                     f'{self.params.max_extent} m from the map origin')
        if origin is not None and self.params.unknown_space == 'occupied' and not self.rays:
            o = finite_point(origin)
            last = self._origins[-1] if self._origins else None
            if o is not None and (last is None
                                  or np.linalg.norm(o - last) >= self.params.resolution):
                self._origins.append(o)
                if self.map is not None:
                    self.map.add_points(np.zeros((0, 3)), o, self.params.r_det)
                    changed = True
        new = self._keys.add(batch.keys)
        if not len(new):
            return 0, changed
        if self.map is not None:
            centres = decode(new, self.params.resolution)
            inside = self.map.contains_points(centres)
            if not np.all(inside) and self.params.bounds_min == self.params.bounds_max:
                self.map = None             # the box must grow: rebuilt at the next use
            else:
                self.map.add_points(centres[inside])
        return int(len(new)), True

    def integrate(self, points: np.ndarray, origin: np.ndarray,
                  anchors: np.ndarray) -> Optional[tuple[int, bool]]:
        """map_update rays: one scan's rays from `origin` into the log-odds map: (voxels that
        became occupied, whether any was cleared), None when the scan could not be used."""
        p = self.params
        finite = np.all(np.isfinite(points), axis=1)
        near = finite & np.all(np.abs(points) <= p.max_extent, axis=1)
        if np.count_nonzero(finite & ~near):
            self._dropped(int(np.count_nonzero(finite & ~near)),
                          f'obstacle points farther than max_extent {p.max_extent} m '
                          'from the map origin')
        pts = points[near]
        pts = pts[~isolated(pts, p.resolution, p.min_neighbours)]
        if np.any(np.abs(origin) > p.max_extent):
            return None
        both = np.vstack([pts, origin[None]])
        lo, hi = both.min(axis=0), both.max(axis=0)
        box = self._sensed_box
        self._sensed_box = (np.stack([lo, hi]) if box is None
                            else np.stack([np.minimum(box[0], lo), np.maximum(box[1], hi)]))
        try:
            obstacle_map = self.flight_map(anchors)
        except errors.PlanningError:
            return None
        became, cleared, walked = obstacle_map.integrate(origin, pts)
        self.ray_cells += walked
        return became, bool(cleared)

    def _dropped(self, count: int, what: str) -> None:
        """Count dropped points; log when the total first passes each power of two (a throttle
        that does not depend on wall time)."""
        before, self.dropped_points = self.dropped_points, self.dropped_points + count
        if before == 0 or before.bit_length() < self.dropped_points.bit_length():
            self._log(f'{count} {what} dropped ({self.dropped_points} so far)')

    # --- the dense map -----------------------------------------------------------------------
    def flight_map(self, anchors: np.ndarray) -> ObstacleMap:
        """The map being flown, over a box that holds the points and `anchors` ((K, 3) m): built
        or grown (never shrunk) as needed, and kept."""
        lo_hi = self._needed_box(anchors)
        if lo_hi is None:
            return self.map
        self.map = self._build(*lo_hi, keep=True)
        return self.map

    def query_map(self, anchors: np.ndarray) -> ObstacleMap:
        """A map that holds `anchors` too, for one plan: the flight's map when it does, else one
        built for the query alone (the memory, its counts and its log-odds stay as they are)."""
        lo_hi = self._needed_box(anchors)
        return self.map if lo_hi is None else self._build(*lo_hi, keep=False)

    def _needed_box(self, anchors: np.ndarray) -> Optional[tuple[np.ndarray, np.ndarray]]:
        """The box a map for `anchors` needs, None when the flight's map is that map."""
        p = self.params
        if p.bounds_min != p.bounds_max:
            return None if self.map is not None else (np.array(p.bounds_min),
                                                      np.array(p.bounds_max))
        lo, hi = self._box(anchors)
        if self.map is not None and np.all(self.map.bounds_min <= lo + 1e-9) and np.all(
                self.map.bounds_max >= hi - 1e-9):
            return None
        return lo, hi

    def _floor(self) -> Optional[float]:
        p = self.params
        clearance = max(p.d_safe if p.ground_is_obstacle else 0.0, p.min_altitude)
        return p.ground_z + clearance if (p.ground_is_obstacle or p.min_altitude > 0) else None

    def _box(self, anchors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The automatic bounds (module docstring), at most max_cells cells."""
        p = self.params
        step = p.resolution * p.cluster_size ** p.levels

        def aligned(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            base = np.array([0.0, 0.0, p.ground_z])
            # outward to the lattice; a bound already on it stays (so growing is idempotent)
            lo = base + np.floor((lo - base) / step + 1e-9) * step
            hi = base + np.ceil((hi - base) / step - 1e-9) * step
            lo[2] = max(lo[2], p.ground_z)
            return lo, hi

        def cells(lo: np.ndarray, hi: np.ndarray) -> float:
            return float(np.prod(np.ceil((hi - lo) / p.resolution - 1e-9)))

        box = self._keys.box(p.resolution)   # the points' box is all the bounds need
        points = np.zeros((0, 3)) if box is None else box
        if self._sensed_box is not None:     # map_update rays: the returns' box
            points = np.vstack([points, self._sensed_box])
        if not len(anchors):                # no start or goal yet: the box of the points
            if not len(points):
                raise errors.EmptyMapError('nothing known yet: no points, start or goal')
            anchors = points
        a_lo, a_hi = aligned(*auto_bounds(anchors, p.bounds_margin, p.ground_z))
        if self.map is not None:            # grow, never shrink, a box in use
            a_lo, a_hi = np.minimum(a_lo, self.map.bounds_min), np.maximum(a_hi,
                                                                           self.map.bounds_max)
        if cells(a_lo, a_hi) > p.max_cells:
            a_lo, a_hi = aligned(*auto_bounds(anchors, p.bounds_margin, p.ground_z))
        if cells(a_lo, a_hi) > p.max_cells:
            raise errors.OutOfBoundsError(
                f'start and goal are too far apart: their box needs {cells(a_lo, a_hi):.3g} cells'
                f' > max_cells {p.max_cells}')
        if not len(points):
            return a_lo, a_hi
        t_lo, t_hi = auto_bounds(np.vstack([points, anchors]), p.bounds_margin, p.ground_z)
        t_lo, t_hi = aligned(np.minimum(t_lo, a_lo), np.maximum(t_hi, a_hi))
        if cells(t_lo, t_hi) <= p.max_cells:
            return t_lo, t_hi
        lo_s, hi_s = 0.0, 1.0                # shrink towards the anchors' box
        for _ in range(40):
            mid = 0.5 * (lo_s + hi_s)
            box = aligned(a_lo + mid * (t_lo - a_lo), a_hi + mid * (t_hi - a_hi))
            lo_s, hi_s = (mid, hi_s) if cells(*box) <= p.max_cells else (lo_s, mid)
        return aligned(a_lo + lo_s * (t_lo - a_lo), a_hi + lo_s * (t_hi - a_hi))

    def _build(self, lo: np.ndarray, hi: np.ndarray, keep: bool) -> ObstacleMap:
        """A map over lo..hi from the memory; `keep`: it becomes the flight's (the log-odds
        grown with it, the dropped voxels counted, the bounds logged)."""
        p = self.params
        unknown_occupied = p.unknown_space == 'occupied'
        centres = decode(self._keys.keys(), p.resolution)
        if self.rays:
            log_odds = self._grown_log_odds(lo, hi)
            built = ClearingMap(log_odds, p.d_safe, unknown_is_occupied=unknown_occupied,
                                floor=self._floor())
            old = self._log_odds_box     # the box of the kept log-odds (the grown carry them)
            if old is not None:              # those already in the log-odds stay as they are
                centres = centres[~np.all((centres >= old[0]) & (centres <= old[1]), axis=1)]
            if keep:
                self._log_odds = log_odds
                self._log_odds_box = np.stack([built.bounds_min, built.bounds_max])
        else:
            built = ObstacleMap(lo, hi, p.resolution, p.d_safe,
                                unknown_is_occupied=unknown_occupied, floor=self._floor())
        inside = built.contains_points(centres)
        if keep and not np.all(inside):
            self._dropped(int((~inside).sum()), f'obstacle voxels outside the largest map that '
                                                f'max_cells {p.max_cells} allows (not used)')
        built.add_points(centres[inside])
        for origin in self._origins:
            built.add_points(np.zeros((0, 3)), origin, p.r_det)
        if keep:
            self._log(f'map bounds {np.round(lo, 2).tolist()} .. {np.round(hi, 2).tolist()} at '
                      f'{p.resolution} m ({built.cell_count} cells)')
        return built

    def _grown_log_odds(self, lo: np.ndarray, hi: np.ndarray) -> LogOddsGrid:
        """The kept log-odds when they span lo..hi, else a grid over lo..hi carrying them."""
        old = self._log_odds
        if old is not None and np.allclose(old.origin, lo) and np.allclose(
                old.origin + np.array(old.shape) * old.resolution, hi):
            return old
        grown = LogOddsGrid(lo, _shape_from_bounds(lo, hi, self.params.resolution)[1],
                            self.params.resolution, self.params.sensor_model())
        if old is not None:
            old.copy_into(grown)
        return grown
