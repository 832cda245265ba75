"""Lazy Theta* on one HLT* abstraction level (see ``hierarchy``), with fine-grid line of sight.

The graph is the level's lattice (26 moves, allowed per the precomputed masks) plus two
virtual nodes: START (the fine start cell) and GOAL (the fine goal cell), linked to the
lattice points of their surrounding lattice cube that they see on the fine grid.  Costs
and the heuristic are Euclidean in fine cells.  The lazy parent check uses exact line
of sight on the fine grid, so every edge of a returned path is a collision-free fine
segment, whatever the level.

``corridor`` restricts the search to lattice points whose coarser cell (fine cell //
cell size, as an int key ``(x * 2**20 + y) * 2**20 + z``) is in a given set (the HLT*
refinement corridor); ``weight`` > 1 inflates the heuristic (fewer
expansions, slightly longer paths); ``max_expansions`` bounds the work of a level that
may fail (HLT* then drops to a finer level).

Without a corridor the search itself runs in the compiled kernel ``_lts.c`` when it is built
(the same algorithm step for step, the same result: ``test/test_lazy_theta_star_kernel.py``);
the pure-Python loop below is the reference and runs with a corridor or without the kernel.
"""
from __future__ import annotations

from typing import Optional
import heapq
import math
import time
from itertools import compress

from planner_pkg.hierarchy import LatticeLevel
from planner_pkg.lazy_theta_star import _search_c
from planner_pkg.line_of_sight import make_visible_fn
from planner_pkg.search_common import SearchResult
from planner_pkg.search_grid import SearchGrid

START = -1
GOAL = -2

_lattice_search_c = None
if _search_c is not None:  # the flat kernel's module holds this search too
    from planner_pkg._lts import lattice_search as _lattice_search_c

_ok_cache = {}


def _ok_moves(m):
    """Tuple of 26 bools for a move mask (memoised: few distinct masks occur)."""
    t = _ok_cache.get(m)
    if t is None:
        t = tuple(bool(m >> i & 1) for i in range(26))
        if len(_ok_cache) < 1 << 16:
            _ok_cache[m] = t
    return t


