"""What the marker topics draw, without rclpy: point thinning and the colours (RGBA 0..1).

Markers are for people (RViz, Foxglove), never an input of another node: the clouds are
thinned to one point per voxel so a marker stays small enough to publish and draw.
"""
from __future__ import annotations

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
        cells = np.unique(np.floor(pts / voxel).astype(np.int64), axis=0)
        if len(cells) <= max_points:
            return (cells + 0.5) * voxel, voxel
        voxel *= 2.0


def surface_cells(occupied: np.ndarray) -> np.ndarray:
    """Indices (M, 3) of the occupied cells of a boolean grid with a free (or outside) face
    neighbour: the skin of an inflated map, which is all a viewer can see of it."""
    occ = np.asarray(occupied, dtype=bool)
    padded = np.pad(occ, 1, constant_values=False)
    inner = padded[1:-1, 1:-1, 1:-1]
    enclosed = inner.copy()
    for axis in range(3):
        for shift in (-1, 1):
            enclosed &= np.roll(padded, shift, axis=axis)[1:-1, 1:-1, 1:-1]
    return np.argwhere(occ & ~enclosed)
