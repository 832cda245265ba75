"""Obstacle worlds for the quadrotor simulator: primitives, voxel maps and their geometry.

Every coordinate is in the ROS ``map`` frame, REP-103 ENU (x east, y north, z up), in metres.
The ground plane z = 0 is *not* an obstacle; ``World.bounds_min``/``bounds_max`` delimit the
flight volume. Pure numpy + PyYAML (no rclpy) so the simulator node, planners and tests share
one geometry. The YAML and ``.3dmap`` formats are documented in ``sim_pkg/worlds/README.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np
import yaml

__all__ = [
    'WorldFormatError', 'Box', 'Sphere', 'Cylinder', 'VoxelSet', 'Obstacle', 'World',
    'builtin_world_names', 'load_world',
]


class WorldFormatError(ValueError):
    """A world file is malformed; the message names the file and the offending entry."""


def _as_points(points: Any) -> np.ndarray:
    """(N, 3) float64 view of ``points`` (a single (3,) point is accepted) in m, map frame."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 1:
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f'points must have shape (N, 3), got {np.shape(points)}')
    if not np.all(np.isfinite(pts)):
        raise ValueError('points must be finite')
    return pts


def _floats(values: Any, n: int, what: str) -> tuple[float, ...]:
    """Tuple of ``n`` finite floats; raises ValueError naming ``what`` otherwise."""
    out = tuple(float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1))
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise ValueError(f'{what} must be {n} finite numbers, got {values!r}')
    return out


