"""HLT*: hierarchical Lazy Theta* -- near-optimal any-angle paths on a 3D voxel grid, fast.

What each level holds (see ``hierarchy``)
-----------------------------------------
Level 0 is the inflated fine grid.  Level l >= 1 has spacing K_l = cluster_size**l fine
cells: its cells are K_l-blocks, each represented by one lattice point (the block's
minimum-corner fine cell).  A lattice point is free iff its fine cell is free; a
26-neighbour lattice move is allowed iff the *fine* segment between the two lattice
points has exact line of sight (precomputed per level).  Every level is therefore a
sparse, already collision-checked sub-graph of the fine any-angle graph: a path found
at any level is a valid fine path, so refinement never has to repair anything.

Query (start s, goal g: fine cells)
-----------------------------------
1. If s sees g on the fine grid, the straight segment is returned (optimal).
2. Coarse search: Lazy Theta* on the coarsest usable level (s and g are virtual nodes
   linked to the lattice points of their lattice cube that they see; an endpoint in a
   nook that sees none is first joined to the nearest lattice point by a short fine
   Dijkstra).  A level is usable if the s-g distance spans at least
   ``min_cells_per_path`` of its cells and its lattice is well connected
   (``min_connectivity``: dense clutter makes a lattice lossy).  Each level gets an
   expansion budget proportional to the s-g distance in its cells; if it finds nothing
   within it (a passage narrower than its lattice), the next finer level is searched,
   ending with flat (weighted) Lazy Theta* on the fine grid, unbounded -- which keeps
   HLT* complete.  Before that unbounded search (and only then: a route found on any level
   proves the endpoints connected) the caller's enclosure proof runs (``walled``, the
   bounded flood fill of ``connectivity``), so a walled-in endpoint fails at once.  If
   the route found is a long detour (cost > ``detour_ratio`` x the straight line), a
   budgeted flat search checks for a passage every lattice missed
   (lattices of all spacings can miss the same one-voxel gap) and the shorter route wins.
3. Optional refinement (``refine_levels``, off by default): Lazy Theta* again on finer
   levels (0 = fine grid), restricted to a corridor -- the coarser cells the current
   path passes through, dilated by ``corridor_radius``.  A refinement that fails or is
   longer is discarded (the current path is valid), so no widening is needed.  Off by
   default: on the benchmark maps it shortens paths very little for much more time
   (planner_pkg/README.md).
4. Smoothing on the fine grid: ``prune`` (line-of-sight shortcuts over the waypoints,
   removes redundant ones), then ``tauten`` (moves every bend onto the obstacle it wraps:
   bisection towards the chord, then a 26-direction pattern search), accepting only
   changes whose new segments pass exact line of sight.

Guarantees
----------
- Every returned segment passes exact (supercover, no corner cutting) line of sight on
  the inflated fine grid: each is a lattice move (checked when the level was built), a
  lazily assumed parent edge (checked before it is used), a fine 26-neighbour move of an
  escape or flat search (allowed only without corner cutting, which is the same test),
  or a smoothing change (checked before it is applied).
- Complete: if s and g are connected on the 26-neighbour fine grid, a path is returned
  (subject to the caller's time limit); otherwise the result has status 'no_path'.
- Near-optimal, not optimal: the route is chosen at a coarse level, and bends are placed
  on fine cell centres by local smoothing.  Measured: benchmarks/benchmark_planners.py.
"""
from __future__ import annotations

from typing import Callable, Optional
import math
import time
from dataclasses import dataclass

import numpy as np

from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.hierarchy import get_hierarchy
from planner_pkg.lattice_search import escape_to_lattice, lattice_lazy_theta_star
from planner_pkg.lazy_theta_star import lazy_theta_star
from planner_pkg.line_of_sight import supercover
from planner_pkg.path_smoothing import FineLOS, path_length, prune, tauten
from planner_pkg.search_common import SearchResult
from planner_pkg.search_grid import SearchGrid


