"""Point clouds to voxel keys without per-point Python and without a full float64 copy.

Why: a map_cloud of millions of points was read into a float64 (N, 3) array (plus the
structured copy of the message buffer and the filtered copies), then encoded, sorted and merged:
about 150 bytes per point at the peak.  Here the message buffer is viewed in place (numpy
structured view, no copy) and converted in chunks of ``CHUNK`` points (float64 only while a
chunk is encoded, the same arithmetic as ``encode``, so the keys are exactly those of the point
path) into int32 voxel indices, deduplicated through a bitmap over their box (``voxelize``):
about 17 bytes per point plus one byte per cell of the cloud's box.

Keys: the voxel of a point p (m, map frame) at ``resolution`` is ``floor(p / resolution)`` per
axis, a lattice anchored at the map origin; the three indices (offset by 2**20, 21 bits each)
are packed into one int64, so sets of voxels are sorted int64 arrays.

No ROS imports: the node passes the PointCloud2 fields as plain values (``xyz_layout``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from core_pkg.geometry.arrays import merge_unique, sorted_unique

KEY_OFFSET = 1 << 20           # voxel keys: 21 bits per axis in one int64
_MASK = (1 << 21) - 1
CHUNK = 1 << 18                # points converted to float64 at once (6 MB per chunk)
#: sensor_msgs/PointField datatypes read by the fast path (checked against the message by a test)
FLOAT32 = 7
FLOAT64 = 8
_TYPES = {FLOAT32: 'f4', FLOAT64: 'f8'}


def encode(points: np.ndarray, resolution: float) -> np.ndarray:
    """Voxel keys (int64, one per row) of finite float64 points (N, 3) m."""
    idx = np.floor(points / resolution).astype(np.int64)
    idx += KEY_OFFSET
    return (idx[:, 0] << 42) | (idx[:, 1] << 21) | idx[:, 2]


def decode(keys: np.ndarray, resolution: float) -> np.ndarray:
    """Centres (N, 3) m of the voxels of `keys`."""
    idx = np.stack([(keys >> 42) & _MASK, (keys >> 21) & _MASK, keys & _MASK], axis=1)
    return (idx - KEY_OFFSET + 0.5) * resolution


@dataclass(frozen=True)
class CloudLayout:
    """Where x, y, z sit in a PointCloud2 buffer (all three of one float type)."""

    count: int                 # points (width * height)
    point_step: int            # bytes per point
    offsets: tuple             # byte offsets of x, y, z in a point
    dtype: str                 # numpy type of the three fields, with byte order ('<f4', ...)


@dataclass(frozen=True)
class VoxelBatch:
    """The voxels of one cloud: sorted unique keys, and how many points were read / dropped."""

    keys: np.ndarray
    points: int                # finite points read
    far: int                   # finite points dropped for a coordinate beyond max_extent


def xyz_layout(fields: list, point_step: int, row_step: int, width: int, height: int,
               is_bigendian: bool, data_size: int) -> Optional[CloudLayout]:
    """The layout of a PointCloud2 whose x, y, z are FLOAT32 or FLOAT64 fields (one type) in
    densely packed rows; None for anything else (the caller then reads it the general way,
    which also reports malformed clouds). `fields`: (name, offset, datatype, count) tuples."""
    by_name = {f[0]: f for f in fields}
    if any(n not in by_name for n in 'xyz'):
        return None
    types = {by_name[n][2] for n in 'xyz'}
    if len(types) != 1 or not types <= set(_TYPES) or any(by_name[n][3] != 1 for n in 'xyz'):
        return None
    dtype = ('>' if is_bigendian else '<') + _TYPES[types.pop()]
    size = np.dtype(dtype).itemsize
    offsets = tuple(int(by_name[n][1]) for n in 'xyz')
    count = int(width) * int(height)
    if (point_step <= 0 or any(o < 0 or o + size > point_step for o in offsets)
            or row_step != width * point_step or data_size < count * point_step):
        return None
    return CloudLayout(count, int(point_step), offsets, dtype)


def voxelize(data, layout: CloudLayout, resolution: float, max_extent: float) -> VoxelBatch:
    """Voxel keys of the finite points of a cloud buffer (bytes-like, read in place), without
    those with a coordinate beyond `max_extent` m. Pure: safe to run in a worker thread.

    Pass 1 (chunks of ``CHUNK`` points) turns each coordinate into its voxel index (float64
    division and floor, as ``encode``) stored as int32, and the box of the indices; pass 2
    writes the points into a bitmap over that box, whose set bits in C order are the sorted
    unique keys (no sort of N keys). A box much larger than the cloud (sparse outliers) falls
    back to sorting the keys."""
    n = layout.count
    if n == 0:
        return VoxelBatch(np.zeros(0, dtype=np.int64), 0, 0)
    view = np.frombuffer(data, dtype=np.uint8, count=n * layout.point_step)
    fields = np.dtype({'names': ['x', 'y', 'z'], 'formats': [layout.dtype] * 3,
                       'offsets': list(layout.offsets), 'itemsize': layout.point_step})
    rec = view.view(fields)
    idx = np.empty((n, 3), dtype=np.int32)
    ok = np.ones(n, dtype=bool)
    finite = np.ones(n, dtype=bool)
    limit = np.float64(max_extent)
    tmp = np.empty(min(CHUNK, n), dtype=np.float64)
    lo = np.full(3, np.iinfo(np.int32).max, dtype=np.int64)
    hi = np.full(3, np.iinfo(np.int32).min, dtype=np.int64)
    for i in range(0, n, CHUNK):
        j = min(n, i + CHUNK)
        t = tmp[:j - i]
        for k, name in enumerate('xyz'):
            col = rec[name][i:j]
            finite[i:j] &= np.isfinite(col)
            ok[i:j] &= np.abs(col, dtype=np.float64) <= limit        # False for NaN and inf
            np.divide(col, resolution, out=t, dtype=np.float64)
            np.floor(t, out=t)
            t[~ok[i:j]] = 0.0                                        # keep the cast defined
            idx[i:j, k] = t
        sel = idx[i:j][ok[i:j]]
        if len(sel):
            lo = np.minimum(lo, sel.min(axis=0))
            hi = np.maximum(hi, sel.max(axis=0))
    read = int(finite.sum())
    near = int(ok.sum())
    if near == 0:
        return VoxelBatch(np.zeros(0, dtype=np.int64), read, read - near)
    dims = hi - lo + 1
    cells = int(np.prod(dims))
    if cells <= max(8 * n, 1 << 24):
        bitmap = np.zeros(cells, dtype=bool)
        for i in range(0, n, CHUNK):
            sel = (idx[i:i + CHUNK][ok[i:i + CHUNK]] - lo).astype(np.int64)
            bitmap[(sel[:, 0] * dims[1] + sel[:, 1]) * dims[2] + sel[:, 2]] = True
        flat = np.flatnonzero(bitmap)
        del bitmap
        x, r = np.divmod(flat, dims[1] * dims[2])
        y, z = np.divmod(r, dims[2])
        keys = (((x + (lo[0] + KEY_OFFSET)) << 42) | ((y + (lo[1] + KEY_OFFSET)) << 21)
                | (z + (lo[2] + KEY_OFFSET)))
    else:
        parts = []
        for i in range(0, n, CHUNK):
            sel = idx[i:i + CHUNK][ok[i:i + CHUNK]].astype(np.int64) + KEY_OFFSET
            parts.append(sorted_unique((sel[:, 0] << 42) | (sel[:, 1] << 21) | sel[:, 2]))
        keys = sorted_unique(np.concatenate(parts))
    return VoxelBatch(keys, read, read - near)


def points_batch(points: np.ndarray, resolution: float, max_extent: float) -> VoxelBatch:
    """``voxelize`` for points already in an (N, 3) array (m): the same keys and counts."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    finite = np.isfinite(pts).all(axis=1)
    near = finite & (np.abs(pts) <= max_extent).all(axis=1)
    keys = sorted_unique(encode(pts[near], resolution))
    return VoxelBatch(keys, int(finite.sum()), int((finite & ~near).sum()))


