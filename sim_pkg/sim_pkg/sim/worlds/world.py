"""World: a flight volume with obstacles (primitives and voxel sets), vectorised geometry queries
and the obstacle sensor's query.

Frame: map (ENU), metres. The ground plane z = 0 is *not* an obstacle here (the simulator adds
it to the clearance: ``QuadrotorSimulator(ground_is_obstacle=True)``); ``bounds_min`` /
``bounds_max`` delimit the flight volume. Pure numpy (no rclpy).
"""
from __future__ import annotations

from typing import Any, Optional, Union

import numpy as np

from sim_pkg.sim.worlds.primitives import Box, Cylinder, Sphere, _as_points, _floats, _positive
from sim_pkg.sim.worlds.voxel_set import VoxelSet

Obstacle = Union[Box, Sphere, Cylinder, VoxelSet]


class World:
    """A flight volume with obstacles, in the ``map`` frame (ENU, m). Ground z = 0 is not an
    obstacle. Geometry queries take (N, 3) arrays and are vectorised over points."""

    def __init__(self, name: str, bounds_min: Any, bounds_max: Any,
                 obstacles: tuple[Obstacle, ...] = (), start: Any = None, goal: Any = None,
                 description: str = '') -> None:
        self.name = name
        self.description = description
        self.bounds_min = np.array(_floats(bounds_min, 3, 'bounds min'))
        self.bounds_max = np.array(_floats(bounds_max, 3, 'bounds max'))
        if not np.all(self.bounds_min < self.bounds_max):
            raise ValueError(f'bounds min {self.bounds_min} must be < max {self.bounds_max}')
        self.start = None if start is None else np.array(_floats(start, 3, 'start'))
        self.goal = None if goal is None else np.array(_floats(goal, 3, 'goal'))
        for arr in (self.bounds_min, self.bounds_max, self.start, self.goal):
            if arr is not None:
                arr.setflags(write=False)
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        self._surface: dict[tuple[int, float], np.ndarray] = {}
        self._all_surface: dict[float, np.ndarray] = {}
        self.revision = 0        # counts changes of the obstacles (world events)
        self._boxes: Optional[tuple] = None     # (obstacles, box lo (M, 3), hi) for distance()

    def __repr__(self) -> str:
        return f'World({self.name!r}, {len(self.obstacles)} obstacles)'

    def replace_obstacle(self, k: int, obstacle: Obstacle) -> None:
        """Put ``obstacle`` in place of obstacle ``k`` (a world event): every later query, the
        clearance and the sensors see the new geometry."""
        obstacles = list(self.obstacles)
        obstacles[k] = obstacle
        self.obstacles = tuple(obstacles)
        self._surface = {key: pts for key, pts in self._surface.items() if key[0] != k}
        self._all_surface.clear()
        self.revision += 1

    def in_bounds(self, points: Any) -> np.ndarray:
        """(N,) bool: point inside the closed flight volume."""
        pts = _as_points(points)
        return np.all((pts >= self.bounds_min) & (pts <= self.bounds_max), axis=1)

    def signed_distance(self, points: Any) -> np.ndarray:
        """(N,) distance (m) from (N, 3) points to the nearest obstacle surface, negative inside,
        +inf without obstacles. Exact outside; inside overlapping primitives it is the depth
        into the deepest single one (the union's depth can only be larger)."""
        pts = _as_points(points)
        out = np.full(len(pts), np.inf)
        for ob in self.obstacles:
            out = np.minimum(out, ob.signed_distance(pts))
        return out

    def distance(self, p: Any) -> float:
        """Signed distance (m) of one point (3,): ``signed_distance``'s minimum, taking the
        obstacles nearest first by their bounding boxes and none whose box is farther than the
        nearest surface found (a box's distance bounds its solid's from below; the same
        minimum, without every obstacle at every step)."""
        c = _as_points(p)[0]
        if len(self.obstacles) < 2 or not np.all(np.isfinite(c)):
            return float(self.signed_distance(c)[0])
        if self._boxes is None or self._boxes[0] is not self.obstacles:
            boxes = [ob.aabb() for ob in self.obstacles]
            self._boxes = (self.obstacles, np.array([b[0] for b in boxes], dtype=float),
                           np.array([b[1] for b in boxes], dtype=float))
        _, lo, hi = self._boxes
        bound = np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=1)
        best = np.inf
        for k in np.argsort(bound, kind='stable'):
            if bound[k] > best + 1e-9:
                break
            best = min(best, float(self.obstacles[k].signed_distance(c[None, :])[0]))
        return float(best)

    def is_occupied(self, points: Any) -> np.ndarray:
        """(N,) bool: point inside or on any obstacle."""
        pts = _as_points(points)
        hit = np.zeros(len(pts), dtype=bool)
        for ob in self.obstacles:
            hit |= ob.contains(pts)
        return hit

    def _obstacle_surface(self, k: int, spacing: float) -> np.ndarray:
        key = (k, spacing)
        if key not in self._surface:
            pts = self.obstacles[k].surface_points(spacing)
            pts.setflags(write=False)
            self._surface[key] = pts
        return self._surface[key]

    def surface_points(self, spacing: float) -> np.ndarray:
        """(M, 3) points on all obstacle surfaces, about ``spacing`` m apart (every face and cap
        has points); cached per spacing, read-only."""
        spacing = _positive(spacing, 'spacing')
        if spacing not in self._all_surface:
            parts = [self._obstacle_surface(k, spacing) for k in range(len(self.obstacles))]
            if len(parts) == 1:  # e.g. a voxel map: don't hold its surface twice
                pts = parts[0]
            else:
                pts = np.vstack(parts) if parts else np.empty((0, 3))
                pts.setflags(write=False)
            self._all_surface[spacing] = pts
        return self._all_surface[spacing]

    def points_within(self, center: Any, radius: float, spacing: float) -> np.ndarray:
        """(K, 3) surface points q with ||q - center|| <= radius (m), as a range sensor would
        return them but without occlusion: hidden surfaces are included too.

        Besides the ~``spacing`` samples, the exact closest surface point of every obstacle
        within ``radius`` is included, so no obstacle in range is missed by coarse sampling.
        Voxel maps are sampled locally (never the whole map).
        """
        c = _as_points(center)[0]
        radius = _positive(radius, 'radius')
        spacing = _positive(spacing, 'spacing')
        out = []
        for k, ob in enumerate(self.obstacles):
            if isinstance(ob, VoxelSet):
                out.append(ob.points_within(c, radius, spacing))
                continue
            if abs(float(ob.signed_distance(c[None, :])[0])) > radius:
                continue
            pts = self._obstacle_surface(k, spacing)
            out.append(pts[np.linalg.norm(pts - c, axis=1) <= radius])
            out.append(ob.closest_surface_point(c)[None, :])
        return np.vstack(out) if out else np.empty((0, 3))