@dataclass
class HLTParams:
    """Tuning of HLT*; defaults chosen on the Warframe benchmark (see benchmarks/)."""
    levels: int = 3               # abstraction levels above the fine grid
    cluster_size: int = 2         # level l spacing = cluster_size**l fine cells
    top_weight: float = 1.15      # heuristic weight of the coarse searches (1 = plain LT*)
    min_cells_per_path: float = 12.0  # use a level only if dist(s, g) >= this many of its cells
    min_connectivity: float = 0.5  # ... and if >= this fraction of its lattice moves is allowed
    budget_factor: float = 100.0  # expansion budget of a level: factor * dist / spacing ...
    min_budget: int = 300         # ... but at least this; beyond it the next finer level is tried
    detour_ratio: float = 1.15    # cost > this x straight line: one budgeted flat search too
    max_flat_budget: int = 20000  # expansion cap of such an extra flat (level-0) search
    flat_weight: float = 1.3      # heuristic weight of the flat (level-0) search
    refine_levels: tuple = ()     # levels for corridor refinement, e.g. (1,) or (1, 0); () = none
    corridor_radius: int = 1      # dilation of the corridor, in cells of the coarser level
    refine_weight: float = 1.3    # heuristic weight of the corridor searches
    smooth: bool = True           # prune + tauten on the fine grid
    tauten_passes: int = 3        # sweeps over the bends (stops early when nothing moves)
    tauten_steps: tuple = (2, 1)  # pattern-search step sizes, fine cells
    tauten_tries: int = 8         # candidate moves tested per pattern-search step


_KEY = 1 << 20  # corridor cells are stored as ints (x * _KEY + y) * _KEY + z (coords < 2**20)


