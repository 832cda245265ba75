"""VoxelSet: a union of solid cubes on a regular grid (a Moving AI ``.3dmap``), with exact
distance queries that only scan a neighbourhood of the query, and surface samples.

Frame: map (ENU), metres, origin at the grid corner. Pure numpy (no rclpy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable

import numpy as np

from sim_pkg.sim.worlds.primitives import _positive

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

