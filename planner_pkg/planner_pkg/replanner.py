"""What the planner node decides, without ROS: the replanning policy.

``Replanner(params)`` takes inputs (``add_map_points`` for map_cloud, ``add_sensed_points`` for
the obstacles clouds, ``set_position`` for odometry, ``set_goal``) and ``step()`` returns what
happened as ``Outcome``s (a new path to publish and/or a result code), in this order of rules:

- no goal or no position yet: nothing;
- no map yet (no map_cloud; ``plan_without_map`` false): WAITING_FOR_MAP once, plan when it
  arrives (an empty map_cloud is a map: empty space);
- a new goal (or a live change of d_safe / algorithm with a goal active): plan from the
  position; every result is validated against the current inflated map before it is returned;
- a goal whose plan failed (no path flown yet): planned again when the map changed (a voxel
  became occupied or was cleared; rays: at most every ``SHORTCUT_SCANS`` scans), e.g. while
  the vehicle hovers after NO_PATH and scans come in;
- sensed obstacles that block the rest of the path: PATH_BLOCKED, then a replan;
- ``map_update: rays``: voxels cleared since the last plan may open a shorter route: every
  ``SHORTCUT_SCANS`` scans (if any voxel was cleared meanwhile) a plan is made, and flown
  when it is shorter than the rest of the current path by more than ``shortcut_gain``.

The map it plans on (its box, the voxels, the log-odds of ``map_update: rays``) is
``planner_map.PlannerMap``; one plan on a map is the pure ``plan_on_map``; the goal checks are
``goals``. Frame: map (ENU), metres.

For a one-off plan (benchmarks, the NMPC benchmark's paper_obstacles flight) use
``plan_on_cloud(points, start, goal)``: exactly the node's map and plan with its defaults.
"""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from core_pkg import schema
from core_pkg.geometry import errors
from core_pkg.geometry.grid import OccupancyGrid
from core_pkg.geometry.occupancy_map import ObstacleMap
from core_pkg.geometry.clearing_map import ClearingMap
from core_pkg.geometry.segment_check import nearest_segment, path_free
from planner_pkg.cloud_voxels import VoxelBatch
from planner_pkg.connectivity import factor_for
from planner_pkg.goals import finite_point, point_refusal
from planner_pkg.outcome import Code, Outcome, error_code
from planner_pkg.planner import plan
from planner_pkg.planner_map import PlannerMap
from planner_pkg.planner_params import PlannerParameters


SHORTCUT_SCANS = 5     # scans between two shortcut plans or retries (a plan costs ms)


def blind_zone_grid(obstacle_map: ObstacleMap, params: PlannerParameters,
                    start: np.ndarray) -> Optional[OccupancyGrid]:
    """The inflated grid with the sensor's blind zone next to `start` (the vehicle) blocked
    (map_update rays, unknown_space free, known_radius > 0: the never-observed voxels within
    known_radius of it that lie within known_radius of a voxel the sensor returned from), or
    None when that rule does not apply. Not in the check of the remaining path, which would
    replan at every scan as the unseen part of a path comes near."""
    if (isinstance(obstacle_map, ClearingMap) and params.unknown_space == 'free'
            and params.known_radius > 0.0):
        grid = obstacle_map.near_unknown_blocked(start, params.known_radius)
        return None if grid is obstacle_map.inflated() else grid
    return None


def plan_on_map(obstacle_map: ObstacleMap, params: PlannerParameters, start: np.ndarray,
                goal: np.ndarray, algorithm: Optional[str] = None) -> Outcome:
    """One plan from `start` to `goal` [m, map] on `obstacle_map` (inflated by its d_safe) with
    `algorithm` (None: the parameter's), its result checked segment by segment on the map. Pure:
    the map is only read. `start` and `goal` are finite and within max_extent (``goals``).
    The blind zone (``blind_zone_grid``) is a preference: when no path avoids it, the plan is
    made on the inflated grid alone and its message says so."""
    blind = blind_zone_grid(obstacle_map, params, start)
    if blind is not None:
        out = _plan_on_grid(blind, params, start, goal, algorithm)
        if out.ok:
            return out
        fallback = _plan_on_grid(obstacle_map.inflated(), params, start, goal, algorithm)
        if not fallback.ok:
            return fallback
        return Outcome(fallback.code, f'{fallback.message}; through the blind zone within '
                                      f'known_radius {params.known_radius:g} m (no path '
                                      f'avoids it: {out.message})', fallback.waypoints,
                       fallback.result, fallback.grid)
    return _plan_on_grid(obstacle_map.inflated(), params, start, goal, algorithm)


