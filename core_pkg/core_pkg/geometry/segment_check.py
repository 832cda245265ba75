"""Is a segment between two arbitrary points (m, map frame) free on an OccupancyGrid?

The planners' line of sight (``line_of_sight``) works between cell centres with exact integer
arithmetic. Smoothed curves, exact start/goal points and paths received from elsewhere have
arbitrary endpoints, so this module walks the segment through the grid in real arithmetic:
every voxel whose closed box the segment touches is collected -- the voxels it passes through
and, where it crosses a voxel face, edge or corner, every voxel sharing that boundary point.
Boundary contacts within `eps` cells count as touching, so the test errs on the blocked side.
"""
from __future__ import annotations

import numpy as np

from core_pkg.geometry.grid import OccupancyGrid


def touched_cells(grid: OccupancyGrid, p0: np.ndarray, p1: np.ndarray,
                  eps: float = 1e-9) -> np.ndarray:
    """(K, 3) int64 unique cell indices whose closed boxes the segment p0-p1 touches
    (possibly outside the grid: callers decide what outside means)."""
    a = (np.asarray(p0, dtype=float) - grid.origin) / grid.resolution
    b = (np.asarray(p1, dtype=float) - grid.origin) / grid.resolution
    d = b - a
    ts = [np.array([0.0, 1.0])]
    for axis in range(3):
        if abs(d[axis]) > 1e-15:
            lo, hi = sorted((a[axis], b[axis]))
            planes = np.arange(np.ceil(lo - eps), np.floor(hi + eps) + 1.0)
            ts.append((planes - a[axis]) / d[axis])
    t = np.unique(np.clip(np.concatenate(ts), 0.0, 1.0))
    mids = 0.5 * (t[1:] + t[:-1]) if len(t) > 1 else t
    points = a + np.concatenate([t, mids])[:, None] * d          # crossings and interiors
    base = np.floor(points + eps).astype(np.int64)
    on_plane = np.abs(points - np.round(points)) <= eps           # on a face/edge/corner plane
    cells = [base]
    for mask in range(1, 8):                                      # neighbours across planes
        shift = np.array([(mask >> k) & 1 for k in range(3)])
        sel = np.all(on_plane | (shift == 0), axis=1)
        if np.any(sel):
            cells.append(base[sel] - shift)
    return np.unique(np.vstack(cells), axis=0)


def segment_free(grid: OccupancyGrid, p0: np.ndarray, p1: np.ndarray,
                 outside_blocked: bool = True) -> bool:
    """True iff every voxel the segment touches is free (not ``grid.blocked``).

    Voxels outside the grid count as blocked unless ``outside_blocked`` is False.
    """
    cells = touched_cells(grid, p0, p1)
    inside = grid.in_bounds(cells)
    if not np.all(inside) and outside_blocked:
        return False
    c = cells[inside]
    return not bool(np.any(grid.blocked[c[:, 0], c[:, 1], c[:, 2]]))


def path_free(grid: OccupancyGrid, waypoints: np.ndarray, outside_blocked: bool = True) -> bool:
    """Every segment of a polyline (N, 3) m is free."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    if len(w) == 1:
        return segment_free(grid, w[0], w[0], outside_blocked)
    return all(segment_free(grid, w[i], w[i + 1], outside_blocked) for i in range(len(w) - 1))


def nearest_segment(point: np.ndarray, waypoints: np.ndarray) -> tuple[int, np.ndarray]:
    """(k, foot): the segment k of a polyline (N >= 2, 3) m nearest to `point` and the nearest
    point on it: where a vehicle at `point` is along a path (what lies ahead is foot, then
    waypoints k+1..)."""
    p = np.asarray(point, dtype=float).reshape(3)
    w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    a, seg = w[:-1], np.diff(w, axis=0)
    t = np.clip(np.einsum('ij,ij->i', p - a, seg) / np.maximum(np.einsum('ij,ij->i', seg, seg),
                                                               1e-12), 0.0, 1.0)
    feet = a + t[:, None] * seg
    k = int(np.argmin(np.linalg.norm(feet - p, axis=1)))
    return k, feet[k]
