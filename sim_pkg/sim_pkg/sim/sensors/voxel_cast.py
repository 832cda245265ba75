"""Exact ray casting against a VoxelSet with empty-space skipping: the range to the first occupied
voxel along each ray, all rays of a scan advanced together in numpy.

A skip grid is built once per VoxelSet: per voxel, 255 when it is occupied, else the largest
level L <= MAX_LEVEL whose aligned block of 2^L voxels per edge around it holds no occupied
voxel (level 0: the voxel alone). Each step, every ray still going reads its cell's level and
jumps to where it leaves that block (a slab test, exact); at an occupied cell it has hit, at the
cell's entry range. Every cell the ray passes lies in a block it skipped (empty) or is visited,
so the first occupied cell is the one the cell-by-cell 3-D DDA (Amanatides & Woo 1987) finds, at
the same range; in open space a ray takes a few jumps instead of one step per cell. Where a ray
leaves a block through an edge or a corner (a tie of the slab exits) it enters the neighbours
one axis at a time, x before y before z, as the DDA does.

Frame: the VoxelSet's (map, ENU, origin at the grid corner), metres; inside, positions are in
voxel units (metres / resolution). Pure numpy (no rclpy).
"""
from __future__ import annotations

import weakref

import numpy as np

from sim_pkg.sim.worlds.voxel_set import VoxelSet

MAX_LEVEL = 6                 # the largest skipped block: 64 voxels per edge
OCCUPIED = 255                # the skip grid's value of an occupied voxel
_SKIP: 'weakref.WeakKeyDictionary[VoxelSet, np.ndarray]' = weakref.WeakKeyDictionary()