class KeySet:
    """A growing set of voxel keys: a big sorted array plus a small sorted one of recent keys,
    merged when the small one passes 1/16 of the big one, so adding n keys to a set of M costs
    O(n log M) amortised instead of a re-sort of all M (obstacle clouds arriving at 100 Hz)."""

    def __init__(self) -> None:
        self._main = np.zeros(0, dtype=np.int64)
        self._recent = np.zeros(0, dtype=np.int64)
        self.lo = None                 # per-axis min / max voxel index of the set (int64 (3,))
        self.hi = None

    def __len__(self) -> int:
        return len(self._main) + len(self._recent)

    @staticmethod
    def _member(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
        if not len(sorted_keys):
            return np.zeros(len(keys), dtype=bool)
        pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
        return sorted_keys[pos] == keys

    def add(self, keys: np.ndarray) -> np.ndarray:
        """Add sorted unique `keys`; returns those that were not in the set yet (sorted)."""
        new = keys[~(self._member(self._main, keys) | self._member(self._recent, keys))]
        if not len(new):
            return new
        self._recent = merge_unique(self._recent, new)
        if len(self._recent) > max(4096, len(self._main) // 16):
            self._main = merge_unique(self._main, self._recent)
            self._recent = np.zeros(0, dtype=np.int64)
        idx = np.stack([(new >> 42) & _MASK, (new >> 21) & _MASK, new & _MASK], axis=1)
        lo, hi = idx.min(axis=0), idx.max(axis=0)
        self.lo = lo if self.lo is None else np.minimum(self.lo, lo)
        self.hi = hi if self.hi is None else np.maximum(self.hi, hi)
        return new

    def keys(self) -> np.ndarray:
        """All keys, sorted."""
        if len(self._recent):
            self._main = merge_unique(self._main, self._recent)
            self._recent = np.zeros(0, dtype=np.int64)
        return self._main

    def box(self, resolution: float) -> Optional[np.ndarray]:
        """Centres (2, 3) m of the voxels at the min and max corner of the set's box; None if
        empty."""
        if self.lo is None:
            return None
        return (np.stack([self.lo, self.hi]) - KEY_OFFSET + 0.5) * resolution
