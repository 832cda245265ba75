"""Flat Lazy Theta* (Nash, Koenig & Tovey, AAAI 2010) on a 26-neighbour voxel grid.

Theta* lets a node take any *visible* ancestor as parent (any-angle paths).  The lazy
variant assumes, when generating neighbour n of expanded node s, that n sees parent(s)
("path 2": g = g(parent(s)) + |parent(s) n|), and verifies that assumption only when n
is expanded (SetVertex).  If the line of sight fails, n falls back to the best already
expanded neighbour ("path 1": g = min g(m) + c(m, n)).  So there is one line-of-sight
check per expansion instead of one per generated neighbour -- the point on 26-neighbour
grids.

Grid moves obey the no-corner-cutting rule, and line of sight is the exact supercover
test of ``line_of_sight`` (which makes the two rules identical for neighbours), so every
parent edge of the returned path is collision-free.  Costs and the heuristic are
Euclidean (cells); the heuristic is consistent for any-angle paths.

Two implementations of the same search: the compiled kernel ``_lts.c`` (extension
``planner_pkg._lts``, built with the line-of-sight kernel; about 100x faster per expansion)
and the pure-Python reference below, which runs when the kernel is not built or
``PLANNER_PKG_PURE_PYTHON=1`` is set.  Both return the same path, cost and counts (the same
heap order, moves and float arithmetic; ``test/test_lazy_theta_star_kernel.py``).
"""
from __future__ import annotations

from typing import Optional
import heapq
import math
import time
from itertools import compress

from planner_pkg.line_of_sight import BACKEND, make_visible_fn
from planner_pkg.search_common import SearchResult, reconstruct
from planner_pkg.search_grid import SearchGrid, allowed

_search_c = None
if BACKEND == 'c':  # the compiled kernels are used together (see line_of_sight)
    try:
        from planner_pkg._lts import search as _search_c
    except ImportError:  # built without it
        pass


def lazy_theta_star(grid: SearchGrid, start: int, goal: int, time_limit: Optional[float] = None,
                    heuristic_weight: float = 1.0,
                    max_expansions: Optional[int] = None) -> SearchResult:
    """Lazy Theta* on a SearchGrid from flat node ``start`` to ``goal``; returns a SearchResult.

    ``path`` holds only the turning points (each consecutive pair has line of sight).
    ``heuristic_weight`` > 1 trades path length for fewer expansions (1.0 = the paper).
    ``max_expansions``: give up (status 'capped') after that many expansions.
    """
    if _search_c is not None:
        status, path, cost, expansions, los_checks = _search_c(
            grid.blk, grid.sx, grid.sy, grid.moves, start, goal, float(heuristic_weight),
            -1 if max_expansions is None else int(max_expansions),
            -1.0 if time_limit is None else max(0.0, float(time_limit)))
        return SearchResult(path, cost, status, expansions, los_checks)
    return _lazy_theta_star_python(grid, start, goal, time_limit, heuristic_weight,
                                   max_expansions)


def _lazy_theta_star_python(grid: SearchGrid, start: int, goal: int,
                            time_limit: Optional[float] = None, heuristic_weight: float = 1.0,
                            max_expansions: Optional[int] = None) -> SearchResult:
    """The pure-Python reference of ``lazy_theta_star`` (same arguments, same result)."""
    blk = grid.blk
    visible = make_visible_fn(grid)
    offs = grid.offsets
    moves = grid.moves
    sx = grid.sx
    sy = grid.sy
    if blk[start] or blk[goal]:
        return SearchResult()
    gx, r = divmod(goal, sx)
    gy, gz = divmod(r, sy)
    w = float(heuristic_weight)
    cap = float('inf')
    if max_expansions is not None:
        cap = max_expansions
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    heappush = heapq.heappush
    heappop = heapq.heappop
    sqrt = math.sqrt
    inf = math.inf
    g = {start: 0.0}
    parent = {start: start}
    closed = set()
    x, r = divmod(start, sx)
    y, z = divmod(r, sy)
    heap = [(w * sqrt((x - gx) ** 2 + (y - gy) ** 2 + (z - gz) ** 2), 0.0, start)]
    expansions = 0
    los_checks = 0
    while heap:
        _, _, s = heappop(heap)
        if s in closed:
            continue
        x, r = divmod(s, sx)
        y, z = divmod(r, sy)
        ok = allowed(blk, s, offs)
        p = parent[s]
        if p != s:
            # SetVertex: verify the lazily assumed parent
            px, r = divmod(p, sx)
            py, pz = divmod(r, sy)
            los_checks += 1
            vis = visible(x, y, z, px, py, pz)  # walk from s: blockers tend to be near it
            if not vis:
                best = inf
                for o, c, _dx, _dy, _dz in compress(moves, ok):
                    n = s + o
                    if n in closed:
                        v = g[n] + c
                        if v < best:
                            best = v
                            p = n
                g[s] = best
                parent[s] = p
        if s == goal:
            return SearchResult(reconstruct(parent, start, goal), g[goal], 'found',
                                expansions, los_checks)
        closed.add(s)
        expansions += 1
        if expansions > cap:
            return SearchResult(status='capped', expansions=expansions, los_checks=los_checks)
        if deadline is not None and not expansions & 1023 and time.perf_counter() > deadline:
            return SearchResult(status='timeout', expansions=expansions, los_checks=los_checks)
        # path 2 from parent(s) for every neighbour (lazy: no line of sight yet)
        if p == s:
            px, py, pz = x, y, z
        else:
            px, r = divmod(p, sx)
            py, pz = divmod(r, sy)
        gp = g[p]
        pget = parent.get
        for o, c, dx, dy, dz in compress(moves, ok):
            n = s + o
            if pget(n) == p or n in closed:
                continue  # same parent: same g already (common in open space)
            nx = x + dx
            ny = y + dy
            nz = z + dz
            ng = gp + sqrt((nx - px) ** 2 + (ny - py) ** 2 + (nz - pz) ** 2)
            if ng < g.get(n, inf):
                g[n] = ng
                parent[n] = p
                heappush(heap, (ng + w * sqrt((nx - gx) ** 2 + (ny - gy) ** 2 + (nz - gz) ** 2),
                                -ng, n))
    return SearchResult(expansions=expansions, los_checks=los_checks)
