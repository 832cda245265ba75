"""Flat 26-neighbour A* without corner cutting -- the optimality reference.

Moves cost 1, sqrt(2), sqrt(3) (cells); a diagonal move is allowed only if every cell of
the 2x2 (2D diagonal) or 2x2x2 (3D diagonal) block it sweeps is free, the rule of the
Moving AI / Warframe benchmark, so the returned cost equals the scenario ``length``.
The octile-3D heuristic is the exact obstacle-free cost, hence consistent: the first
expansion of the goal is optimal.  Ties on f go to the node with the larger g (smaller
h), which keeps the search close to the goal direction in open space.
"""
from __future__ import annotations

from typing import Optional
import heapq
import math
import time
from itertools import compress

from planner_pkg.search_common import SearchResult, reconstruct
from planner_pkg.search_grid import SQRT2, SQRT3, SearchGrid, allowed

_C2 = SQRT2 - 1.0
_C3 = SQRT3 - SQRT2


def octile(dx: int, dy: int, dz: int) -> float:
    """Obstacle-free 26-neighbour distance (cells) for an offset (|dx|, |dy|, |dz|)."""
    a, b, c = sorted((abs(dx), abs(dy), abs(dz)), reverse=True)
    return a + _C2 * b + _C3 * c


def a_star(grid: SearchGrid, start: int, goal: int,
           time_limit: Optional[float] = None) -> SearchResult:
    """A* on a SearchGrid from flat node ``start`` to ``goal``; returns a SearchResult."""
    blk = grid.blk
    offs = grid.offsets
    moves = grid.moves
    sx = grid.sx
    sy = grid.sy
    if blk[start] or blk[goal]:
        return SearchResult()
    gx, r = divmod(goal, sx)
    gy, gz = divmod(r, sy)
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    heappush = heapq.heappush
    heappop = heapq.heappop
    inf = math.inf
    g = {start: 0.0}
    parent = {start: start}
    closed = set()
    x, r = divmod(start, sx)
    y, z = divmod(r, sy)
    h0 = octile(x - gx, y - gy, z - gz)
    heap = [(h0, h0, start)]
    expansions = 0
    while heap:
        _, _, s = heappop(heap)
        if s in closed:
            continue
        if s == goal:
            return SearchResult(reconstruct(parent, start, goal), g[goal], 'found', expansions)
        closed.add(s)
        expansions += 1
        if deadline is not None and not expansions & 1023 and time.perf_counter() > deadline:
            return SearchResult(status='timeout', expansions=expansions)
        gs = g[s]
        x, r = divmod(s, sx)
        y, z = divmod(r, sy)
        for o, c, dx, dy, dz in compress(moves, allowed(blk, s, offs)):
            n = s + o
            if n in closed:
                continue
            ng = gs + c
            if ng < g.get(n, inf):
                g[n] = ng
                parent[n] = s
                a = x + dx - gx
                b = y + dy - gy
                cc = z + dz - gz
                if a < 0:
                    a = -a
                if b < 0:
                    b = -b
                if cc < 0:
                    cc = -cc
                if a < b:
                    a, b = b, a
                if b < cc:
                    b, cc = cc, b
                    if a < b:
                        a, b = b, a
                h = a + _C2 * b + _C3 * cc
                heappush(heap, (ng + h, h, n))
    return SearchResult(expansions=expansions)
