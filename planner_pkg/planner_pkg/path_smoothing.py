"""Line-of-sight post-processing of waypoint paths on the fine grid.

Both operations keep the invariant "every segment passes exact line of sight": a
change is applied only after the new segments were checked, so a valid path stays valid.

- ``prune``: greedy string pulling -- from each kept waypoint jump to the farthest later
  waypoint it sees (removes redundant waypoints; never lengthens the path).
- ``tauten``: moves each turning point towards the obstacle it wraps around, so bends
  sit on obstacle corners/edges instead of on coarse lattice points: a bisection slide
  towards the chord of its two neighbours, then a pattern search over the 26 neighbour
  offsets at decreasing step sizes, accepting only moves that shorten the path and keep
  both adjacent segments visible.  Strictly decreasing length, so it terminates.

Points are fine cells as int tuples (unpadded), costs in cells.
"""
from __future__ import annotations

import math

from planner_pkg.line_of_sight import make_visible_fn
from planner_pkg.search_grid import MOVES


def path_length(points: list) -> float:
    """Sum of Euclidean segment lengths of a point sequence (same unit as the points)."""
    return sum(math.dist(a, b) for a, b in zip(points, points[1:]))


class FineLOS:
    """Line of sight and free tests on unpadded fine cells of a SearchGrid, counting checks.

    Results are memoised per segment for the lifetime of the object (one query): smoothing
    asks for many segments more than once (later passes, shared endpoints).
    """

    def __init__(self, fine):
        self.fine = fine
        self.checks = 0
        self._memo = {}
        self._vis = make_visible_fn(fine, padded=False)

    def visible(self, a: tuple, b: tuple) -> bool:
        key = (a, b)
        v = self._memo.get(key)
        if v is not None:
            return v
        self.checks += 1
        v = self._vis(a[0], a[1], a[2], b[0], b[1], b[2])
        self._memo[key] = self._memo[(b, a)] = v
        return v

    def free(self, q: tuple) -> bool:
        f = self.fine
        if not (0 <= q[0] < f.shape[0] and 0 <= q[1] < f.shape[1] and 0 <= q[2] < f.shape[2]):
            return False
        return not f.blk[(q[0] + 1) * f.sx + (q[1] + 1) * f.sy + q[2] + 1]


def prune(los: FineLOS, points: list) -> list:
    """Greedy farthest-visible shortcutting; keeps the first and last point."""
    pts = list(points)
    if len(pts) <= 2:
        return pts
    out = [pts[0]]
    i = 0
    n = len(pts)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not los.visible(pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return out


def _slide(los, a, c, b, cost, iters):
    """Bisection of c towards its projection on segment ab; best visible improvement."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ab2 = abx * abx + aby * aby + abz * abz
    if ab2 == 0:
        return c, cost
    t = ((c[0] - a[0]) * abx + (c[1] - a[1]) * aby + (c[2] - a[2]) * abz) / ab2
    t = min(1.0, max(0.0, t))
    m = (a[0] + t * abx, a[1] + t * aby, a[2] + t * abz)
    best, best_cost = c, cost
    lo, hi = 0.0, 1.0
    for _ in range(iters):
        lam = 0.5 * (lo + hi)
        q = (int(round(c[0] + lam * (m[0] - c[0]))), int(round(c[1] + lam * (m[1] - c[1]))),
             int(round(c[2] + lam * (m[2] - c[2]))))
        if q != best and los.free(q) and los.visible(q, a) and los.visible(q, b):
            lo = lam
            qc = math.dist(a, q) + math.dist(q, b)
            if qc < best_cost - 1e-9:
                best, best_cost = q, qc
        else:
            hi = lam
    return best, best_cost


def _pattern(los, a, c, b, cost, steps, max_tries):
    """Greedy 26-direction pattern search at decreasing step sizes."""
    for step in steps:
        improved = True
        while improved:
            improved = False
            cands = []
            for dx, dy, dz in MOVES:
                q = (c[0] + dx * step, c[1] + dy * step, c[2] + dz * step)
                qc = math.dist(a, q) + math.dist(q, b)
                if qc < cost - 1e-9:
                    cands.append((qc, q))
            cands.sort()
            for qc, q in cands[:max_tries]:
                if los.free(q) and los.visible(q, a) and los.visible(q, b):
                    c, cost = q, qc
                    improved = True
                    break
    return c, cost


def tauten(los: FineLOS, points: list, passes: int = 3, slide_iters: int = 5,
           steps: tuple = (4, 2, 1), max_tries: int = 8) -> list:
    """Shorten a valid path by moving its turning points (see module docstring).

    A bend is revisited in a later pass only if it or a neighbour moved in the previous
    one (otherwise its optimisation problem is unchanged).
    """
    pts = list(points)
    dirty = [True] * len(pts)
    for _ in range(passes):
        changed = False
        new_dirty = [False] * len(pts)
        i = 1
        while i < len(pts) - 1:
            if not (dirty[i - 1] or dirty[i] or dirty[i + 1]):
                i += 1
                continue
            a, c, b = pts[i - 1], pts[i], pts[i + 1]
            if los.visible(a, b):
                del pts[i]
                del dirty[i]
                del new_dirty[i]
                new_dirty[i - 1] = new_dirty[i] = True
                changed = True
                continue
            cost = math.dist(a, c) + math.dist(c, b)
            q, qc = _slide(los, a, c, b, cost, slide_iters)
            q, qc = _pattern(los, a, q, b, qc, steps, max_tries)
            if q != c:
                pts[i] = q
                new_dirty[i - 1] = new_dirty[i] = new_dirty[i + 1] = True
                changed = True
            i += 1
        if not changed:
            break
        dirty = new_dirty
    return pts
