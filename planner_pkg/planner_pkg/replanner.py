"""What the planner node decides, without ROS: map upkeep and the replanning policy.

``Replanner(params)`` takes inputs (``add_map_points`` for map_cloud, ``add_sensed_points`` for
the obstacles clouds, ``set_position`` for odometry, ``set_goal``) and ``step()`` returns what
happened as ``Outcome``s (a new path to publish and/or a result code), in this order of rules:

- no goal or no position yet: nothing;
- no map yet (no map_cloud; ``plan_without_map`` false): WAITING_FOR_MAP once, plan when it
  arrives (an empty map_cloud is a map: empty space);
- a new goal (or a live change of d_safe / algorithm with a goal active): plan from the
  position; every result is validated against the current inflated map before it is returned;
- sensed obstacles that block the rest of the path: PATH_BLOCKED, then a replan;
- ``map_update: rays``: voxels cleared since the last plan may open a shorter route: every
  ``SHORTCUT_SCANS`` scans (if any voxel was cleared meanwhile) a plan is made, and flown
  when it is shorter than the rest of the current path by more than ``shortcut_gain``.

The map: obstacle points are kept once per voxel (a lattice anchored at the map origin, so the
voxels do not depend on the bounds); the dense grid (``ObstacleMap``) is built when a plan or a
check needs it, over the box that holds the points, the position and the goal (plus
``bounds_margin``, aligned to the coarsest HLT* lattice), and re-built larger when one of them
lies outside; the result therefore does not depend on the order in which map, odometry and goal
arrived. Points with a coordinate beyond ``max_extent`` are dropped; the grid never has more than
``max_cells`` cells (the box shrinks towards start and goal; points outside are not used).
Frame: map (ENU), metres.

With ``map_update: rays`` the sensed clouds are not points but rays from their sensor origin:
the map is a ``ClearingMap`` over a ``LogOddsGrid`` that the Replanner keeps across maps (a
box that grows copies it into the larger one; a d_safe change re-inflates the same log-odds).
map_cloud voxels (if any) enter it at the upper clamp. The box grows to hold the returns too.

For a one-off plan (benchmarks, the NMPC benchmark's paper_obstacles flight) use
``plan_on_cloud(points, start, goal)``: exactly the node's map and plan with its defaults.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from core_pkg.geometry import errors
from core_pkg.geometry.clearing_map import ClearingMap
from core_pkg.geometry.log_odds import LogOddsGrid, isolated
from planner_pkg.cloud_voxels import KeySet, VoxelBatch, decode, points_batch
from planner_pkg.connectivity import factor_for
from core_pkg.geometry.grid import OccupancyGrid, _shape_from_bounds
from core_pkg.geometry.occupancy_map import ObstacleMap, auto_bounds
from planner_pkg.planner import PlanResult, plan
from planner_pkg.planner_params import PlannerParameters
from core_pkg.geometry.segment_check import nearest_segment
from core_pkg import schema


SHORTCUT_SCANS = 5     # scans between two shortcut plans (a plan costs milliseconds)


class Code(enum.IntEnum):
    """Result codes; the same numbers as the constants of msgs_pkg/msg/PlannerStatus.msg."""

    SUCCESS = 0
    SUCCESS_SNAPPED = 1
    NO_PATH = 2
    START_INVALID = 3
    GOAL_INVALID = 4
    INVALID_INPUT = 5
    EMPTY_MAP = 6
    PATH_BLOCKED = 7
    WAITING_FOR_MAP = 8
    NO_GOAL = 9
    MAP_UPDATED = 10


@dataclass(frozen=True)
class Outcome:
    """One report of the planner: a code, its message and, for a new path, the path."""

    code: Code
    message: str
    waypoints: Optional[np.ndarray] = None       # (N, 3) m, map; set iff a path is to be sent
    result: Optional[PlanResult] = None          # the planner's statistics of that path
    grid: Optional[OccupancyGrid] = None         # the inflated grid the path was checked on

    @property
    def ok(self) -> bool:
        return self.code in (Code.SUCCESS, Code.SUCCESS_SNAPPED)


def _error_code(exc: errors.PlanningError, start_in_bounds: bool) -> Code:
    if isinstance(exc, (errors.NoPathError, errors.PlanningTimeoutError)):
        return Code.NO_PATH
    if isinstance(exc, errors.StartOccupiedError):
        return Code.START_INVALID
    if isinstance(exc, errors.GoalOccupiedError):
        return Code.GOAL_INVALID
    if isinstance(exc, errors.EmptyMapError):
        return Code.EMPTY_MAP
    if isinstance(exc, errors.OutOfBoundsError):
        return Code.GOAL_INVALID if start_in_bounds else Code.START_INVALID
    return Code.INVALID_INPUT


def _point(p: np.ndarray) -> Optional[np.ndarray]:
    a = np.asarray(p, dtype=float).reshape(-1)
    return a if a.shape == (3,) and np.all(np.isfinite(a)) else None


class Replanner:
    """Map upkeep and replanning policy of the planner node (module docstring)."""

    def __init__(self, params: PlannerParameters = PlannerParameters(),
                 log: Optional[Callable[[str], None]] = None) -> None:
        self.params = params
        self._log = log or (lambda text: None)
        self._keys = KeySet()                         # voxel keys of the obstacles
        self._origins: list[np.ndarray] = []          # sensing positions (unknown_is_occupied)
        self.map: Optional[ObstacleMap] = None
        self.map_received = False                     # a map_cloud (even an empty one) arrived
        self.position: Optional[np.ndarray] = None
        self.goal: Optional[np.ndarray] = None
        self.goal_algorithm: Optional[str] = None      # this goal's algorithm (FlyTo option)
        self.path: Optional[np.ndarray] = None
        self.dropped_points = 0                       # beyond max_extent, or outside max_cells
        self._plan_pending = False
        self._map_dirty = False
        self._waiting_reported = False
        # map_update rays: the log-odds (kept across maps), the box of the returns, clearings
        self._log_odds: Optional[LogOddsGrid] = None
        self._log_odds_box: Optional[np.ndarray] = None         # (2, 3) m the map_cloud went in
        self._sensed_box: Optional[np.ndarray] = None          # (2, 3) m: min, max
        self._scans = 0                  # scans since the last plan (or shortcut check)
        self._cleared = False            # and whether they cleared any voxel
        self.ray_cells = 0               # ray voxels walked so far

    # --- inputs ------------------------------------------------------------------------------
    def add_map_points(self, points: np.ndarray) -> int:
        """The known map (map_cloud, (N, 3) m); returns the number of new obstacle voxels."""
        return self.add_map_voxels(self.voxels(points))

    def add_map_voxels(self, batch: VoxelBatch) -> int:
        """The known map as voxels (``voxels()`` or ``cloud_voxels.voxelize`` of the map_cloud,
        at this resolution and max_extent: the node computes them off the executor thread);
        returns the number of new obstacle voxels."""
        self.map_received = True
        return self._add(batch, None)

    def add_sensed_points(self, points: np.ndarray,
                          origin: Optional[np.ndarray] = None) -> int:
        """Obstacle points sensed from `origin` (map_update points: the vehicle position; rays:
        the cloud's sensor origin) [m]; returns the number of new obstacle voxels (a check of
        the remaining path follows at the next step)."""
        if self.rays:
            o = _point(origin) if origin is not None else None
            if o is not None:
                return self._integrate(np.asarray(points, dtype=float).reshape(-1, 3), o)
        return self._add(self.voxels(points), origin)

    @property
    def rays(self) -> bool:
        """Sensed clouds update a log-odds map along their rays (map_update: rays)."""
        return self.params.map_update == 'rays'

    def voxels(self, points: np.ndarray) -> VoxelBatch:
        """The voxel keys of points (N, 3) m at the current resolution and max_extent."""
        return points_batch(points, self.params.resolution, self.params.max_extent)

    def obstacle_map(self) -> ObstacleMap:
        """The dense map over the current box (built / grown as needed), before inflation."""
        return self._ensure_map()

    def set_position(self, position: np.ndarray) -> None:
        """The vehicle's position [m, map]: the start of every plan."""
        p = _point(position)
        if p is not None:
            self.position = p

    def check_goal(self, goal: np.ndarray) -> Optional[Outcome]:
        """Why `goal` [m, map] would be refused before any plan (an Outcome), or None."""
        g = np.asarray(goal, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            return Outcome(Code.INVALID_INPUT, f'goal has non-finite coordinates {g.tolist()}')
        if np.any(np.abs(g) > self.params.max_extent):
            return Outcome(Code.GOAL_INVALID, f'goal {g.tolist()} is farther than max_extent '
                                              f'{self.params.max_extent} m from the map origin')
        return None

    def set_goal(self, goal: np.ndarray, algorithm: Optional[str] = None) -> Optional[Outcome]:
        """A new goal [m, map], planned at the next step (with `algorithm` instead of the
        parameter's for this goal and its replans, when given); an Outcome if it is refused."""
        refused = self.check_goal(goal)
        if refused is not None:
            return refused
        self.goal = np.asarray(goal, dtype=float).reshape(3)
        self.goal_algorithm = algorithm
        self._plan_pending = True
        self._waiting_reported = False
        return None

    def hold(self) -> Optional[Outcome]:
        """Drop the goal and hold where the vehicle is (a FlyTo cancel): the path of the
        current position alone, no replans; None without a position."""
        self.goal, self.path, self._plan_pending = None, None, False
        if self.position is None:
            return None
        here = self.position.copy()
        return Outcome(Code.SUCCESS, f'holding position at {np.round(here, 3).tolist()}',
                       here[None])

    def plan_query(self, start: np.ndarray, goal: np.ndarray,
                   algorithm: Optional[str] = None) -> Outcome:
        """One plan from `start` to `goal` [m, map] on the current map (compute_path_to_pose),
        leaving the goal, the path and the map box being flown untouched."""
        if _point(start) is None:
            return Outcome(Code.INVALID_INPUT, f'start has non-finite coordinates '
                                               f'{np.asarray(start).tolist()}')
        refused = self.check_goal(goal)
        if refused is not None:
            return refused
        if not (self.map_received or self.params.plan_without_map):
            return Outcome(Code.WAITING_FOR_MAP, 'no map_cloud yet (plan_without_map: false)')
        saved = (self.position, self.goal, self.goal_algorithm, self.path, self.map)
        self.position, self.goal = _point(start), np.asarray(goal, dtype=float).reshape(3)
        self.goal_algorithm = algorithm
        try:
            return self._plan()
        finally:
            self.position, self.goal, self.goal_algorithm, self.path = saved[:4]
            if self.map is not saved[4] and saved[4] is not None and not self.rays:
                self.map = saved[4]          # a box grown for the query: the flight keeps its own
                # (with rays the grown box carries the log-odds on: it stays)

    def set_params(self, params: PlannerParameters) -> None:
        """Apply new parameter values; d_safe, algorithm and the map limits replan an active
        goal at the next step (d_safe re-inflates the map)."""
        old, self.params = self.params, params
        if (old.d_safe, old.ground_is_obstacle, old.min_altitude) != (
                params.d_safe, params.ground_is_obstacle, params.min_altitude):
            self.map = None                 # re-inflated (and the floor moved) on next use
        if self._log_odds is not None and params.sensor_model() != old.sensor_model():
            self._log_odds.set_model(params.sensor_model())
        if self.goal is not None and (old.d_safe != params.d_safe
                                      or old.algorithm != params.algorithm):
            self._plan_pending = True

    # --- policy ------------------------------------------------------------------------------
    def step(self) -> list[Outcome]:
        """Decide on what arrived since the last step (module docstring)."""
        if self.goal is None or self.position is None:
            return []
        if not (self.map_received or self.params.plan_without_map):
            if self._waiting_reported:
                return []
            self._waiting_reported = True
            return [Outcome(Code.WAITING_FOR_MAP, 'no map_cloud yet: the goal is planned once a '
                                                  'map arrives (plan_without_map: false)')]
        if self._plan_pending:
            self._plan_pending = self._map_dirty = False
            return [self._plan()]
        if self._map_dirty:
            self._map_dirty = False
            if (self.path is not None and self.params.replan_on_obstacles
                    and not self._remaining_path_free()):
                blocked = Outcome(Code.PATH_BLOCKED,
                                  'newly sensed obstacles block the path; replanning')
                return [blocked, self._plan()]
        if (self._cleared and self._scans >= SHORTCUT_SCANS and self.path is not None
                and self.params.replan_on_obstacles):
            return self._shortcut()
        return []

    def _shortcut(self) -> list[Outcome]:
        """Cleared voxels may open a shorter route: plan, and fly it only if it is shorter than
        the rest of the current path by more than shortcut_gain."""
        self._scans, self._cleared = 0, False
        current = self.path
        rest = _remaining(current, self.position)
        out = self._plan()
        if not out.ok:
            self.path = current
            return []
        length = float(np.linalg.norm(np.diff(out.waypoints, axis=0), axis=1).sum())
        if length >= rest - self.params.shortcut_gain:
            self.path = current
            return []
        return [Outcome(out.code, f'cleared space opens a shorter route ({length:.2f} m < '
                                  f'{rest:.2f} m left): {out.message}', out.waypoints,
                        out.result, out.grid)]

    @property
    def occupied_voxels(self) -> int:
        """Obstacle voxels in the map (map_cloud and sensed clouds), for diagnostics."""
        if self.rays and self._log_odds is not None:
            return int(np.count_nonzero(self._log_odds.occupied()))
        return len(self._keys)

    @property
    def map_bytes(self) -> int:
        """Bytes of the map's dense arrays (0 before the first map)."""
        if isinstance(self.map, ClearingMap):
            return self.map.nbytes
        if self.map is None:
            return 0
        inflated = self.map._inflated
        return int(self.map._occupied.nbytes + (0 if inflated is None
                                                else inflated.occupied.nbytes))

    def inflated(self) -> OccupancyGrid:
        """The inflated grid over the current box (built / grown as needed)."""
        return self._ensure_map().inflated()

    # --- map upkeep --------------------------------------------------------------------------
    def _add(self, batch: VoxelBatch, origin: Optional[np.ndarray]) -> int:
        if self.rays and self.map is None and self._log_odds is not None:
            try:            # the log-odds exist: map_cloud voxels must go into them now
                self._ensure_map()
            except errors.PlanningError:
                pass
        if batch.far:
            self._dropped(batch.far, f'obstacle points farther than max_extent '
                                     f'{self.params.max_extent} m from the map origin')
        if origin is not None and self.params.unknown_space == 'occupied' and not self.rays:
            o = _point(origin)
            last = self._origins[-1] if self._origins else None
            if o is not None and (last is None
                                  or np.linalg.norm(o - last) >= self.params.resolution):
                self._origins.append(o)
                if self.map is not None:
                    self.map.add_points(np.zeros((0, 3)), o, self.params.r_det)
                    self._map_dirty = True
        new = self._keys.add(batch.keys)
        if not len(new):
            return 0
        if self.map is not None:
            centres = decode(new, self.params.resolution)
            inside = self.map.contains_points(centres)
            if not np.all(inside) and self.params.bounds_min == self.params.bounds_max:
                self.map = None             # the box must grow: rebuilt at the next use
            else:
                self.map.add_points(centres[inside])
        self._map_dirty = True
        return int(len(new))

    def _integrate(self, points: np.ndarray, origin: np.ndarray) -> int:
        """map_update rays: one scan's rays from `origin` into the log-odds map."""
        finite = np.all(np.isfinite(points), axis=1)
        near = finite & np.all(np.abs(points) <= self.params.max_extent, axis=1)
        if np.count_nonzero(finite & ~near):
            self._dropped(int(np.count_nonzero(finite & ~near)),
                          f'obstacle points farther than max_extent {self.params.max_extent} m '
                          'from the map origin')
        pts = points[near]
        pts = pts[~isolated(pts, self.params.resolution, self.params.min_neighbours)]
        if np.any(np.abs(origin) > self.params.max_extent):
            return 0
        both = np.vstack([pts, origin[None]])
        lo, hi = both.min(axis=0), both.max(axis=0)
        box = self._sensed_box
        self._sensed_box = (np.stack([lo, hi]) if box is None
                            else np.stack([np.minimum(box[0], lo), np.maximum(box[1], hi)]))
        try:
            obstacle_map = self._ensure_map()
        except errors.PlanningError:
            return 0
        became, cleared, walked = obstacle_map.integrate(origin, pts)
        self.ray_cells += walked
        if became:
            self._map_dirty = True
        self._scans += 1
        self._cleared = self._cleared or bool(cleared)
        return became

    def _dropped(self, count: int, what: str) -> None:
        """Count dropped points; log when the total first passes each power of two (a throttle
        that does not depend on wall time)."""
        before, self.dropped_points = self.dropped_points, self.dropped_points + count
        if before == 0 or before.bit_length() < self.dropped_points.bit_length():
            self._log(f'{count} {what} dropped ({self.dropped_points} so far)')

    def _floor(self) -> Optional[float]:
        p = self.params
        clearance = max(p.d_safe if p.ground_is_obstacle else 0.0, p.min_altitude)
        return p.ground_z + clearance if (p.ground_is_obstacle or p.min_altitude > 0) else None

    def _anchors(self) -> np.ndarray:
        return np.array([a for a in (self.position, self.goal) if a is not None]).reshape(-1, 3)

    def _box(self) -> tuple[np.ndarray, np.ndarray]:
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

        anchors = self._anchors()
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

    def _ensure_map(self) -> ObstacleMap:
        p = self.params
        if p.bounds_min != p.bounds_max:
            if self.map is not None:
                return self.map
            lo, hi = np.array(p.bounds_min), np.array(p.bounds_max)
        else:
            lo, hi = self._box()
            if self.map is not None and np.all(self.map.bounds_min <= lo + 1e-9) and np.all(
                    self.map.bounds_max >= hi - 1e-9):
                return self.map
        unknown_occupied = p.unknown_space == 'occupied'
        centres = decode(self._keys.keys(), p.resolution)
        if self.rays:
            self.map = self._clearing_map(lo, hi, unknown_occupied)
            old = self._log_odds_box
            if old is not None:              # those already in the log-odds stay as they are
                centres = centres[~np.all((centres >= old[0]) & (centres <= old[1]), axis=1)]
            self._log_odds_box = np.stack([self.map.bounds_min, self.map.bounds_max])
        else:
            self.map = ObstacleMap(lo, hi, p.resolution, p.d_safe,
                                   unknown_is_occupied=unknown_occupied, floor=self._floor())
        inside = self.map.contains_points(centres)
        if not np.all(inside):
            self._dropped(int((~inside).sum()), f'obstacle voxels outside the largest map that '
                                                f'max_cells {p.max_cells} allows (not used)')
        self.map.add_points(centres[inside])
        for origin in self._origins:
            self.map.add_points(np.zeros((0, 3)), origin, p.r_det)
        self._log(f'map bounds {np.round(lo, 2).tolist()} .. {np.round(hi, 2).tolist()} at '
                  f'{p.resolution} m ({self.map.cell_count} cells)')
        return self.map

    def _clearing_map(self, lo: np.ndarray, hi: np.ndarray,
                      unknown_occupied: bool) -> ClearingMap:
        """A ClearingMap over lo..hi whose log-odds carry over those of the previous box."""
        p = self.params
        old = self._log_odds
        if old is None or not (np.allclose(old.origin, lo) and np.allclose(
                old.origin + np.array(old.shape) * old.resolution, hi)):
            grown = LogOddsGrid(lo, _shape_from_bounds(lo, hi, p.resolution)[1], p.resolution,
                                p.sensor_model())
            if old is not None:
                old.copy_into(grown)
            self._log_odds = grown
        return ClearingMap(self._log_odds, p.d_safe, unknown_is_occupied=unknown_occupied,
                           floor=self._floor())

    def _remaining_path_free(self) -> bool:
        """The path from the point nearest the vehicle on is free on the current map (a map
        that cannot be built counts as blocked: the replan reports why)."""
        path = self.path
        if self.position is not None and len(path) > 1:
            k, foot = nearest_segment(self.position, path)
            path = np.vstack([foot, path[k + 1:]])
        try:
            return self._ensure_map().path_free(path)
        except errors.PlanningError:
            return False

    # --- planning ----------------------------------------------------------------------------
    def _plan(self) -> Outcome:
        p = self.params
        if np.any(np.abs(self.position) > p.max_extent):
            return Outcome(Code.START_INVALID, f'start {self.position.tolist()} is farther than '
                                               f'max_extent {p.max_extent} m from the map origin')
        try:
            obstacle_map = self._ensure_map()
        except errors.PlanningError as exc:
            return Outcome(Code.GOAL_INVALID, str(exc))
        grid = obstacle_map.inflated()
        algorithm = self.goal_algorithm or p.algorithm
        hlt = ({'levels': p.levels, 'cluster_size': p.cluster_size}
               if algorithm == 'hlt_star' else {})
        try:
            result = plan(grid, self.position, self.goal, algorithm=algorithm,
                          snap_radius=p.snap_radius, time_limit=p.time_limit,
                          component_factor=factor_for(p.d_safe, p.resolution), **hlt)
        except errors.PlanningError as exc:
            inside = bool(grid.contains_points(self.position[None])[0])
            return Outcome(_error_code(exc, inside), str(exc))
        waypoints = np.asarray(result.waypoints, dtype=float)
        if not obstacle_map.path_free(waypoints):
            return Outcome(Code.NO_PATH, 'planned path fails the exact segment check on the '
                                         'current map; not published')
        self.path = waypoints
        self._scans, self._cleared = 0, False
        snapped = [w for w, s in (('start', result.start_snapped),
                                  ('goal', result.goal_snapped)) if s]
        text = (f'{len(waypoints)} waypoints, {result.length:.2f} m, '
                f'{1e3 * result.planning_time:.1f} ms, {result.expansions} expansions, '
                f'{result.los_checks} line-of-sight checks')
        if snapped:
            text += ' (snapped ' + ' and '.join(snapped) + ')'
        code = Code.SUCCESS_SNAPPED if snapped else Code.SUCCESS
        return Outcome(code, text, waypoints, result, grid)


def _remaining(path: np.ndarray, position: Optional[np.ndarray]) -> float:
    """Length [m] of `path` from the point nearest `position` on."""
    if position is not None and len(path) > 1:
        k, foot = nearest_segment(position, path)
        path = np.vstack([foot, path[k + 1:]])
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def plan_on_cloud(points: np.ndarray, start: np.ndarray, goal: np.ndarray,
                  params: PlannerParameters = PlannerParameters(), **overrides) -> Outcome:
    """Plan once from `start` to `goal` [m, map] on the obstacle cloud `points` ((N, 3) m, e.g.
    a simulator's map_cloud) exactly as the node does with `params` (its defaults unless given;
    `overrides` replace single fields, e.g. d_safe=1.5; a refused value raises ValueError with
    the reason). ``outcome.waypoints`` is the path (None on failure: see ``outcome.code``),
    ``outcome.grid`` the inflated grid it was checked on."""
    replanner = Replanner(schema.build(PlannerParameters, overrides, base=params))
    replanner.add_map_points(points)
    replanner.set_position(start)
    refused = replanner.set_goal(goal)
    if refused is not None:
        return refused
    if replanner.position is None:
        return Outcome(Code.INVALID_INPUT, f'start has non-finite coordinates {start}')
    return replanner.step()[0]