def _plan_on_grid(grid: OccupancyGrid, params: PlannerParameters, start: np.ndarray,
                  goal: np.ndarray, algorithm: Optional[str]) -> Outcome:
    """One plan on the inflated `grid`, checked segment by segment on it."""
    p = params
    algorithm = algorithm or p.algorithm
    hlt = ({'levels': p.levels, 'cluster_size': p.cluster_size}
           if algorithm == 'hlt_star' else {})
    try:
        result = plan(grid, start, goal, algorithm=algorithm, snap_radius=p.snap_radius,
                      time_limit=p.time_limit, component_factor=factor_for(p.d_safe,
                                                                          p.resolution), **hlt)
    except errors.PlanningError as exc:
        inside = bool(grid.contains_points(np.asarray(start)[None])[0])
        return Outcome(error_code(exc, inside), str(exc))
    waypoints = np.asarray(result.waypoints, dtype=float)
    if not path_free(grid, waypoints):
        return Outcome(Code.NO_PATH, 'planned path fails the exact segment check on the '
                                     'current map; not published')
    snapped = [w for w, s in (('start', result.start_snapped),
                              ('goal', result.goal_snapped)) if s]
    text = (f'{len(waypoints)} waypoints, {result.length:.2f} m, '
            f'{1e3 * result.planning_time:.1f} ms, {result.expansions} expansions, '
            f'{result.los_checks} line-of-sight checks')
    if snapped:
        text += ' (snapped ' + ' and '.join(snapped) + ')'
    code = Code.SUCCESS_SNAPPED if snapped else Code.SUCCESS
    return Outcome(code, text, waypoints, result, grid)


