"""Probabilistic occupancy in log-odds per voxel, updated by casting each return's ray.

OctoMap's sensor model (Hornung et al. 2013, Eq. (2)-(3)): a voxel's occupancy probability p is
kept as its log-odds L = ln(p / (1 - p)) (0 = never observed, p = 0.5). A scan from the sensor
origin o with returns p_i updates, once per scan and voxel,

- the voxels a ray o -> p_i crosses before its end voxel towards free: L += l_miss,
- the end voxel of every ray towards occupied: L += l_hit (a voxel that is both an end and a
  crossed voxel in the same scan is a hit, as in OctoMap),

with l = ln(P / (1 - P)) of the hit / miss probabilities, then clamped to [l_min, l_max] so that
a voxel can change state again after a bounded number of contradicting scans (a stray return is
cleared by the next rays through it; an obstacle that moved is cleared where the sensor sees
through its old place). A voxel is occupied iff L >= l_occ, known free iff L <= l_free.

The rays are walked with the 3-D DDA of Amanatides & Woo (1987), vectorised over the rays: every
iteration steps every unfinished ray by one voxel across the nearest voxel boundary, so a ray from
cell a to cell b visits exactly |b - a|_1 + 1 voxels (face-connected). Rays are clipped to the
grid's box; a ray whose end lies outside clears up to the box face and marks no hit.
Frame: map (ENU), metres; voxels as ``grid.py`` (origin = min corner, cell = floor).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core_pkg.geometry.errors import InvalidInputError


def logit(p: float) -> float:
    """ln(p / (1 - p)) of a probability 0 < p < 1."""
    return float(np.log(p / (1.0 - p)))


@dataclass(frozen=True)
class SensorModel:
    """OctoMap's hit 0.7, miss 0.4 and lower clamp 0.1192, except: occupied from p >= 0.6
    (OctoMap 0.5) so a single stray hit is no obstacle after two rays through it; free up to
    p <= 0.45; upper clamp 0.9 (OctoMap 0.971) so a saturated voxel is cleared by 5 scans that
    see through it ((l_max - l_occ) / -l_miss = 4.4): within 1 s at the simulator's 5 Hz clouds
    (0.971 would take 8 scans)."""

    prob_hit: float = 0.7
    prob_miss: float = 0.4
    prob_occupied: float = 0.6
    prob_free: float = 0.45
    clamp_min: float = 0.1192
    clamp_max: float = 0.9

    def __post_init__(self) -> None:
        for name in ('prob_hit', 'prob_miss', 'prob_occupied', 'prob_free', 'clamp_min',
                     'clamp_max'):
            v = getattr(self, name)
            if not (0.0 < v < 1.0):
                raise InvalidInputError(f'{name} must lie in (0, 1), got {v}')
        if not (self.prob_miss < 0.5 < self.prob_hit):
            raise InvalidInputError('need prob_miss < 0.5 < prob_hit')
        if not (self.clamp_min <= self.prob_free < self.prob_occupied <= self.clamp_max):
            raise InvalidInputError('need clamp_min <= prob_free < prob_occupied <= clamp_max')
        # the log-odds of each: l_hit, l_miss, l_occ, l_free, l_min, l_max (not fields)
        for name, p in (('l_hit', self.prob_hit), ('l_miss', self.prob_miss),
                        ('l_occ', self.prob_occupied), ('l_free', self.prob_free),
                        ('l_min', self.clamp_min), ('l_max', self.clamp_max)):
            object.__setattr__(self, name, logit(p))


@dataclass(frozen=True)
class Rays:
    """The voxels of a batch of rays (flat indices into the grid, C order): `free` the voxels
    crossed before each end (with repetitions), `hits` the end voxels of the rays that end in
    the box (with repetitions)."""

    free: np.ndarray
    hits: np.ndarray

    @property
    def cell_count(self) -> int:
        return int(len(self.free) + len(self.hits))


def cast_rays(origin: np.ndarray, points: np.ndarray, grid_origin: np.ndarray, shape: tuple,
              resolution: float) -> Rays:
    """The voxels of the rays from `origin` (3,) to each of `points` (N, 3) [m, map] in the grid
    (module docstring). Non-finite points are dropped."""
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    empty = Rays(np.zeros(0, np.int64), np.zeros(0, np.int64))
    if not np.all(np.isfinite(o)):
        raise InvalidInputError(f'sensor origin must be finite, got {o.tolist()}')
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        return empty
    top = np.array(shape, dtype=np.int64)
    a = (o - np.asarray(grid_origin, dtype=np.float64)) / resolution      # cell units
    b = (pts - np.asarray(grid_origin, dtype=np.float64)) / resolution
    d = b - a
    # clip the segment a + t d, t in [0, 1], to the box [0, top] (slabs)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = 1.0 / d
        t0 = (0.0 - a) * inv
        t1 = (top - a) * inv
    lo_t = np.where(d == 0.0, np.where((a >= 0) & (a <= top), -np.inf, np.inf), np.minimum(t0, t1))
    hi_t = np.where(d == 0.0, np.where((a >= 0) & (a <= top), np.inf, -np.inf), np.maximum(t0, t1))
    t_in = np.maximum(lo_t.max(axis=1), 0.0)
    t_out = np.minimum(hi_t.min(axis=1), 1.0)
    keep = t_in <= t_out
    if not np.any(keep):
        return empty
    d, inv, t_in, t_out = d[keep], inv[keep], t_in[keep], t_out[keep]
    inside = np.all((b[keep] >= 0) & (b[keep] <= top), axis=1)          # ends in the box: a hit
    start = np.clip(np.floor(a + t_in[:, None] * d).astype(np.int64), 0, top - 1)
    end = np.clip(np.floor(a + t_out[:, None] * d).astype(np.int64), 0, top - 1)
    step = np.sign(d).astype(np.int64)
    remaining = np.abs(end - start)                     # steps left per axis
    n_steps = remaining.sum(axis=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        t_max = np.where(d == 0.0, np.inf, (start + (step > 0) - a) * inv)
        t_delta = np.where(d == 0.0, np.inf, np.abs(inv))
    t_max[remaining == 0] = np.inf                      # an axis done never steps again
    # longest rays first: the unfinished rays of every iteration are a prefix
    order = np.argsort(-n_steps, kind='stable')
    n_steps, step, remaining = n_steps[order], step[order], remaining[order]
    t_max, t_delta, inside = t_max[order], t_delta[order], inside[order]
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    flat = start[order] @ strides
    flat_step = (step * strides).reshape(-1)
    t_max_f, t_delta_f, rem_f = t_max.reshape(-1), t_delta.reshape(-1), remaining.reshape(-1)
    n = len(flat)
    # active[k]: rays still stepping at iteration k (n_steps > k), a non-increasing prefix
    counts = np.bincount(n_steps, minlength=1)
    active = n - np.cumsum(counts)[:-1] if len(counts) > 1 else np.zeros(0, np.int64)
    out = np.empty(n + int(n_steps.sum()), dtype=np.int64)
    out[:n] = flat
    pos, rows3 = n, 3 * np.arange(n)
    for m in active:
        axis = np.argmin(t_max[:m], axis=1)
        idx = rows3[:m] + axis
        flat[:m] += flat_step[idx]
        t_max_f[idx] += t_delta_f[idx]
        rem_f[idx] -= 1
        done = idx[rem_f[idx] == 0]
        t_max_f[done] = np.inf
        out[pos:pos + m] = flat[:m]
        pos += m
    # the last voxel of each ray: in iteration n_steps - 1 (or the start voxel, 0 steps)
    first_of_iter = np.concatenate([[n], n + np.cumsum(active)])
    last = np.where(n_steps == 0, np.arange(n),
                    first_of_iter[np.maximum(n_steps, 1) - 1] + np.arange(n))
    is_end = np.zeros(len(out), dtype=bool)
    is_end[last] = True
    hits = out[last[inside]]
    free = out[~is_end] if np.all(inside) else np.concatenate([out[~is_end], out[last[~inside]]])
    return Rays(free, hits)


def isolated(points: np.ndarray, cell: float, min_neighbours: int) -> np.ndarray:
    """Radius outlier removal (as PCL's RadiusOutlierRemoval, on a lattice): True for the
    points (N, 3) [m] with fewer than `min_neighbours` other points of the same cloud in their
    `cell`-sized voxel or the 26 around it. A surface seen by a scan returns many close points;
    a stray return (a sensor outlier) is alone, and its ray would both clear what it crosses and
    leave a false obstacle."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if min_neighbours <= 0 or not len(pts):
        return np.zeros(len(pts), dtype=bool)
    k = np.floor(pts / cell).astype(np.int64)
    k -= k.min(axis=0) - 1                            # >= 1: the neighbours stay >= 0
    span = k.max(axis=0) + 2
    key = (k[:, 0] * span[1] + k[:, 1]) * span[2] + k[:, 2]
    uniq, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    total = np.zeros(len(uniq), dtype=np.int64)      # per voxel: points in it and around it
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                q = uniq + (dx * span[1] + dy) * span[2] + dz
                i = np.minimum(np.searchsorted(uniq, q), len(uniq) - 1)
                total += np.where(uniq[i] == q, counts[i], 0)
    return total[inverse.reshape(-1)] - 1 < min_neighbours


class LogOddsGrid:
    """Dense log-odds (float32, 4 bytes per voxel) over a fixed box (module docstring)."""

    def __init__(self, grid_origin: np.ndarray, shape: tuple, resolution: float,
                 model: SensorModel = SensorModel()) -> None:
        self.origin = np.asarray(grid_origin, dtype=np.float64).reshape(3)
        self.shape = tuple(int(s) for s in shape)
        self.resolution = float(resolution)
        self.model = model
        self.log_odds = np.zeros(self.shape, dtype=np.float32)
        self._thresholds()

    def _thresholds(self) -> None:
        m = self.model
        self._l = {k: np.float32(getattr(m, k)) for k in ('l_hit', 'l_miss', 'l_occ', 'l_free',
                                                             'l_min', 'l_max')}

    def set_model(self, model: SensorModel) -> None:
        self.model = model
        self._thresholds()

    def occupied(self) -> np.ndarray:
        """Voxels with L >= l_occ (bool, the grid's shape)."""
        return self.log_odds >= self._l['l_occ']

    def known(self) -> np.ndarray:
        """Voxels some ray has touched (L != 0)."""
        return self.log_odds != 0.0

    def integrate(self, origin: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                         int]:
        """One scan: returns the flat indices of the voxels that became occupied, those that
        stopped being occupied (sorted, unique), and the number of ray voxels walked."""
        rays = cast_rays(origin, points, self.origin, self.shape, self.resolution)
        return (*self.apply(rays), rays.cell_count)

    def apply(self, rays: Rays) -> tuple[np.ndarray, np.ndarray]:
        """Update by the voxels of one scan, once per voxel (fancy assignment with repeated
        indices writes the same value): misses first, then hits from the values before the
        scan (a hit wins)."""
        lo = self.log_odds.reshape(-1)
        l_ = self._l
        old_hit = lo[rays.hits]
        old_free = lo[rays.free]
        new_free = np.maximum(old_free + l_['l_miss'], l_['l_min'])
        lo[rays.free] = new_free
        new_hit = np.minimum(old_hit + l_['l_hit'], l_['l_max'])
        lo[rays.hits] = new_hit
        became = rays.hits[(old_hit < l_['l_occ']) & (new_hit >= l_['l_occ'])]
        cleared = rays.free[(old_free >= l_['l_occ']) & (new_free < l_['l_occ'])]
        if len(cleared):
            cleared = np.unique(cleared)
            cleared = cleared[lo[cleared] < l_['l_occ']]   # not re-hit in the same scan
        return np.unique(became), cleared

    def set_occupied(self, flat: np.ndarray) -> np.ndarray:
        """Mark voxels (flat indices) occupied at the clamp (a known map's voxels); returns
        those that were not occupied before."""
        lo = self.log_odds.reshape(-1)
        flat = np.unique(np.asarray(flat, dtype=np.int64))
        new = flat[lo[flat] < self._l['l_occ']]
        lo[flat] = self._l['l_max']
        return new

    def copy_into(self, other: 'LogOddsGrid') -> None:
        """Copy the overlap of this grid into `other` (same resolution and lattice: the
        origins differ by whole voxels), e.g. when a map's box grows."""
        offset = np.rint((self.origin - other.origin) / self.resolution).astype(np.int64)
        src_lo = np.maximum(-offset, 0)
        dst_lo = np.maximum(offset, 0)
        size = np.minimum(np.array(self.shape) - src_lo, np.array(other.shape) - dst_lo)
        if np.any(size <= 0):
            return
        s = tuple(slice(int(a), int(a + n)) for a, n in zip(src_lo, size))
        t = tuple(slice(int(a), int(a + n)) for a, n in zip(dst_lo, size))
        other.log_odds[t] = self.log_odds[s]

    @property
    def nbytes(self) -> int:
        return int(self.log_odds.nbytes)