def skip_grid(vs: VoxelSet) -> np.ndarray:
    """The skip grid (module docstring), uint8, padded to whole blocks of 2^MAX_LEVEL voxels
    (the padding is free). Cached per VoxelSet (a voxel map does not move)."""
    if vs not in _SKIP:
        block = 1 << MAX_LEVEL
        shape = np.asarray(vs.occupancy.shape)
        padded = -(-shape // block) * block
        occ = np.zeros(tuple(padded), dtype=bool)
        occ[:shape[0], :shape[1], :shape[2]] = vs.occupancy
        pyramid = [occ]                 # level n: any voxel of the 2^n block occupied
        for _ in range(MAX_LEVEL):
            g = pyramid[-1]
            g = g[0::2] | g[1::2]
            g = g[:, 0::2] | g[:, 1::2]
            pyramid.append(g[:, :, 0::2] | g[:, :, 1::2])
        # from the coarsest level down: a block's level is the coarsest empty one around it
        level = np.where(pyramid[MAX_LEVEL], 0, MAX_LEVEL).astype(np.uint8)
        for n in range(MAX_LEVEL - 1, -1, -1):
            m = pyramid[n].shape
            fine = np.empty(m, dtype=np.uint8)
            fine.reshape(m[0] // 2, 2, m[1] // 2, 2, m[2] // 2, 2)[...] = \
                level[:, None, :, None, :, None]
            if n:
                fine[(fine == 0) & ~pyramid[n]] = n
            level = fine
        skip = level
        skip[occ] = OCCUPIED
        _SKIP[vs] = skip
    return _SKIP[vs]


def _on_boundary(c: np.ndarray, t: np.ndarray, o: float, inv: np.ndarray, up: np.ndarray,
                 after_exit: np.ndarray) -> np.ndarray:
    """The cell along one axis at range t of rays whose position there lies on (or within
    rounding of) a voxel boundary of that axis, as the DDA has it: a boundary crossed at t
    counts as crossed when this axis comes before the exit axis (x before y before z), and not
    yet when after it. Crossing times use the same formula as the block exits, so ties are
    exact; c is the floor of the position (one cell off at most)."""
    s = 2 * up - 1
    with np.errstate(invalid='ignore'):
        entry = (c + 1 - up - o) * inv                # the ray enters cell c along this axis
        following = (c + s + 1 - up - o) * inv        # and enters c + s
        back = np.where(after_exit, entry >= t, entry > t)
        on = np.where(after_exit, following < t, following <= t)
    return c - s * back + s * (on & ~back)


def voxel_ranges(vs: VoxelSet, origin: np.ndarray, dirs: np.ndarray, max_range: float
                 ) -> np.ndarray:
    """(N,) range [m] from ``origin`` (3,) along each unit direction (N, 3) to the first
    occupied voxel of ``vs`` (its entry face; faces are occupied), inf when there is none
    within ``max_range`` (outside the grid is free)."""
    r = vs.resolution
    skip = skip_grid(vs)
    flat_skip = skip.reshape(-1)
    s0, s1 = skip.shape[1] * skip.shape[2], skip.shape[2]
    shape = np.asarray(vs.occupancy.shape)
    o = np.asarray(origin, dtype=np.float64).reshape(3) / r
    d = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    out = np.full(len(d), np.inf)
    n = len(d)
    # per ray, rows: t [m], limit [m], d (3) [voxels / m], inv = 1 / d (3) [m / voxel], and
    # cell (3), up (3: d >= 0, a parallel axis counts as upward: it is never left), ray index
    real = np.empty((8, n))
    ints = np.empty((7, n), dtype=np.int64)
    if np.all((o >= 0.0) & (o < shape)):          # the sensor in the grid: every ray from t = 0
        real[0] = 0.0
        real[1] = max_range
        ints[:3] = np.floor(o).astype(np.int64)[:, None]
        ints[6] = np.arange(n)
        dt = np.ascontiguousarray(d.T)
    else:                                         # from where each ray enters the grid
        with np.errstate(divide='ignore', invalid='ignore'):
            a = -o / d * r
            b = (shape - o) / d * r
        parallel = d == 0.0
        inside = (o >= 0.0) & (o <= shape)
        t0 = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(a, b)).max(axis=1)
        t1 = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(a, b)).min(axis=1)
        t = np.maximum(t0, 0.0)
        idx = np.flatnonzero(t <= np.minimum(t1, max_range))
        real, ints, dt, t = real[:, :len(idx)], ints[:, :len(idx)], d[idx].T, t[idx]
        real[0] = t
        real[1] = max_range
        ints[:3] = np.clip(np.floor(o[:, None] + t * (dt / r)).astype(np.int64), 0,
                           shape[:, None] - 1)
        ints[6] = idx
    np.divide(dt, r, out=real[2:5])
    with np.errstate(divide='ignore'):
        np.divide(1.0, real[2:5], out=real[5:8])      # +inf on a parallel axis
    ints[3:6] = real[2:5] >= 0.0
    while ints.shape[1]:
        cx, cy, cz = ints[0], ints[1], ints[2]
        level = flat_skip[cx * s0 + cy * s1 + cz]
        hit = level == OCCUPIED
        if hit.any():
            out[ints[6, hit]] = real[0, hit]
            keep = np.flatnonzero(~hit)
            real, ints, level = real.take(keep, axis=1), ints.take(keep, axis=1), level[keep]
            if not ints.shape[1]:
                break
            cx, cy, cz = ints[0], ints[1], ints[2]
        level = level.astype(np.int64)
        size = np.left_shift(1, level)
        lo = [(c >> level) << level for c in (cx, cy, cz)]
        bound = [lo[k] + size * ints[3 + k] for k in range(3)]
        ts = [(bound[k] - o[k]) * real[5 + k] for k in range(3)]
        t = np.fmin(np.fmin(ts[0], ts[1]), ts[2])
        ex = ts[0] == t
        ey = (ts[1] == t) & ~ex
        ez = ~(ex | ey)
        exit_axis = np.where(ex, 0, np.where(ey, 1, 2))
        new = np.empty((3, len(t)), dtype=np.int64)
        for k, e in enumerate((ex, ey, ez)):
            pos = o[k] + t * real[2 + k]
            c = np.floor(pos).astype(np.int64)
            edge = np.flatnonzero((np.abs(pos - np.rint(pos)) < 1e-9) & ~e)
            if len(edge):
                c[edge] = _on_boundary(c[edge], t[edge], o[k], real[5 + k, edge],
                                       ints[3 + k, edge], exit_axis[edge] < k)
            np.maximum(c, lo[k], out=c)              # within the block left (rounding)
            np.minimum(c, lo[k] + size - 1, out=c)
            new[k] = np.where(e, bound[k] + ints[3 + k] - 1, c)
        go = (t <= real[1]) & (new[0].view(np.uint64) < shape[0]) \
            & (new[1].view(np.uint64) < shape[1]) & (new[2].view(np.uint64) < shape[2])
        real[0] = t
        ints[:3] = new
        if not go.all():
            keep = np.flatnonzero(go)
            real, ints = real.take(keep, axis=1), ints.take(keep, axis=1)
    return out