def _positive(value: float, what: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{what} must be a positive finite number, got {value!r}')
    return value


def _grid(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Samples from lo to hi inclusive, at most ``spacing`` apart (so edges are covered)."""
    return np.linspace(lo, hi, max(2, math.ceil((hi - lo) / spacing) + 1))


class _Solid:
    """Shared by the primitives: occupancy follows from the signed distance."""

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: point inside or on the surface."""
        return self.signed_distance(points) <= 0.0

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (lo (3,), hi (3,)) in m, map frame: lets rasterisers
        sample only the cells a solid can occupy."""
        raise NotImplementedError


@dataclass(frozen=True)
class Box(_Solid):
    """Solid box with full edge lengths ``size`` (m) centred at ``center`` (m, map frame),
    rotated by ``yaw`` (rad, counter-clockwise about +z); yaw 0 is axis-aligned."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'center', _floats(self.center, 3, 'box center'))
        size = _floats(self.size, 3, 'box size')
        for s in size:
            _positive(s, 'box size')
        object.__setattr__(self, 'size', size)
        object.__setattr__(self, 'yaw', _floats([self.yaw], 1, 'box yaw')[0])

    def _rotate(self, xyz: np.ndarray, angle: float) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        out = xyz.copy()
        out[:, 0] = c * xyz[:, 0] - s * xyz[:, 1]
        out[:, 1] = s * xyz[:, 0] + c * xyz[:, 1]
        return out

    def _to_local(self, points: np.ndarray) -> np.ndarray:
        return self._rotate(points - np.asarray(self.center), -self.yaw)

    def _to_map(self, local: np.ndarray) -> np.ndarray:
        return self._rotate(local, self.yaw) + np.asarray(self.center)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance (m) to the surface for (N, 3) points, negative inside."""
        q = np.abs(self._to_local(points)) - 0.5 * np.asarray(self.size)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        hx, hy, hz = 0.5 * np.asarray(self.size)
        c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
        half = np.array([c * hx + s * hy, s * hx + c * hy, hz])
        return np.asarray(self.center) - half, np.asarray(self.center) + half

    def closest_surface_point(self, p: np.ndarray) -> np.ndarray:
        """Point on the surface nearest to ``p`` (3,), from outside or inside."""
        half = 0.5 * np.asarray(self.size)
        local = self._to_local(p[None, :])[0]
        q = np.clip(local, -half, half)
        if np.all(np.abs(local) <= half):  # inside: leave through the nearest face
            axis = int(np.argmax(np.abs(local) - half))
            q[axis] = math.copysign(half[axis], local[axis])
        return self._to_map(q[None, :])[0]

    def surface_points(self, spacing: float) -> np.ndarray:
        """(M, 3) points on all six faces, <= ``spacing`` apart, edges included."""
        half = 0.5 * np.asarray(self.size)
        faces = []
        for axis in range(3):
            u, v = [a for a in range(3) if a != axis]
            gu, gv = np.meshgrid(_grid(-half[u], half[u], spacing),
                                 _grid(-half[v], half[v], spacing), indexing='ij')
            for sign in (-1.0, 1.0):
                face = np.empty((gu.size, 3))
                face[:, axis] = sign * half[axis]
                face[:, u] = gu.ravel()
                face[:, v] = gv.ravel()
                faces.append(face)
        return self._to_map(np.vstack(faces))


@dataclass(frozen=True)
class Sphere(_Solid):
    """Solid ball of ``radius`` (m) centred at ``center`` (m, map frame)."""

    center: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'center', _floats(self.center, 3, 'sphere center'))
        object.__setattr__(self, 'radius', _positive(self.radius, 'sphere radius'))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance (m) to the surface for (N, 3) points, negative inside."""
        return np.linalg.norm(points - np.asarray(self.center), axis=1) - self.radius

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.asarray(self.center)
        return c - self.radius, c + self.radius

    def closest_surface_point(self, p: np.ndarray) -> np.ndarray:
        """Point on the surface nearest to ``p`` (3,); +x side if ``p`` is the centre."""
        c = np.asarray(self.center)
        d = p - c
        n = float(np.linalg.norm(d))
        direction = d / n if n > 0.0 else np.array([1.0, 0.0, 0.0])
        return c + self.radius * direction

    def surface_points(self, spacing: float) -> np.ndarray:
        """(M, 3) Fibonacci-lattice points, one per ~``spacing``**2 of surface area."""
        n = max(12, math.ceil(4.0 * math.pi * self.radius ** 2 / spacing ** 2))
        i = np.arange(n) + 0.5
        z = 1.0 - 2.0 * i / n
        rho = np.sqrt(1.0 - z * z)
        phi = i * math.pi * (3.0 - math.sqrt(5.0))
        unit = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
        return np.asarray(self.center) + self.radius * unit


@dataclass(frozen=True)
class Cylinder(_Solid):
    """Solid vertical cylinder: axis through ``center`` (x, y; m, map frame), ``radius`` (m),
    spanning ``z_min`` <= z <= ``z_max`` (m)."""

    center: tuple[float, float]
    radius: float
    z_min: float
    z_max: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'center', _floats(self.center, 2, 'cylinder center'))
        object.__setattr__(self, 'radius', _positive(self.radius, 'cylinder radius'))
        z_min, z_max = _floats([self.z_min, self.z_max], 2, 'cylinder z_min/z_max')
        if not z_max > z_min:
            raise ValueError(f'cylinder z_max ({z_max}) must be greater than z_min ({z_min})')
        object.__setattr__(self, 'z_min', z_min)
        object.__setattr__(self, 'z_max', z_max)

    def _radial(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Radial distance (N,) from the axis and height excess (N,) beyond the caps."""
        rho = np.linalg.norm(points[:, :2] - np.asarray(self.center), axis=1)
        beyond = np.maximum(self.z_min - points[:, 2], points[:, 2] - self.z_max)
        return rho, beyond

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance (m) to the surface for (N, 3) points, negative inside."""
        rho, beyond = self._radial(points)
        a = rho - self.radius
        outside = np.hypot(np.maximum(a, 0.0), np.maximum(beyond, 0.0))
        return outside + np.minimum(np.maximum(a, beyond), 0.0)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        cx, cy = self.center
        r = self.radius
        return np.array([cx - r, cy - r, self.z_min]), np.array([cx + r, cy + r, self.z_max])

    def closest_surface_point(self, p: np.ndarray) -> np.ndarray:
        """Point on the surface (side, cap or rim) nearest to ``p`` (3,)."""
        c = np.asarray(self.center)
        rho_arr, beyond_arr = self._radial(p[None, :])
        rho, beyond = float(rho_arr[0]), float(beyond_arr[0])
        direction = (p[:2] - c) / rho if rho > 0.0 else np.array([1.0, 0.0])
        a = rho - self.radius
        if a <= 0.0 and beyond <= 0.0:  # inside: leave through the side or the nearer cap
            if a >= beyond:
                return np.array([*(c + self.radius * direction), p[2]])
            z = self.z_max if p[2] - self.z_max > self.z_min - p[2] else self.z_min
            return np.array([p[0], p[1], z])
        return np.array([*(c + min(rho, self.radius) * direction),
                         min(max(p[2], self.z_min), self.z_max)])

    def surface_points(self, spacing: float) -> np.ndarray:
        """(M, 3) points on the side and both caps, <= ~``spacing`` apart, rims included."""
        c = np.asarray(self.center)
        n_theta = max(8, math.ceil(2.0 * math.pi * self.radius / spacing))
        theta = np.linspace(0.0, 2.0 * math.pi, n_theta, endpoint=False)
        th, z = np.meshgrid(theta, _grid(self.z_min, self.z_max, spacing), indexing='ij')
        side = np.column_stack([c[0] + self.radius * np.cos(th.ravel()),
                                c[1] + self.radius * np.sin(th.ravel()), z.ravel()])
        rings = []
        for rho in _grid(0.0, self.radius, spacing):
            n = max(1, math.ceil(2.0 * math.pi * rho / spacing))
            t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
            rings.append(np.column_stack([c[0] + rho * np.cos(t), c[1] + rho * np.sin(t)]))
        disc = np.vstack(rings)
        caps = [np.column_stack([disc, np.full(len(disc), zc)]) for zc in (self.z_min, self.z_max)]
        return np.vstack([side, *caps])


_BLOCK = 4  # voxels per coarse-block edge for VoxelSet distance queries
_BLOCK_OFFSETS = np.stack(np.meshgrid(*[np.arange(_BLOCK)] * 3, indexing='ij'), -1).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class VoxelSet:
    """Union of solid cubes on a regular grid, e.g. a Moving AI ``.3dmap``.

    Voxel (i, j, k) with ``occupancy[i, j, k]`` True is the closed box
    [i*r, (i+1)*r] x [j*r, (j+1)*r] x [k*r, (k+1)*r] (m, map ENU; i -> east, j -> north,
    k -> up, origin at the grid corner), r = ``resolution``. Stored as a dense bool array so
    lookups are index arithmetic; geometric queries only scan a neighbourhood of the query.
    """

    occupancy: np.ndarray
    resolution: float
    count: int = field(init=False)

    def __post_init__(self) -> None:
        if np.ndim(self.occupancy) != 3 or np.asarray(self.occupancy).dtype != np.bool_:
            raise ValueError('occupancy must be a 3-D bool array')
        occ = np.array(self.occupancy, copy=True)  # own read-only copy: cached blocks stay valid
        occ.setflags(write=False)
        object.__setattr__(self, 'occupancy', occ)
        object.__setattr__(self, 'resolution', _positive(self.resolution, 'resolution'))
        object.__setattr__(self, 'count', int(np.count_nonzero(occ)))

    @property
    def extent(self) -> np.ndarray:
        """Grid size in m (3,): the grid spans [0, extent] on each axis."""
        return np.asarray(self.occupancy.shape) * self.resolution

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the occupied voxels (an empty set gives lo > hi)."""
        idx = np.argwhere(self.occupancy)
        if len(idx) == 0:
            return np.ones(3), np.zeros(3)
        return idx.min(axis=0) * self.resolution, (idx.max(axis=0) + 1) * self.resolution

    @cached_property
    def _blocks(self) -> dict[bool, np.ndarray]:
        """Coarse grids of _BLOCK**3-voxel blocks: [False] any voxel occupied, [True] any free.
        Distance queries search these first so far-away queries don't scan millions of cells."""
        b = _BLOCK
        shape = np.asarray(self.occupancy.shape)
        nb = -(-shape // b)
        grids = {}
        for free in (False, True):
            padded = np.zeros(tuple(nb * b), dtype=bool)
            padded[:shape[0], :shape[1], :shape[2]] = ~self.occupancy if free else self.occupancy
            # the _BLOCK = 4 bools along z form one uint32 word: non-zero iff any is set
            words = padded.view(np.uint32).reshape(nb[0], b, nb[1], b, nb[2])
            grids[free] = np.bitwise_or.reduce(words, axis=(1, 3)) != 0
        return grids

    @staticmethod
    def _box_distances(idx: np.ndarray, size: float, p: np.ndarray) -> np.ndarray:
        """Euclidean distance (K,) from ``p`` to the closed cubes [idx*size, (idx+1)*size]."""
        gap = np.maximum(np.maximum(idx * size - p, p - (idx + 1) * size), 0.0)
        return np.linalg.norm(gap, axis=1)

    @classmethod
    def _window_search(cls, mask: np.ndarray, size: float, p: np.ndarray, bound: float,
                       limit_of: Callable[[float], float]) -> tuple[np.ndarray, np.ndarray]:
        """Cells (K, 3) of ``mask`` (cubes of edge ``size``) within distance ``limit_of(nearest)``
        of ``p``, and their distances (K,); ``nearest`` is capped at ``bound``.

        Cells outside the cube of half-width w cells around p's cell are >= w*size away, so the
        window grows until it holds every cell within the limit.
        """
        shape = np.asarray(mask.shape)
        u = np.floor(p / size).astype(np.int64)
        w = max(1, int(np.maximum(np.maximum(-u, u - shape + 1), 0).max()))
        while True:
            lo = np.clip(u - w, 0, shape)
            hi = np.clip(u + w + 1, 0, shape)
            idx = np.argwhere(mask[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]) + lo
            dist = cls._box_distances(idx, size, p)
            limit = limit_of(min(bound, float(dist.min())) if len(idx) else bound)
            whole = np.all(lo == 0) and np.all(hi == shape)
            if limit <= w * size or whole:
                keep = dist <= limit
                return idx[keep], dist[keep]
            w = math.ceil(limit / size) if math.isfinite(limit) else 2 * w

    def _nearest(self, p: np.ndarray, free: bool, bound: float) -> float:
        """Distance (m) from ``p`` to the nearest occupied (``free``: free) voxel, capped at
        ``bound``. The nearest block holds a voxel at most one block diagonal farther away, so
        only blocks within that margin of the nearest one are opened."""
        r = self.resolution
        size = _BLOCK * r
        diagonal = size * math.sqrt(3.0)
        blocks, _ = self._window_search(self._blocks[free], size, p, bound,
                                        lambda d: min(bound, d + diagonal))
        if not len(blocks):
            return bound
        cells = (blocks[:, None, :] * _BLOCK + _BLOCK_OFFSETS).reshape(-1, 3)
        cells = cells[np.all(cells < np.asarray(self.occupancy.shape), axis=1)]
        hit = self.occupancy[cells[:, 0], cells[:, 1], cells[:, 2]] != free
        dist = self._box_distances(cells[hit], r, p)
        return min(bound, float(dist.min())) if len(dist) else bound

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: point lies in some closed occupied voxel (faces count as occupied)."""
        r = self.resolution
        shape = np.asarray(self.occupancy.shape)
        cand = np.floor(points / r).astype(np.int64)[:, :, None] + np.array([-1, 0, 1])
        p = points[:, :, None]
        in_grid = (cand >= 0) & (cand < shape[None, :, None])
        ok = in_grid & (cand * r <= p) & (p <= (cand + 1) * r)
        cand = np.clip(cand, 0, shape[None, :, None] - 1)
        hit = np.zeros(len(points), dtype=bool)
        for a in range(3):
            for b in range(3):
                for c in range(3):
                    m = ok[:, 0, a] & ok[:, 1, b] & ok[:, 2, c]
                    hit |= m & self.occupancy[cand[:, 0, a], cand[:, 1, b], cand[:, 2, c]]
        return hit

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact distance (N,) in m to the union's surface, negative inside; outside the grid
        is free."""
        inside = self.contains(points)
        out = np.empty(len(points))
        for n, (p, ins) in enumerate(zip(points, inside)):
            if ins:  # depth = distance to the nearest free voxel or to the grid's outside
                to_outside = float(np.minimum(p, self.extent - p).min())
                out[n] = -self._nearest(p, free=True, bound=to_outside)
            else:
                out[n] = self._nearest(p, free=False, bound=math.inf)
        return out

    def _exposed_faces(self, lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, int, int]]:
        """Faces of occupied voxels with index in [lo, hi) that touch a free cell (or the grid's
        outside), as (voxel indices (F, 3), axis, side +-1) groups: exactly the union's surface."""
        src_lo = np.maximum(lo - 1, 0)
        src_hi = np.minimum(hi + 1, self.occupancy.shape)
        sub = self.occupancy[tuple(slice(a, b) for a, b in zip(src_lo, src_hi))]
        padded = np.pad(sub, list(zip(src_lo - (lo - 1), hi + 1 - src_hi)))  # outside: free
        core = padded[1:-1, 1:-1, 1:-1]
        groups = []
        for axis in range(3):
            for side in (-1, 1):
                nb = [slice(1, -1)] * 3
                nb[axis] = slice(1 + side, padded.shape[axis] - 1 + side)
                groups.append((np.argwhere(core & ~padded[tuple(nb)]) + lo, axis, side))
        return groups

    def _face_samples(self, idx: np.ndarray, axis: int, side: int, spacing: float) -> np.ndarray:
        """(F, n*n, 3) centres of an n x n subdivision of each face, n = ceil(r / spacing)."""
        r = self.resolution
        n = max(1, math.ceil(r / spacing))
        frac = (np.arange(n) + 0.5) / n
        fu, fv = [f.ravel() for f in np.meshgrid(frac, frac, indexing='ij')]
        u, v = [a for a in range(3) if a != axis]
        pts = np.empty((len(idx), n * n, 3))
        pts[:, :, axis] = ((idx[:, axis] + (1 if side > 0 else 0)) * r)[:, None]
        pts[:, :, u] = (idx[:, u, None] + fu) * r
        pts[:, :, v] = (idx[:, v, None] + fv) * r
        return pts

    def surface_points(self, spacing: float) -> np.ndarray:
        """(M, 3) points on every exposed voxel face (face centres when spacing >= r)."""
        groups = self._exposed_faces(np.zeros(3, dtype=np.int64), np.asarray(self.occupancy.shape))
        return np.vstack([self._face_samples(i, a, s, spacing).reshape(-1, 3)
                          for i, a, s in groups])

    def points_within(self, center: np.ndarray, radius: float, spacing: float) -> np.ndarray:
        """Face samples within ``radius`` of ``center``, plus the closest point of each exposed
        face within range that has no sample in range, plus the exact closest surface point."""
        r = self.resolution
        shape = np.asarray(self.occupancy.shape)
        lo = np.clip(np.floor((center - radius) / r).astype(np.int64) - 1, 0, shape)
        hi = np.clip(np.floor((center + radius) / r).astype(np.int64) + 2, 0, shape)
        if np.any(lo >= hi):
            return np.empty((0, 3))
        out, best, best_d = [], None, math.inf
        for idx, axis, side in self._exposed_faces(lo, hi):
            if not len(idx):
                continue
            samples = self._face_samples(idx, axis, side, spacing)
            inside = np.linalg.norm(samples - center, axis=2) <= radius
            closest = np.clip(center, idx * r, (idx + 1) * r)
            closest[:, axis] = (idx[:, axis] + (1 if side > 0 else 0)) * r
            dist = np.linalg.norm(closest - center, axis=1)
            out.append(samples[inside])
            out.append(closest[(dist <= radius) & ~inside.any(axis=1)])
            k = int(np.argmin(dist))
            if dist[k] < best_d:
                best, best_d = closest[k], float(dist[k])
        if best is not None and best_d <= radius:
            out.append(best[None, :])
        return np.vstack(out) if out else np.empty((0, 3))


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

    def __repr__(self) -> str:
        return f'World({self.name!r}, {len(self.obstacles)} obstacles)'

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
        """Signed distance (m) of one point (3,)."""
        return float(self.signed_distance(p)[0])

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


# ----------------------------------------------------------------------------- loading

def _builtin_dir() -> Path:
    """Installed ``share/sim_pkg/worlds`` if the package is installed, else the source tree.

    ament_index raises OSError when no ROS workspace is sourced (AMENT_PREFIX_PATH unset).
    """
    source = Path(__file__).resolve().parent.parent / 'worlds'
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return source
    try:
        share = Path(get_package_share_directory('sim_pkg')) / 'worlds'
    except (PackageNotFoundError, OSError):
        return source
    return share if share.is_dir() else source


def builtin_world_names() -> list[str]:
    """Names accepted by ``load_world`` besides paths, e.g. ['city', 'empty', ...]."""
    return sorted(p.stem for p in _builtin_dir().glob('*.yaml'))


def load_world(name_or_path: str | Path, *, resolution: float = 1.0,
               seed: int | None = None) -> World:
    """Load a built-in world by name, or a ``.yaml`` world file, or a ``.3dmap`` voxel map.

    ``resolution`` (m per voxel) applies to ``.3dmap`` only; ``seed``, if given, replaces the
    file's seed of random generators so runs can be varied yet stay reproducible.
    """
    path = Path(name_or_path)
    if path.suffix == '.3dmap':
        return _load_3dmap(path, resolution)
    if path.suffix not in ('.yaml', '.yml') and len(path.parts) == 1:
        path = _builtin_dir() / f'{name_or_path}.yaml'
        if not path.is_file():
            raise FileNotFoundError(f'no built-in world {str(name_or_path)!r}; '
                                    f'built-ins: {builtin_world_names()}')
    return _load_yaml(path, seed)


class _Source:
    """Names the file being parsed in error messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, where: str, message: str) -> WorldFormatError:
        return WorldFormatError(f'{self.path}: {where}: {message}')

    def mapping(self, where: str, value: Any, required: tuple[str, ...],
                optional: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f'expected a mapping, got {value!r}')
        for key in value:
            if key not in required and key not in optional:
                allowed = ', '.join(required + optional)
                raise self.fail(where, f'unknown key {key!r} (allowed: {allowed})')
        for key in required:
            if key not in value:
                raise self.fail(where, f'missing key {key!r}')
        return value

    def numbers(self, where: str, value: Any, n: int) -> tuple[float, ...]:
        items = [value] if n == 1 else value
        if not isinstance(items, list) or len(items) != n or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in items):
            what = 'a finite number' if n == 1 else f'a list of {n} finite numbers'
            raise self.fail(where, f'expected {what}, got {value!r}')
        return tuple(float(v) for v in items)

    def number(self, where: str, value: Any) -> float:
        return self.numbers(where, value, 1)[0]

    def integer(self, where: str, value: Any) -> int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(where, f'expected an integer, got {value!r}')
        return value

    def range(self, where: str, value: Any) -> tuple[float, float]:
        lo, hi = self.numbers(where, value, 2)
        if not 0.0 < lo <= hi:
            raise self.fail(where, f'expected [min, max] with 0 < min <= max, got {value!r}')
        return lo, hi


_OBSTACLE_KEYS = {
    'box': (('center', 'size'), ('yaw',)),
    'sphere': (('center', 'radius'), ()),
    'cylinder': (('center', 'radius', 'z_min', 'z_max'), ()),
}


def _parse_obstacle(src: _Source, where: str, entry: Any) -> Obstacle:
    if not isinstance(entry, dict) or 'type' not in entry:
        raise src.fail(where, f"expected a mapping with a 'type' key, got {entry!r}")
    kind = entry['type']
    if kind not in _OBSTACLE_KEYS:
        allowed = ', '.join(_OBSTACLE_KEYS)
        raise src.fail(where, f'unknown obstacle type {kind!r} (allowed: {allowed})')
    required, optional = _OBSTACLE_KEYS[kind]
    where = f'{where} ({kind})'
    src.mapping(where, entry, ('type',) + required, optional)
    try:
        if kind == 'box':
            return Box(src.numbers(f'{where}.center', entry['center'], 3),
                       src.numbers(f'{where}.size', entry['size'], 3),
                       src.number(f'{where}.yaw', entry.get('yaw', 0.0)))
        if kind == 'sphere':
            return Sphere(src.numbers(f'{where}.center', entry['center'], 3),
                          src.number(f'{where}.radius', entry['radius']))
        return Cylinder(src.numbers(f'{where}.center', entry['center'], 2),
                        src.number(f'{where}.radius', entry['radius']),
                        src.number(f'{where}.z_min', entry['z_min']),
                        src.number(f'{where}.z_max', entry['z_max']))
    except WorldFormatError:
        raise
    except ValueError as err:
        raise src.fail(where, str(err)) from None


def _random_columns(src: _Source, spec: Any, seed: int | None) -> list[Cylinder]:
    """Vertical columns standing on the ground, placed by rejection sampling so that they keep
    ``keep_clear`` spheres free and are at least ``min_gap`` m apart (horizontal surface gap)."""
    where = 'world.random_columns'
    src.mapping(where, spec, ('count', 'seed', 'radius', 'height', 'region'),
                ('keep_clear', 'min_gap'))
    count = src.integer(f'{where}.count', spec['count'])
    if count < 0:
        raise src.fail(f'{where}.count', f'must be >= 0, got {count}')
    file_seed = src.integer(f'{where}.seed', spec['seed'])
    if file_seed < 0:
        raise src.fail(f'{where}.seed', f'must be >= 0, got {file_seed}')
    rng = np.random.default_rng(file_seed if seed is None else seed)
    r_lo, r_hi = src.range(f'{where}.radius', spec['radius'])
    h_lo, h_hi = src.range(f'{where}.height', spec['height'])
    region = src.mapping(f'{where}.region', spec['region'], ('min', 'max'))
    lo = np.array(src.numbers(f'{where}.region.min', region['min'], 2))
    hi = np.array(src.numbers(f'{where}.region.max', region['max'], 2))
    if not np.all(lo < hi):
        raise src.fail(f'{where}.region', f'min {lo.tolist()} must be < max {hi.tolist()}')
    keep = spec.get('keep_clear', [])
    if not isinstance(keep, list):
        raise src.fail(f'{where}.keep_clear', f'expected a list of [x, y, z, r], got {keep!r}')
    clear = [src.numbers(f'{where}.keep_clear[{i}]', k, 4) for i, k in enumerate(keep)]
    if any(c[3] < 0.0 for c in clear):
        raise src.fail(f'{where}.keep_clear', 'radii must be >= 0')
    min_gap = src.number(f'{where}.min_gap', spec.get('min_gap', 0.0))
    if min_gap < 0.0:
        raise src.fail(f'{where}.min_gap', f'must be >= 0, got {min_gap}')
    columns: list[Cylinder] = []
    xy = np.empty((0, 2))
    radii = np.empty(0)
    for _ in range(100 * count):
        if len(columns) == count:
            break
        c, rad, height = rng.uniform(lo, hi), rng.uniform(r_lo, r_hi), rng.uniform(h_lo, h_hi)
        col = Cylinder(c, rad, 0.0, height)
        if any(col.signed_distance(np.array([k[:3]]))[0] < k[3] for k in clear):
            continue
        if np.any(np.linalg.norm(xy - c, axis=1) - radii - rad < min_gap):
            continue
        columns.append(col)
        xy, radii = np.vstack([xy, c]), np.append(radii, rad)
    if len(columns) < count:
        raise src.fail(where, f'could only place {len(columns)} of {count} columns; '
                              'lower count or min_gap, or enlarge the region')
    return columns


def _load_yaml(path: Path, seed: int | None) -> World:
    src = _Source(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise src.fail('YAML', str(err)) from None
    doc = src.mapping('top level', doc, ('world',))
    w = src.mapping('world', doc['world'], ('bounds',),
                    ('name', 'description', 'start', 'goal', 'obstacles', 'random_columns'))
    name = w.get('name', path.stem)
    description = w.get('description', '')
    for key, value in (('name', name), ('description', description)):
        if not isinstance(value, str):
            raise src.fail(f'world.{key}', f'expected a string, got {value!r}')
    bounds = src.mapping('world.bounds', w['bounds'], ('min', 'max'))
    b_min = np.array(src.numbers('world.bounds.min', bounds['min'], 3))
    b_max = np.array(src.numbers('world.bounds.max', bounds['max'], 3))
    if not np.all(b_min < b_max):
        raise src.fail('world.bounds',
                       f'min {b_min.tolist()} must be < max {b_max.tolist()} on every axis')
    ends = {}
    for key in ('start', 'goal'):
        if key in w:
            p = np.array(src.numbers(f'world.{key}', w[key], 3))
            if np.any(p < b_min) or np.any(p > b_max):
                raise src.fail(f'world.{key}', f'{p.tolist()} is outside the bounds')
            ends[key] = p
    entries = w.get('obstacles', [])
    if not isinstance(entries, list):
        raise src.fail('world.obstacles', f'expected a list, got {entries!r}')
    obstacles = [_parse_obstacle(src, f'world.obstacles[{i}]', e) for i, e in enumerate(entries)]
    if 'random_columns' in w:
        obstacles += _random_columns(src, w['random_columns'], seed)
    return World(name, b_min, b_max, tuple(obstacles), ends.get('start'), ends.get('goal'),
                 description)


def _load_3dmap(path: Path, resolution: float) -> World:
    """Moving AI ``.3dmap``: header ``voxel X Y Z`` then one ``x y z`` line per blocked voxel."""
    resolution = _positive(resolution, 'resolution')
    src = _Source(path)
    header, _, body = path.read_bytes().partition(b'\n')
    words = header.split()
    if (len(words) != 4 or words[0] != b'voxel'
            or not all(w.isdigit() and int(w) > 0 for w in words[1:])):
        raise src.fail('line 1',
                       f"expected 'voxel X Y Z' with positive integers, got {header[:80]!r}")
    dims = np.array([int(w) for w in words[1:]])
    body = body.strip()
    try:
        flat = np.fromstring(body, dtype=np.int64, sep=' ') if body else np.empty(0, np.int64)
    except ValueError:
        raise src.fail('voxel lines', 'expected integer cell indices only') from None
    if flat.size % 3:
        raise src.fail('voxel lines',
                       f'{flat.size} indices is not a whole number of x y z triples')
    idx = flat.reshape(-1, 3)
    bad = np.flatnonzero(np.any((idx < 0) | (idx >= dims), axis=1))
    if bad.size:
        raise src.fail(f'voxel entry {bad[0] + 1}',
                       f'{idx[bad[0]].tolist()} is outside the grid {dims.tolist()}')
    occ = np.zeros(tuple(dims), dtype=bool)
    occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return World(path.stem, np.zeros(3), dims * resolution, (VoxelSet(occ, resolution),),
                 description=f'Moving AI voxel map {path.name}, {resolution} m per voxel')
