"""Planner façade: metric start/goal in, collision-free metric waypoints out.

``plan(grid, start_m, goal_m, algorithm='hlt_star' | 'lazy_theta_star' | 'a_star', ...)``

Frames and units: ``start_m``/``goal_m`` and the returned waypoints are metres in the
grid's frame (map/ENU).  Planning happens on ``grid.blocked`` exactly as given: inflate
first (``grid.inflate(d_safe)``, once per map update) or pass ``d_safe`` here, which
inflates once and caches the inflated grid on ``grid``.

Checks, in this order, each with its own error (all subclass ``PlanningError``):
``InvalidInputError`` (not 3 finite numbers, unknown algorithm, bad parameter),
``EmptyMapError`` (grid without cells, or with every cell blocked),
``OutOfBoundsError`` (point outside the grid's closed box),
``StartOccupiedError`` / ``GoalOccupiedError`` (the point's cell is blocked on the
inflated grid and no free cell lies within ``snap_radius`` m; with ``snap_radius > 0``
the nearest free cell centre within that radius is used instead and ``start_snapped`` /
``goal_snapped`` are set in the result), ``NoPathError`` (also at once, before searching,
when a flood fill shows an endpoint walled in), ``PlanningTimeoutError``.

Exact endpoints (choice): the searches run between cell centres.  The returned path
begins at the exact requested start point when the segment from it to the second
waypoint is free (then it replaces the start cell centre); otherwise the start cell
centre is kept and the exact point is prepended if the short hop to that centre is free.
Same for the goal.  ``start_exact``/``goal_exact`` report which happened; a snapped
endpoint is never exact.  These endpoint segments are checked with the conservative
arbitrary-point test ``segment_check.segment_free``; all others with the exact cell-centre test.
"""
import math
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from planner_pkg.a_star import a_star
from planner_pkg.connectivity import DEFAULT_BUDGET, separated
from core_pkg.geometry.errors import (
    EmptyMapError, GoalOccupiedError, InvalidInputError, NoPathError,
    OutOfBoundsError, PlanningTimeoutError, StartOccupiedError)
from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.hierarchy import get_hierarchy
from planner_pkg.hlt_star import HLTParams, get_fine_grid, hlt_star
from planner_pkg.lazy_theta_star import lazy_theta_star
from planner_pkg.line_of_sight import visible
from core_pkg.geometry.segment_check import segment_free

ALGORITHMS = ('hlt_star', 'lazy_theta_star', 'a_star')


@dataclass
class PlanResult:
    """A planned path and how it was obtained.

    ``waypoints`` (N, 3) m, map frame, start first, goal last; ``cells`` (M, 3) the grid
    cells of the searched path (cell centres of all waypoints except exact endpoints);
    ``length`` m; ``planning_time`` s (wall clock of the whole call, excluding one-time
    per-map preprocessing which is reported in ``stats['preprocess_time']``).
    """
    waypoints: np.ndarray
    length: float
    algorithm: str
    cells: np.ndarray
    expansions: int = 0
    los_checks: int = 0
    planning_time: float = 0.0
    levels_used: list = field(default_factory=list)
    start_snapped: bool = False
    goal_snapped: bool = False
    start_exact: bool = False
    goal_exact: bool = False
    stats: dict = field(default_factory=dict)


def _as_point(p, name):
    try:
        a = np.asarray(p, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as e:
        raise InvalidInputError(f'{name} must be 3 numbers, got {p!r}') from e
    if a.shape != (3,):
        raise InvalidInputError(f'{name} must be 3 numbers, got shape {a.shape}')
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f'{name} must be finite, got {a.tolist()}')
    return a


def nearest_free_cell(grid: OccupancyGrid, point_m: np.ndarray,
                      radius_m: float) -> Optional[tuple]:
    """Free cell (tuple) whose centre is nearest to ``point_m`` within ``radius_m`` m, or None."""
    res = grid.resolution
    c = grid.world_to_cell(point_m[None])[0]
    r = int(math.ceil(radius_m / res)) + 1
    lo = np.maximum(c - r, 0)
    hi = np.minimum(c + r + 1, np.array(grid.shape))
    if np.any(hi <= lo):
        return None
    sub = grid.blocked[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
    free = np.argwhere(~sub) + lo
    if len(free) == 0:
        return None
    d = np.linalg.norm(grid.cell_to_world(free) - point_m, axis=1)
    i = int(np.argmin(d))
    if d[i] > radius_m + 1e-9:
        return None
    return tuple(int(v) for v in free[i])


def _endpoint_cell(grid, p, radius, occupied_error, name):
    cell = tuple(int(v) for v in grid.world_to_cell(p[None])[0])
    if not grid.blocked[cell]:
        return cell, False
    if radius > 0:
        snapped = nearest_free_cell(grid, p, radius)
        if snapped is not None:
            return snapped, True
    raise occupied_error(f'{name} {p.tolist()} m lies in blocked cell {cell} (inflated grid)'
                         + (f' and no free cell within {radius} m' if radius > 0 else ''))


def _compress_collinear(cells):
    """Drop interior cells of straight runs (A* paths move one cell at a time)."""
    if len(cells) <= 2:
        return cells
    out = [cells[0]]
    for prev, cur, nxt in zip(cells, cells[1:], cells[2:]):
        d1 = (cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2])
        d2 = (nxt[0] - cur[0], nxt[1] - cur[1], nxt[2] - cur[2])
        if d1 != d2:
            out.append(cur)
    out.append(cells[-1])
    return out