def _corridor(path, size, radius):
    """Cells (fine // size) touched by the path's segments, dilated by ``radius`` cells.

    Returned as a set of int keys (see ``_KEY``): cheaper to build and probe than tuples.
    """
    cells = np.concatenate([supercover([v // size for v in a], [v // size for v in b])
                            for a, b in zip(path, path[1:])])
    keys = (cells[:, 0] * _KEY + cells[:, 1]) * _KEY + cells[:, 2]
    if radius > 0:
        r = np.arange(-radius, radius + 1)
        offs = ((r[:, None, None] * _KEY + r[None, :, None]) * _KEY + r[None, None, :]).ravel()
        keys = (np.unique(keys)[:, None] + offs[None, :]).ravel()
    return set(np.unique(keys).tolist())


def _corridor_cells(cset):
    k = np.fromiter(cset, dtype=np.int64, count=len(cset))
    x, r = np.divmod(k, _KEY * _KEY)
    y, z = np.divmod(r, _KEY)
    return np.stack([x, y, z], axis=1)


def _corridor_subgrid(blocked, cset, size):
    """Fine SearchGrid over the corridor's bounding box, cells outside the corridor blocked."""
    c = _corridor_cells(cset)
    lo = np.maximum(c.min(0), 0)
    hi = c.max(0) + 1
    m = np.zeros(hi - lo, dtype=bool)
    cc = c - lo
    ok = np.all(cc >= 0, axis=1)
    m[tuple(cc[ok].T)] = True
    flo = lo * size
    fhi = np.minimum(hi * size, blocked.shape)
    up = m.repeat(size, 0).repeat(size, 1).repeat(size, 2)
    up = up[:fhi[0] - flo[0], :fhi[1] - flo[1], :fhi[2] - flo[2]]
    sub = blocked[flo[0]:fhi[0], flo[1]:fhi[1], flo[2]:fhi[2]] | ~up
    return SearchGrid(sub, offset=tuple(int(v) for v in flo))


def _lattice_route(level, fine, start, goal, weight, time_limit, budget):
    """Lattice Lazy Theta*; an endpoint in a nook (seeing no lattice point around it) is
    first connected by a short fine Dijkstra to the nearest lattice point (an "escape")."""
    s, g = start, goal
    head, tail = [], []
    for _ in range(3):  # at most one escape per endpoint
        r = lattice_lazy_theta_star(level, fine, s, g, weight=weight, time_limit=time_limit,
                                    max_expansions=budget)
        side = r.extra.get('unlinked')
        if side is None:
            break
        esc = escape_to_lattice(level, fine, s if side == 'start' else g)
        if esc is None:
            break
        if side == 'start':
            head, s = esc[:-1], esc[-1]
        else:
            tail, g = esc[::-1][1:], esc[-1]
    if r.path is None:
        return r, None
    path = head + r.path + tail
    r.cost = path_length(path)
    return r, path


def get_fine_grid(grid: OccupancyGrid) -> SearchGrid:
    """Padded fine SearchGrid of an OccupancyGrid's blocked mask (cached on the grid)."""
    sg = grid.cache.get('search_grid')
    if sg is None:
        sg = SearchGrid(grid.blocked)
        grid.cache['search_grid'] = sg
    return sg


def hlt_star(grid: OccupancyGrid, start: tuple, goal: tuple, params: Optional[HLTParams] = None,
             time_limit: Optional[float] = None,
             walled: Optional[Callable[[], Optional[str]]] = None, **overrides) -> SearchResult:
    """HLT* from fine cell ``start`` to ``goal`` (int 3-tuples) on an OccupancyGrid.

    Returns a SearchResult: ``path`` = fine cells (start, turning points, goal), ``cost``
    in cells, ``extra`` = {'top_level': level of the route (0 = flat search),
    'levels_used': that level then the refinement levels that improved it, 'flat_search':
    whether flat Lazy Theta* ran, 'coarse_expansions', 'cost_before_smoothing', and the
    phase times 't_coarse', 't_refine', 't_smooth' (s)}.

    ``walled()`` (optional) is asked only before the unbounded flat search, i.e. when no
    level found a route: it returns 'start' / 'goal' when that endpoint is provably walled
    in (then status 'no_path', ``extra['walled']``) or None.  A route found on any level
    proves the endpoints connected, so the enclosure proof is not paid for on those queries.
    """
    p = params or HLTParams()
    if overrides:
        p = HLTParams(**{**p.__dict__, **overrides})
    t_end = None if time_limit is None else time.perf_counter() + time_limit
    fine = get_fine_grid(grid)
    h = get_hierarchy(grid, p.cluster_size, p.levels)
    los = FineLOS(fine)
    start = tuple(int(v) for v in start)
    goal = tuple(int(v) for v in goal)
    expansions = 0
    los_checks = 0
    extra = {'top_level': 0, 'levels_used': [], 'flat_search': False}

    def remaining():
        return None if t_end is None else max(0.0, t_end - time.perf_counter())

    if los.visible(start, goal):
        path = [start, goal]
        return SearchResult(path, path_length(path), 'found', 0, los.checks, extra)

    # 2. coarse search, falling back to finer levels
    t_phase = time.perf_counter()
    dist = math.dist(start, goal)
    path = None
    top = 0
    cost = math.inf
    levels = [lvl for lvl in range(p.levels, 0, -1)
              if h.spacing(lvl) * p.min_cells_per_path <= dist] + [0]
    i = 0
    while i < len(levels):
        lvl = levels[i]
        if lvl > 0 and h.level(lvl).connectivity < p.min_connectivity:
            i += 1
            continue
        # budget: a coarse level that floods (its lattice misses a passage) gives way to the
        # next finer one; the flat search is unbounded only if nothing was found yet
        budget = max(p.min_budget, int(p.budget_factor * dist / h.spacing(lvl)))
        if lvl > 0:
            r, new_path = _lattice_route(h.level(lvl), fine, start, goal, p.top_weight,
                                         remaining(), budget)
        else:
            extra['flat_search'] = True
            if path is not None:          # the passage check of a detour
                cap = min(budget, p.max_flat_budget)
            else:                         # the only search left: unbounded, unless a proof
                cap = budget if walled is not None else None   # may make it unnecessary
            r = lazy_theta_star(fine, fine.node(start), fine.node(goal), time_limit=remaining(),
                                heuristic_weight=p.flat_weight, max_expansions=cap)
            if path is None and r.path is None and walled is not None:
                # nothing found within the budget: prove the endpoint walled in (a bounded
                # flood fill; it also names the side of an exhausted search) before the
                # unbounded search that would run to the time limit
                side = walled()
                if side is not None:
                    extra['walled'] = side
                    return SearchResult(status='no_path', expansions=expansions + r.expansions,
                                        los_checks=los_checks + los.checks, extra=extra)
                if r.status == 'capped':
                    expansions += r.expansions
                    los_checks += r.los_checks
                    r = lazy_theta_star(fine, fine.node(start), fine.node(goal),
                                        time_limit=remaining(), heuristic_weight=p.flat_weight)
            new_path = None if r.path is None else [fine.cell(n) for n in r.path]
        expansions += r.expansions
        los_checks += r.los_checks
        if r.status == 'timeout':
            if path is not None:
                break
            return SearchResult(status='timeout', expansions=expansions,
                                los_checks=los_checks + los.checks, extra=extra)
        if new_path is not None and r.cost < cost:
            path, top, cost = new_path, lvl, r.cost
        i += 1
        if path is None:
            continue  # nothing yet: next finer level
        if cost <= p.detour_ratio * dist or lvl == 0:
            break
        # A long detour relative to the straight line hints at a passage the lattice
        # missed.  Lattices of all spacings can miss the same one-voxel gap, so the check
        # is one budgeted flat search (the last entry of ``levels``), not the next level.
        i = len(levels) - 1
    if path is None:
        return SearchResult(status='no_path', expansions=expansions,
                            los_checks=los_checks + los.checks,
                            extra=extra)
    extra['top_level'] = top
    extra['levels_used'].append(top)
    extra['coarse_expansions'] = expansions
    now = time.perf_counter()
    extra['t_coarse'], t_phase = now - t_phase, now

    # 3. optional corridor refinement (each level's path is valid: keep the best)
    cost = path_length(path)
    cur = top
    for lvl in [lv for lv in sorted(set(p.refine_levels), reverse=True) if lv < top]:
        if lvl > 0 and h.level(lvl).connectivity < p.min_connectivity:
            continue
        size = h.spacing(cur)
        cset = _corridor(path, size, p.corridor_radius)
        if lvl > 0:
            r = lattice_lazy_theta_star(h.level(lvl), fine, start, goal, corridor=(cset, size),
                                        weight=p.refine_weight, time_limit=remaining())
            new_path = r.path
        else:
            sub = _corridor_subgrid(grid.blocked, cset, size)
            r = lazy_theta_star(sub, sub.node(start), sub.node(goal), time_limit=remaining(),
                                heuristic_weight=p.refine_weight)
            new_path = None if r.path is None else [sub.cell(n) for n in r.path]
        expansions += r.expansions
        los_checks += r.los_checks
        if r.status == 'timeout':
            break
        if new_path is not None and r.cost <= cost + 1e-9:
            path, cost, cur = new_path, r.cost, lvl
            extra['levels_used'].append(lvl)

    now = time.perf_counter()
    extra['t_refine'], t_phase = now - t_phase, now
    extra['cost_before_smoothing'] = cost

    # 4. smoothing on the fine grid
    if p.smooth:
        path = prune(los, path)
        path = tauten(los, path, passes=p.tauten_passes, steps=tuple(p.tauten_steps),
                      max_tries=p.tauten_tries)
    extra['t_smooth'] = time.perf_counter() - t_phase
    return SearchResult(path, path_length(path), 'found', expansions, los_checks + los.checks,
                        extra)
