"""Exact line of sight between two cell centres on a voxel grid (supercover, no corner cutting).

Definition: the segment between the centres of cells a and b is *visible* iff every voxel
whose closed box the segment touches is free -- including voxels touched only along an
edge or at a corner.  With this rule a 26-neighbour move is visible exactly when the
no-corner-cutting rule allows it, so grid moves and any-angle shortcuts obey one rule.

Exact arithmetic: with d = b - a (integers) the segment p(t) = a + 1/2 + t d crosses the
planes of axis i at t = (2j + 1) / (2 |d_i|), j = 0 .. |d_i| - 1, independent of where
the segment is.  Multiplying by 2 P with P = prod(|d_i| != 0) turns every crossing time
into the integer key (2j + 1) * P / |d_i|, so simultaneous crossings (segment through a
voxel edge or corner) are detected by integer equality, never by float tolerance.
Walking the sorted crossings cell by cell visits every voxel the segment passes through;
at a crossing shared by 2 (3) axes the segment touches all 4 (8) voxels around that
edge (corner), and the ones the walk skips are checked explicitly.

Implementations of the same walk: a scalar integer stepper (fast for short segments,
no numpy call overhead), a numpy one (argsort of the crossing keys + cumulative sum of
flat-index steps; fast for long segments), and an optional compiled copy of the scalar
stepper (``_los.c``, built as the extension ``planner_pkg._los``; faster per call, the
gain growing with the segment length: planner_pkg/README.md).  All run
on a ``SearchGrid`` (padded flat bytes), with flat node indices or padded coordinates.
``make_visible_fn`` returns the fastest one available; the pure-Python pair is the
reference, and setting the environment variable ``PLANNER_PKG_PURE_PYTHON=1`` before the
import disables the compiled kernel (for comparisons).
"""
from __future__ import annotations

import os
from typing import Callable

import numpy as np

from core_pkg.geometry.arrays import sorted_unique
from planner_pkg.search_grid import SearchGrid

try:  # optional compiled kernel (see module docstring)
    from planner_pkg._los import visible as _visible_c
except ImportError:  # not built: pure Python
    _visible_c = None
if os.environ.get('PLANNER_PKG_PURE_PYTHON'):
    _visible_c = None

#: which line-of-sight implementation the planners use: 'c' or 'python'
BACKEND = 'python' if _visible_c is None else 'c'

#: segments with more plane crossings than this use the numpy walk
NUMPY_MIN_CROSSINGS = 150  # measured crossover: scalar ~0.3 us/crossing, numpy ~45 us flat
_INF = 1 << 62


