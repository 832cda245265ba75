"""Exact Euclidean distance transform of a 3D boolean grid (numpy only, no scipy).

Why: obstacle inflation by a safety margin must be a Euclidean ball, not a cube, and the
distance field is also useful for clearance costs later.  Algorithm: Felzenszwalb &
Huttenlocher (2012), "Distance Transforms of Sampled Functions": the squared EDT is
separable, so it is one exact 1D pass per axis.  The first pass (binary input) is a
nearest-True scan done with cumulative max/min; the next two passes compute the lower
envelope of parabolas, vectorised across all rows at once: every row keeps its own stack
of parabolas in a (length, rows) array with a per-row stack pointer, the transform axis
first so that rows are contiguous in memory.  Rows without any finite value are skipped
and rows are processed in chunks to bound the temporaries.

Units: cells.  Values are squared distances between cell centres (integers, exact in
float32 below 2**24).  ``grid.py`` converts to metres.
"""
from __future__ import annotations

from typing import Optional
import numpy as np

#: Stand-in for +inf that keeps the parabola-intersection arithmetic finite.
BIG = 1e20

_CHUNK_ELEMS = 1 << 22  # length*rows handled at once (temporaries of a few x 32 MB)


def _envelope(f_cols):
    """Exact 1D squared distance transform of every column of ``f_cols`` (n, m) float64.

    Returns d[p, r] = min_q f[q, r] + (p - q)**2.
    """
    n, m = f_cols.shape
    if n == 1:
        return f_cols.copy()
    g = (f_cols + (np.arange(n, dtype=np.float64) ** 2)[:, None]).ravel()  # f(q) + q^2
    ar = np.arange(m, dtype=np.int64)
    v = np.zeros(n * m, dtype=np.int64)            # v[k*m + r]: k-th parabola apex of row r
    z = np.empty((n + 1) * m, dtype=np.float64)    # z[k*m + r]: left boundary of parabola k
    z[:m] = -np.inf
    z[m:2 * m] = np.inf
    k = np.zeros(m, dtype=np.int64)                # stack top per row
    for q in range(1, n):
        gq = g[q * m:(q + 1) * m]
        idx = k * m + ar
        vk = v[idx]
        s = (gq - g[vk * m + ar]) / (2.0 * (q - vk))
        pop = s <= z[idx]
        if pop.any():  # pop the parabolas hidden by q, only on rows that still pop
            rows = np.flatnonzero(pop)
            while True:
                k[rows] -= 1
                idx_r = k[rows] * m + rows
                vk_r = v[idx_r]
                s_r = (gq[rows] - g[vk_r * m + rows]) / (2.0 * (q - vk_r))
                s[rows] = s_r
                pop = s_r <= z[idx_r]
                if not pop.any():
                    break
                rows = rows[pop]
        k += 1
        idx = k * m + ar
        v[idx] = q
        z[idx] = s
        z[idx + m] = np.inf
    out = np.empty((n, m), dtype=np.float64)
    f = f_cols.ravel()
    k[:] = 0
    for q in range(n):
        adv = z[(k + 1) * m + ar] < q
        if adv.any():  # move to the parabola whose interval contains q
            rows = np.flatnonzero(adv)
            while True:
                k[rows] += 1
                adv = z[(k[rows] + 1) * m + rows] < q
                if not adv.any():
                    break
                rows = rows[adv]
        vk = v[k * m + ar]
        out[q] = (q - vk) ** 2 + f[vk * m + ar]
    return out


def _binary_pass(mask_cols):
    """Squared 1D distance to the nearest True along axis 0 of ``mask_cols`` (n, m)."""
    n = mask_cols.shape[0]
    pos = np.arange(n, dtype=np.int64)[:, None]
    far = 4 * n + 4
    prev = np.maximum.accumulate(np.where(mask_cols, pos, -far), axis=0)
    nxt = np.minimum.accumulate(np.where(mask_cols, pos, far)[::-1], axis=0)[::-1]
    d = np.minimum(pos - prev, nxt - pos).astype(np.float64)
    out = d * d
    out[d > 2 * n] = BIG
    return out.astype(np.float32)


def _parabola_pass(cols, max_sq):
    """Envelope pass on float32 (n, m) columns, skipping columns with no value <= max_sq."""
    n, m = cols.shape
    out = np.full((n, m), np.float32(BIG), dtype=np.float32)
    if max_sq is not None:
        cols = np.where(cols <= max_sq, cols, np.float32(BIG))
    live = np.flatnonzero((cols < BIG / 2).any(axis=0))
    step = max(1, _CHUNK_ELEMS // n)
    for c0 in range(0, live.size, step):
        sel = live[c0:c0 + step]
        out[:, sel] = _envelope(cols[:, sel].astype(np.float64))
    return out


def squared_edt(mask: np.ndarray, max_sq: Optional[float] = None) -> np.ndarray:
    """Squared Euclidean distance (cells^2) from each cell centre to the nearest True cell centre.

    True cells get 0.  Without any True cell every value is BIG (treat ``>= BIG/2`` as
    infinite).  ``max_sq`` (cells^2): if given, values are exact only where they are
    ``<= max_sq`` and are merely guaranteed ``> max_sq`` elsewhere -- enough for inflation
    and much faster on sparse maps (columns far from every obstacle are skipped).  This is
    exact because a minimiser of a value <= max_sq only uses inputs <= max_sq.
    Returns a C-contiguous float32 array of ``mask.shape``.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 3:
        raise ValueError('squared_edt expects a 3D array')
    nx, ny, nz = mask.shape
    if mask.size == 0:
        return np.zeros(mask.shape, dtype=np.float32)
    # pass 1 along x: (nx, ny*nz) columns are the natural C layout
    f = _binary_pass(mask.reshape(nx, ny * nz)).reshape(nx, ny, nz)
    # pass 2 along y: bring y first
    cols = np.ascontiguousarray(f.transpose(1, 0, 2)).reshape(ny, nx * nz)
    f = _parabola_pass(cols, max_sq).reshape(ny, nx, nz).transpose(1, 0, 2)
    # pass 3 along z
    cols = np.ascontiguousarray(f.transpose(2, 0, 1)).reshape(nz, nx * ny)
    f = _parabola_pass(cols, max_sq).reshape(nz, nx, ny).transpose(1, 2, 0)
    return np.ascontiguousarray(f)