def _cube_points(level, p, ring=1):
    """Free lattice cells around fine cell p: its lattice cube (ring 1, up to 8), or the
    shell of the 4x4x4 block of lattice cells around it (ring 2, up to 56)."""
    K = level.K
    base = [v // K for v in p]
    rng = (0, 1) if ring == 1 else (-1, 0, 1, 2)
    out = []
    for dx in rng:
        for dy in rng:
            for dz in rng:
                if ring == 2 and 0 <= dx <= 1 and 0 <= dy <= 1 and 0 <= dz <= 1:
                    continue
                c = (base[0] + dx, base[1] + dy, base[2] + dz)
                if level.is_free(c):
                    out.append(c)
    return out


def lattice_lazy_theta_star(level: LatticeLevel, fine: SearchGrid, start: tuple, goal: tuple,
                            corridor: Optional[set] = None, weight: float = 1.0,
                            time_limit: Optional[float] = None,
                            max_expansions: Optional[int] = None) -> SearchResult:
    """Lazy Theta* from fine cell ``start`` to fine cell ``goal`` (tuples) over ``level``.

    ``fine`` is the fine SearchGrid (offset 0).  ``corridor`` is ``(keys, size)``: a set
    of int keys of coarse cells (fine cell // size) the search must stay in, or None.
    Returns a SearchResult whose ``path`` is a list of fine cells (start, turning
    points..., goal) and whose cost is in fine cells.
    """
    K = level.K
    mask = level.mask
    moves = level.moves
    lsx = level.sx
    lsy = level.sy
    sqrt = math.sqrt
    inf = math.inf
    heappush = heapq.heappush
    heappop = heapq.heappop
    w = float(weight)
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    cap = inf if max_expansions is None else max_expansions
    if corridor is not None:
        cset, ak = corridor  # ak: fine cells per corridor cell
    sxf, syf, szf = start
    gx, gy, gz = goal
    los_checks = 0

    fine_visible = make_visible_fn(fine, padded=False)  # unpadded fine cells

    def links(p, corridor_only):
        """Lattice nodes seen from fine cell p -> distance; the 4x4x4 shell only if the
        lattice cube around p gives none (p in a nook)."""
        nonlocal los_checks
        out = {}
        for ring in (1, 2):
            for c in _cube_points(level, p, ring):
                if corridor_only and corridor is not None:
                    key = ((((c[0] * K // ak) << 20) + c[1] * K // ak) << 20) + c[2] * K // ak
                    if key not in cset:
                        continue
                f = (c[0] * K, c[1] * K, c[2] * K)
                los_checks += 1
                if fine_visible(p[0], p[1], p[2], f[0], f[1], f[2]):
                    out[level.node(c)] = math.dist(p, f)
            if out:
                break
        return out

    # virtual links of GOAL and START (lattice node -> distance)
    goal_links = links(goal, False)
    if not goal_links:
        return SearchResult(los_checks=los_checks, extra={'unlinked': 'goal'})
    start_links = links(start, True)
    if not start_links:
        return SearchResult(los_checks=los_checks, extra={'unlinked': 'start'})

    if _lattice_search_c is not None and corridor is None:
        status, nodes, cost, expansions, checks = _lattice_search_c(
            fine.blk, fine.sx, fine.sy, mask, lsx, lsy, K, moves, start, goal,
            list(start_links.items()), list(goal_links.items()), w,
            -1 if max_expansions is None else int(max_expansions),
            -1.0 if time_limit is None else max(0.0, float(time_limit)))
        path = None if nodes is None else [start] + [level.fine_of(n) for n in nodes] + [goal]
        return SearchResult(path, cost, status, expansions, los_checks + checks)

    g = {START: 0.0}
    parent = {START: START}
    closed = {START}
    heap = []
    for n, d in start_links.items():
        f = level.fine_of(n)
        g[n] = d
        parent[n] = START
        h = sqrt((f[0] - gx) ** 2 + (f[1] - gy) ** 2 + (f[2] - gz) ** 2)
        heappush(heap, (d + w * h, -d, n))
    expansions = 0
    while heap:
        _, _, u = heappop(heap)
        if u in closed:
            continue
        if u == GOAL:
            x, y, z = gx, gy, gz
        else:
            x, r = divmod(u, lsx)
            y, z = divmod(r, lsy)
            x = (x - 1) * K
            y = (y - 1) * K
            z = (z - 1) * K
            ok = _ok_moves(mask[u])
        p = parent[u]
        if p == START:
            px, py, pz = sxf, syf, szf
        else:
            px, r = divmod(p, lsx)
            py, pz = divmod(r, lsy)
            px = (px - 1) * K
            py = (py - 1) * K
            pz = (pz - 1) * K
        if p != START or u not in start_links:
            # SetVertex: verify the lazily assumed parent on the fine grid
            los_checks += 1
            if not fine_visible(x, y, z, px, py, pz):  # walk from u: blockers tend to be near it
                best = inf
                if u == GOAL:
                    for n, d in goal_links.items():
                        if n in closed and g[n] + d < best:
                            best = g[n] + d
                            p = n
                else:
                    for o, c, _dx, _dy, _dz in compress(moves, ok):
                        n = u + o
                        if n in closed and g[n] + c < best:
                            best = g[n] + c
                            p = n
                    d = start_links.get(u)
                    if d is not None and d < best:
                        best = d
                        p = START
                g[u] = best
                parent[u] = p
                if p == START:
                    px, py, pz = sxf, syf, szf
                else:
                    px, py, pz = level.fine_of(p)
        if u == GOAL:
            path = [goal]
            n = parent[GOAL]
            while n != START:
                path.append(level.fine_of(n))
                n = parent[n]
            path.append(start)
            path.reverse()
            return SearchResult(path, g[GOAL], 'found', expansions, los_checks)
        closed.add(u)
        expansions += 1
        if expansions > cap:
            return SearchResult(status='capped', expansions=expansions, los_checks=los_checks)
        if deadline is not None and not expansions & 255 and time.perf_counter() > deadline:
            return SearchResult(status='timeout', expansions=expansions, los_checks=los_checks)
        gp = g[p]
        pget = parent.get
        for o, _c, dx, dy, dz in compress(moves, ok):
            n = u + o
            if pget(n) == p or n in closed:
                continue  # same parent: same g already (common in open space)
            nx = x + dx
            ny = y + dy
            nz = z + dz
            ng = gp + sqrt((nx - px) ** 2 + (ny - py) ** 2 + (nz - pz) ** 2)
            if ng < g.get(n, inf):
                if corridor is not None and (
                        (((nx // ak) << 20) + ny // ak) << 20) + nz // ak not in cset:
                    continue
                g[n] = ng
                parent[n] = p
                heappush(heap, (ng + w * sqrt((nx - gx) ** 2 + (ny - gy) ** 2 + (nz - gz) ** 2),
                                -ng, n))
        d = goal_links.get(u)
        if d is not None:
            ng = gp + sqrt((gx - px) ** 2 + (gy - py) ** 2 + (gz - pz) ** 2)
            if ng < g.get(GOAL, inf):
                g[GOAL] = ng
                parent[GOAL] = p
                heappush(heap, (ng, -ng, GOAL))
    return SearchResult(expansions=expansions, los_checks=los_checks)


def escape_to_lattice(level: LatticeLevel, fine: SearchGrid, p: tuple,
                      max_expansions: int = 2000) -> Optional[list]:
    """Fine path (list of fine cells, p first) to the nearest lattice point of ``level``
    that has at least one allowed lattice move, by Dijkstra on the fine grid (26
    neighbours, no corner cutting); None if none within ``max_expansions``.

    Used when p sits in a nook that sees none of the lattice points around it.
    """
    from planner_pkg.search_grid import allowed
    K = level.K
    blk = fine.blk
    offs = fine.offsets
    moves = fine.moves
    start = fine.node(p)
    g = {start: 0.0}
    parent = {start: start}
    closed = set()
    heap = [(0.0, start)]
    while heap and len(closed) < max_expansions:
        d, u = heapq.heappop(heap)
        if u in closed:
            continue
        closed.add(u)
        c = fine.cell(u)
        if c[0] % K == 0 and c[1] % K == 0 and c[2] % K == 0 and \
                level.mask[level.node((c[0] // K, c[1] // K, c[2] // K))]:
            path = [c]
            while u != start:
                u = parent[u]
                path.append(fine.cell(u))
            path.reverse()
            return path
        for o, cost, _dx, _dy, _dz in compress(moves, allowed(blk, u, offs)):
            n = u + o
            nd = d + cost
            if n not in closed and nd < g.get(n, math.inf):
                g[n] = nd
                parent[n] = u
                heapq.heappush(heap, (nd, n))
    return None