class Replanner:
    """The replanning policy of the planner node (module docstring) on a ``PlannerMap``."""

    def __init__(self, params: PlannerParameters = PlannerParameters(),
                 log: Optional[Callable[[str], None]] = None) -> None:
        self.params = params
        self.memory = PlannerMap(params, log or (lambda text: None))
        self.map_received = False                     # a map_cloud (even an empty one) arrived
        self.position: Optional[np.ndarray] = None
        self.goal: Optional[np.ndarray] = None
        self.goal_algorithm: Optional[str] = None      # this goal's algorithm (FlyTo option)
        self.path: Optional[np.ndarray] = None
        self._plan_pending = False
        self._map_dirty = False
        self._waiting_reported = False
        self._scans = 0                  # rays: scans since the last plan (or shortcut check)
        self._cleared = False            # and whether they cleared any voxel
        self._unplanned = False          # the goal's last plan failed and no path is flown

    # --- the map, as the node and the benchmarks read it ------------------------------------
    @property
    def map(self) -> Optional[ObstacleMap]:
        """The dense map being flown (None until a plan or a check needs it)."""
        return self.memory.map

    @property
    def rays(self) -> bool:
        return self.memory.rays

    @property
    def dropped_points(self) -> int:
        return self.memory.dropped_points

    @property
    def ray_cells(self) -> int:
        return self.memory.ray_cells

    @property
    def occupied_voxels(self) -> int:
        return self.memory.occupied_voxels

    @property
    def map_bytes(self) -> int:
        return self.memory.nbytes

    def voxels(self, points: np.ndarray) -> VoxelBatch:
        return self.memory.voxels(points)

    def obstacle_map(self) -> ObstacleMap:
        """The dense map over the current box (built / grown as needed), before inflation."""
        return self.memory.flight_map(self._anchors())

    def inflated(self) -> OccupancyGrid:
        """The inflated grid over the current box (built / grown as needed)."""
        return self.obstacle_map().inflated()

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
            o = finite_point(origin) if origin is not None else None
            if o is not None:
                scan = self.memory.integrate(np.asarray(points, dtype=float).reshape(-1, 3), o,
                                             self._anchors())
                if scan is None:
                    return 0
                became, cleared = scan
                self._map_dirty = self._map_dirty or bool(became)
                self._scans += 1
                self._cleared = self._cleared or cleared
                return became
        return self._add(self.voxels(points), origin)

    def _add(self, batch: VoxelBatch, origin: Optional[np.ndarray]) -> int:
        new, changed = self.memory.add(batch, origin, self._anchors())
        self._map_dirty = self._map_dirty or changed
        return new

    def take_step_inputs(self, clouds: list, position: np.ndarray) -> None:
        """A lockstep step's inputs in the node's order (``core_pkg.lockstep.Step``): every
        cloud ``(stamp, points, origin)`` from its sensor origin, then the position. The
        caller then applies the step's goals (``set_goal``) and calls ``step()``: the planner
        node and the headless runner (campaign_pkg) alike."""
        for _stamp, points, origin in clouds:
            self.add_sensed_points(points, origin)
        self.set_position(position)

    def set_position(self, position: np.ndarray) -> None:
        """The vehicle's position [m, map]: the start of every plan."""
        p = finite_point(position)
        if p is not None:
            self.position = p

    def check_goal(self, goal: np.ndarray) -> Optional[Outcome]:
        """Why `goal` [m, map] would be refused before any plan (an Outcome), or None."""
        return point_refusal(goal, self.params.max_extent)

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
        """One plan from `start` to `goal` [m, map] on the current map (compute_path_to_pose).
        Pure: the goal, the path, the map box being flown and the log-odds stay as they are (a
        box the query needs beyond the flight's is built for it alone)."""
        refused = point_refusal(start, np.inf, 'start') or self.check_goal(goal)
        if refused is not None:
            return refused
        if not (self.map_received or self.params.plan_without_map):
            return Outcome(Code.WAITING_FOR_MAP, 'no map_cloud yet (plan_without_map: false)')
        return self._plan_from(finite_point(start), finite_point(goal), algorithm,
                               self.memory.query_map)

    def set_params(self, params: PlannerParameters) -> None:
        """Apply new parameter values; d_safe, algorithm and the map limits replan an active
        goal at the next step (d_safe re-inflates the map)."""
        old, self.params = self.params, params
        self.memory.set_params(params)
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
        if (self._unplanned and (self._map_dirty or self._cleared)
                and self._scans >= (SHORTCUT_SCANS if self.rays else 0)):
            self._map_dirty = False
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

    def _anchors(self) -> np.ndarray:
        return np.array([a for a in (self.position, self.goal) if a is not None]).reshape(-1, 3)

    def _remaining_path_free(self) -> bool:
        """The path from the point nearest the vehicle on is free on the current map (a map
        that cannot be built counts as blocked: the replan reports why)."""
        path = self.path
        if self.position is not None and len(path) > 1:
            k, foot = nearest_segment(self.position, path)
            path = np.vstack([foot, path[k + 1:]])
        try:
            return self.obstacle_map().path_free(path)
        except errors.PlanningError:
            return False

    def _plan(self) -> Outcome:
        """Plan the flight's goal from the position on the flight's map; a path found is flown."""
        out = self._plan_from(self.position, self.goal, self.goal_algorithm,
                              self.memory.flight_map)
        if out.waypoints is not None:
            self.path = out.waypoints
        self._scans, self._cleared = 0, False
        self._unplanned = self.path is None
        return out

    def _plan_from(self, start: np.ndarray, goal: np.ndarray, algorithm: Optional[str],
                   map_for: Callable[[np.ndarray], ObstacleMap]) -> Outcome:
        """A start beyond max_extent is refused before the map (whose box it would break) is
        built by `map_for` (the flight's or a query's) over start and goal."""
        refused = point_refusal(start, self.params.max_extent, 'start', Code.START_INVALID)
        if refused is not None:
            return refused
        try:
            obstacle_map = map_for(np.stack([start, goal]))
        except errors.PlanningError as exc:
            return Outcome(Code.GOAL_INVALID, str(exc))
        return plan_on_map(obstacle_map, self.params, start, goal, algorithm)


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