def _visible_scalar(blk, sx, sy, x0, y0, z0, x1, y1, z1):
    dx = x1 - x0
    dy = y1 - y0
    dz = z1 - z0
    ax = dx if dx >= 0 else -dx
    ay = dy if dy >= 0 else -dy
    az = dz if dz >= 0 else -dz
    tx = sx if dx > 0 else -sx
    ty = sy if dy > 0 else -sy
    tz = 1 if dz > 0 else -1
    p = (ax or 1) * (ay or 1) * (az or 1)
    # next crossing key per axis, its increment, and remaining crossings
    if ax:
        ix = 2 * (p // ax)
        kx = ix >> 1
    else:
        ix = 0
        kx = _INF
    if ay:
        iy = 2 * (p // ay)
        ky = iy >> 1
    else:
        iy = 0
        ky = _INF
    if az:
        iz = 2 * (p // az)
        kz = iz >> 1
    else:
        iz = 0
        kz = _INF
    endx = kx + ix * (ax - 1) if ax else _INF
    endy = ky + iy * (ay - 1) if ay else _INF
    endz = kz + iz * (az - 1) if az else _INF
    cur = x0 * sx + y0 * sy + z0
    if blk[cur]:
        return False
    while True:
        m = kx if kx < ky else ky
        if kz < m:
            m = kz
        if m == _INF:
            return True
        if kx == m:
            if ky == m:
                if kz == m:  # through a voxel corner: all 7 other voxels of the 2x2x2 block
                    if (blk[cur + tx] or blk[cur + ty] or blk[cur + tz] or blk[cur + tx + ty]
                            or blk[cur + tx + tz] or blk[cur + ty + tz]
                            or blk[cur + tx + ty + tz]):
                        return False
                    cur += tx + ty + tz
                    kz = kz + iz if kz != endz else _INF
                else:  # through an x-y edge
                    if blk[cur + tx] or blk[cur + ty] or blk[cur + tx + ty]:
                        return False
                    cur += tx + ty
                ky = ky + iy if ky != endy else _INF
            elif kz == m:  # x-z edge
                if blk[cur + tx] or blk[cur + tz] or blk[cur + tx + tz]:
                    return False
                cur += tx + tz
                kz = kz + iz if kz != endz else _INF
            else:
                cur += tx
                if blk[cur]:
                    return False
            kx = kx + ix if kx != endx else _INF
        elif ky == m:
            if kz == m:  # y-z edge
                if blk[cur + ty] or blk[cur + tz] or blk[cur + ty + tz]:
                    return False
                cur += ty + tz
                kz = kz + iz if kz != endz else _INF
            else:
                cur += ty
                if blk[cur]:
                    return False
            ky = ky + iy if ky != endy else _INF
        else:
            cur += tz
            if blk[cur]:
                return False
            kz = kz + iz if kz != endz else _INF


def _crossings(d, strides):
    """Sorted crossing keys and the step (per-axis vector or flat offset) taken at each."""
    ad = [abs(v) for v in d]
    p = 1
    for a in ad:
        if a:
            p *= a
    keys = []
    steps = []
    for a, v, s in zip(ad, d, strides):
        if a:
            keys.append(np.arange(1, 2 * a, 2, dtype=np.int64) * (p // a))
            steps.append(np.full(a, s if v > 0 else -s, dtype=np.int64))
    keys = np.concatenate(keys)
    steps = np.concatenate(steps)
    order = np.argsort(keys, kind='stable')
    return keys[order], steps[order]


def _tie_extras(ks, st, cells):
    """Flat indices of the voxels touched at edge/corner crossings that the walk skips."""
    tie = ks[1:] == ks[:-1]
    if not tie.any():
        return None
    q = np.flatnonzero(tie) + 1           # events that share their key with the previous one
    prev = cells - st                     # cell before each event
    third = np.zeros(q.size, dtype=bool)  # q is the 3rd event of a corner crossing
    ok = q >= 2
    third[ok] = tie[q[ok] - 2]
    gs = q - 1 - third                    # first event of q's group
    extra = [prev[gs] + st[q]]
    if third.any():
        q3 = q[third]
        extra.append(prev[q3 - 2] + st[q3 - 2] + st[q3])
        extra.append(prev[q3 - 2] + st[q3 - 1] + st[q3])
    return np.concatenate(extra)


def _visible_numpy(arr, sx, sy, x0, y0, z0, x1, y1, z1):
    start = x0 * sx + y0 * sy + z0
    if x0 == x1 and y0 == y1 and z0 == z1:
        return not arr[start]
    ks, st = _crossings((x1 - x0, y1 - y0, z1 - z0), (sx, sy, 1))
    cells = start + np.cumsum(st)
    if arr[start] or arr[cells].any():
        return False
    extra = _tie_extras(ks, st, cells)
    return extra is None or not arr[extra].any()


def make_visible_fn(grid: SearchGrid, padded: bool = True) -> Callable[..., bool]:
    """Fastest available ``vis(x0, y0, z0, x1, y1, z1) -> bool`` bound to a SearchGrid.

    Coordinates are padded local ones (``padded=True``) or unpadded cells (adds 1).
    """
    blk, arr, sx, sy = grid.blk, grid.arr, grid.sx, grid.sy
    if _visible_c is not None:
        if padded:
            def vis(x0, y0, z0, x1, y1, z1):
                return _visible_c(blk, sx, sy, x0, y0, z0, x1, y1, z1)
        else:
            def vis(x0, y0, z0, x1, y1, z1):
                return _visible_c(blk, sx, sy, x0 + 1, y0 + 1, z0 + 1, x1 + 1, y1 + 1, z1 + 1)
        return vis
    o = 0 if padded else 1

    def vis(x0, y0, z0, x1, y1, z1):
        if abs(x1 - x0) + abs(y1 - y0) + abs(z1 - z0) > NUMPY_MIN_CROSSINGS:
            return _visible_numpy(arr, sx, sy, x0 + o, y0 + o, z0 + o, x1 + o, y1 + o, z1 + o)
        return _visible_scalar(blk, sx, sy, x0 + o, y0 + o, z0 + o, x1 + o, y1 + o, z1 + o)
    return vis


def visible(grid: SearchGrid, n0: int, n1: int) -> bool:
    """Line of sight between two flat nodes of a SearchGrid (for one-off checks; searches
    bind ``make_visible_fn`` once)."""
    sx = grid.sx
    sy = grid.sy
    x0, r = divmod(n0, sx)
    y0, z0 = divmod(r, sy)
    x1, r = divmod(n1, sx)
    y1, z1 = divmod(r, sy)
    return make_visible_fn(grid)(x0, y0, z0, x1, y1, z1)


def supercover(c0: tuple, c1: tuple) -> list:
    """All voxels (K, 3) int64 touched by the segment between the centres of cells c0 and c1.

    Same exact walk as the visibility test, on 3D integer coordinates; includes both end
    cells, unique rows, in no particular order.  Used to build corridors and in tests.
    """
    c0 = np.asarray(c0, dtype=np.int64).reshape(3)
    c1 = np.asarray(c1, dtype=np.int64).reshape(3)
    if np.array_equal(c0, c1):
        return c0[None].copy()
    # encode cells in a temporary flat index over the segment's bounding box
    lo = np.minimum(c0, c1) - 1
    ext = np.abs(c1 - c0) + 3
    sx, sy = int(ext[1] * ext[2]), int(ext[2])
    start = int((c0 - lo) @ np.array([sx, sy, 1]))
    ks, st = _crossings(tuple(int(v) for v in (c1 - c0)), (sx, sy, 1))
    cells = start + np.cumsum(st)
    extra = _tie_extras(ks, st, cells)
    flat = np.concatenate(([start], cells) if extra is None else ([start], cells, extra))
    flat = sorted_unique(flat)
    x, r = np.divmod(flat, sx)
    y, z = np.divmod(r, sy)
    return np.stack([x, y, z], axis=1) + lo