def _raise_walled(s, g, side):
    if side is not None:
        raise NoPathError(f'no collision-free path from cell {s} to cell {g}: the {side} '
                          'lies in a closed pocket of free space (flood fill)')


def _search(grid, algorithm, s, g, time_limit, params, walled=None):
    """Run one algorithm between free cells s, g; returns (cells, SearchResult).  HLT* asks
    ``walled()`` (the enclosure proof) only if no abstraction level found a route."""
    fine = get_fine_grid(grid)
    if algorithm == 'hlt_star':
        hp = HLTParams()
        unknown = set(params) - set(hp.__dict__)
        if unknown:
            raise InvalidInputError(f'unknown hlt_star parameters: {sorted(unknown)}')
        r = hlt_star(grid, s, g, HLTParams(**{**hp.__dict__, **params}), time_limit=time_limit,
                     walled=walled)
        return r.path, r
    if algorithm == 'lazy_theta_star':
        unknown = set(params) - {'heuristic_weight'}
        if unknown:
            raise InvalidInputError(f'unknown lazy_theta_star parameters: {sorted(unknown)}')
        r = lazy_theta_star(fine, fine.node(s), fine.node(g), time_limit=time_limit, **params)
    else:
        if params:
            raise InvalidInputError(f'a_star takes no parameters, got {sorted(params)}')
        r = a_star(fine, fine.node(s), fine.node(g), time_limit=time_limit)
    cells = None if r.path is None else [fine.cell(n) for n in r.path]
    if algorithm == 'a_star' and cells is not None:
        cells = _compress_collinear(cells)
    return cells, r


