"""What the marker topics draw, without rclpy: point thinning and the colours (RGBA 0..1).

Markers are for people (RViz, Foxglove), never an input of another node: the clouds are
thinned to one point per voxel so a marker stays small enough to publish and draw.
"""
from __future__ import annotations

import itertools

import numpy as np

MAX_MARKER_POINTS = 20000     # a thinned cloud never has more points (the voxel grows)

# colours of the marker namespaces (RGBA)
OBSTACLES = (0.90, 0.20, 0.15, 1.0)       # sensed obstacle points within r_det
MAP = (0.55, 0.55, 0.60, 0.35)            # the obstacle map, translucent
INFLATED = (0.95, 0.60, 0.10, 0.25)       # the planner's inflated map, translucent
PLANNED = (0.15, 0.40, 0.95, 1.0)         # planned path and its waypoints
REFERENCE = (0.10, 0.75, 0.30, 1.0)       # the NMPC's smoothed reference
HORIZON = (0.95, 0.45, 0.05, 1.0)         # the NMPC's predicted horizon


def thin(points: np.ndarray, voxel: float,
         max_points: int = MAX_MARKER_POINTS) -> tuple[np.ndarray, float]:
    """One point per occupied voxel of edge `voxel` [m] (the voxel centre, on the grid anchored
    at the origin), the voxel doubled until at most `max_points` remain. Returns the centres
    (M, 3) sorted by voxel index, and the voxel edge used."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if voxel <= 0.0:
        raise ValueError(f'voxel must be > 0, got {voxel}')
    while True:
        cells = np.floor(pts / voxel).astype(np.int64)
        if len(cells) == 0:
            return np.zeros((0, 3)), voxel
        lo = cells.min(axis=0)
        span = cells.max(axis=0) - lo + 1
        keys = np.unique(((cells[:, 0] - lo[0]) * span[1] + cells[:, 1] - lo[1]) * span[2]
                         + cells[:, 2] - lo[2])         # one int64 per voxel, sorted
        if len(keys) <= max_points:
            yz, z = np.divmod(keys, span[2])
            x, y = np.divmod(yz, span[1])
            return (np.stack([x, y, z], axis=1) + lo + 0.5) * voxel, voxel
        voxel *= 2.0


def surface_cells(occupied: np.ndarray) -> np.ndarray:
    """Indices (M, 3) of the occupied cells of a boolean grid with a free (or outside) face
    neighbour: the skin of an inflated map, which is all a viewer can see of it."""
    occ = np.asarray(occupied, dtype=bool)
    p = np.pad(occ, 1, constant_values=False)
    c = slice(1, -1)
    enclosed = (p[2:, c, c] & p[:-2, c, c] & p[c, 2:, c] & p[c, :-2, c] & p[c, c, 2:]
                & p[c, c, :-2])
    return np.argwhere(occ & ~enclosed)


def grid_skin(occupied: np.ndarray, origin: np.ndarray, resolution: float,
              voxel: float) -> tuple[np.ndarray, float]:
    """The skin of a boolean grid (cell edge `resolution`, minimum corner `origin` [m]) at about
    `voxel` [m]: blocks of round(voxel / resolution) cells are occupied when any cell is, and
    the centres of the blocks on the skin are returned (thinned further if there are more than
    MAX_MARKER_POINTS), with the edge used. Cheaper than the skin of the full grid."""
    f = max(1, int(round(voxel / resolution)))
    occ = np.asarray(occupied, dtype=bool)
    pad = [(0, -n % f) for n in occ.shape]
    occ = np.pad(occ, pad, constant_values=False)
    coarse = np.zeros([n // f for n in occ.shape], dtype=bool)
    for i, j, k in itertools.product(range(f), repeat=3):
        coarse |= occ[i::f, j::f, k::f]
    edge = resolution * f
    centres = np.asarray(origin, dtype=float) + (surface_cells(coarse) + 0.5) * edge
    if len(centres) <= MAX_MARKER_POINTS:
        return centres, edge
    origin = np.asarray(origin, dtype=float)
    thinned, edge = thin(centres - origin, edge * 2.0)
    return thinned + origin, edge
