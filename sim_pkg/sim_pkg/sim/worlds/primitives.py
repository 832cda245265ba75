"""World primitives: solid boxes, spheres and vertical cylinders with exact signed distance,
closest surface points and surface samples.

Every coordinate is in the ROS ``map`` frame, REP-103 ENU (x east, y north, z up), in metres.
Pure numpy (no rclpy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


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