def plan(grid: OccupancyGrid, start_m: np.ndarray, goal_m: np.ndarray,
         algorithm: str = 'hlt_star', *, d_safe: float = 0.0, snap_radius: float = 0.0,
         time_limit: Optional[float] = None, verify: bool = True,
         component_budget: int = DEFAULT_BUDGET, component_factor: int = 2,
         **params) -> PlanResult:
    """Plan a collision-free path on ``grid`` (see the module docstring). Returns PlanResult.

    ``component_budget`` bounds the flood fill (``connectivity.separated``, on the grid
    coarsened by ``component_factor``) that reports an endpoint walled in by obstacles as
    ``NoPathError`` before searching (HLT*: only if none of its levels found a route, since a
    route proves the endpoints connected); 0 = no such check.

    ``params`` go to the algorithm: HLT* takes the fields of ``HLTParams``; Lazy Theta*
    takes ``heuristic_weight``; A* none.  ``verify`` re-checks every returned segment.
    """
    t0 = time.perf_counter()
    if algorithm not in ALGORITHMS:
        raise InvalidInputError(f'unknown algorithm {algorithm!r}; choose one of {ALGORITHMS}')
    start = _as_point(start_m, 'start')
    goal = _as_point(goal_m, 'goal')
    for name, v in (('d_safe', d_safe), ('snap_radius', snap_radius)):
        if not np.isfinite(v) or v < 0:
            raise InvalidInputError(f'{name} must be finite and >= 0, got {v}')
    if time_limit is not None and not (time_limit > 0):
        raise InvalidInputError(f'time_limit must be > 0 s, got {time_limit}')
    if grid is None or getattr(grid, 'blocked', None) is None or grid.blocked.size == 0:
        raise EmptyMapError('no grid / grid without cells')
    pre = 0.0
    if d_safe > 0:
        key = ('inflated', float(d_safe))
        if key not in grid.cache:
            tp = time.perf_counter()
            grid.cache[key] = grid.inflate(d_safe)
            pre += time.perf_counter() - tp
        grid = grid.cache[key]
    if 'all_blocked' not in grid.cache:  # O(cells): once per grid
        grid.cache['all_blocked'] = bool(grid.blocked.all())
    if grid.cache['all_blocked']:
        raise EmptyMapError('every cell of the grid is blocked')
    for name, p in (('start', start), ('goal', goal)):
        if not grid.contains_points(p):
            raise OutOfBoundsError(f'{name} {p.tolist()} m is outside the grid box '
                                   f'{grid.bounds_min.tolist()} .. {grid.bounds_max.tolist()}')
    s, s_snap = _endpoint_cell(grid, start, snap_radius, StartOccupiedError, 'start')
    g, g_snap = _endpoint_cell(grid, goal, snap_radius, GoalOccupiedError, 'goal')

    # one-time per-map structures (timed separately so the benchmark reports both); HLT*
    # levels are built on first use, inside the search: their build time is moved too
    tp = time.perf_counter()
    fine = get_fine_grid(grid)
    hier = None
    if algorithm == 'hlt_star':
        hp = {**HLTParams().__dict__, **params}
        hier = get_hierarchy(grid, hp['cluster_size'], hp['levels'])
    built_before = 0.0 if hier is None else hier.build_time
    pre += time.perf_counter() - tp

    def walled():
        return separated(grid, s, g, component_budget, component_factor)

    if (component_budget > 0 and algorithm != 'hlt_star' and s != g
            and not visible(fine, fine.node(s), fine.node(g))):
        _raise_walled(s, g, walled())
    t_search = time.perf_counter()

    if s == g:
        cells, r = [s, g], None
    else:
        remaining = None if time_limit is None else max(1e-3, time_limit - (t_search - t0 - pre))
        cells, r = _search(grid, algorithm, s, g, remaining, params,
                           walled if component_budget > 0 else None)
        if cells is None:
            _raise_walled(s, g, r.extra.get('walled'))
            if r.status == 'timeout':
                raise PlanningTimeoutError(f'{algorithm} exceeded {time_limit} s')
            raise NoPathError(f'no collision-free path from cell {s} to cell {g}')

    # metric waypoints, with exact endpoints where the end segments stay free
    centres = grid.cell_to_world(np.array(cells, dtype=np.float64))
    pts = [c for c in centres]
    start_exact = goal_exact = False
    if not s_snap and np.array_equal(start, centres[0]):
        start_exact = True  # requested exactly at a cell centre: nothing to check
    elif not s_snap:
        nxt = centres[1] if len(cells) > 1 else goal
        if segment_free(grid, start, nxt):
            pts[0] = start.copy()
            start_exact = True
        elif segment_free(grid, start, centres[0]):
            pts.insert(0, start.copy())
            start_exact = True
    if not g_snap and np.array_equal(goal, centres[-1]):
        goal_exact = True
    elif not g_snap:
        prv = pts[-2] if len(pts) > 1 else start
        if segment_free(grid, prv, goal):
            pts[-1] = goal.copy()
            goal_exact = True
        elif segment_free(grid, centres[-1], goal):
            pts.append(goal.copy())
            goal_exact = True
    waypoints = np.array(pts)
    if verify:
        _verify(fine, cells, waypoints, grid)
    t_end = time.perf_counter()
    built = 0.0 if hier is None else hier.build_time - built_before
    pre += built
    stats = {'preprocess_time': pre, 'search_time': t_end - t_search - built,
             'status': 'found' if r is None else r.status}
    if r is not None:
        stats.update(r.extra)
    return PlanResult(
        waypoints=waypoints,
        length=float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum()),
        algorithm=algorithm,
        cells=np.array(cells, dtype=np.int64),
        expansions=0 if r is None else r.expansions,
        los_checks=0 if r is None else r.los_checks,
        planning_time=t_end - t0 - pre,
        levels_used=[] if r is None else list(r.extra.get('levels_used', [0])),
        start_snapped=s_snap, goal_snapped=g_snap,
        start_exact=start_exact, goal_exact=goal_exact, stats=stats)


def _verify(fine, cells, waypoints, grid):
    """Re-check the returned geometry; raises AssertionError on a planner bug."""
    for a, b in zip(cells, cells[1:]):
        if not visible(fine, fine.node(a), fine.node(b)):
            raise AssertionError(f'planner bug: segment {a} -> {b} is not collision-free')
    for a, b in {(0, 1), (len(waypoints) - 2, len(waypoints) - 1)}:  # arbitrary-point segments
        if a >= 0 and not segment_free(grid, waypoints[a], waypoints[b]):
            raise AssertionError(f'planner bug: end segment {waypoints[a]} -> {waypoints[b]} '
                                 'is not free')
