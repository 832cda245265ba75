"""3D occupancy voxel grid in the map (ENU) frame.

Conventions (used by every other module):

- ``origin`` (m, map frame) is the *corner* of cell (0, 0, 0), i.e. the minimum corner
  of the grid's box; ``resolution`` (m) is the cell edge; ``shape`` = (nx, ny, nz).
- Cell (i, j, k) covers ``origin + [i, i+1) x [j, j+1) x [k, k+1) * resolution``; its
  centre is ``origin + (index + 0.5) * resolution``.  Planned waypoints are cell centres.
- ``occupied`` marks cells known to contain an obstacle.  ``known`` marks cells that
  were observed at all (``None`` = everything known, e.g. a simulator world or a
  benchmark map).  ``blocked`` -- what planners avoid -- is ``occupied``, plus the
  unknown cells when ``unknown_is_occupied`` is set (the safe choice for grids built from
  sensor clouds: never plan through space nobody has seen).

Grids are treated as immutable (arrays are made read-only): derived data that planners
cache on a grid (padded search arrays, the HLT* hierarchy) therefore stays valid.
"""
from __future__ import annotations

from typing import Callable, Iterable, Optional
import numpy as np

from core_pkg.geometry.edt import BIG, squared_edt
from core_pkg.geometry.errors import EmptyMapError, InvalidInputError


def _shape_from_bounds(bounds_min, bounds_max, resolution):
    bmin = np.asarray(bounds_min, dtype=np.float64).reshape(3)
    bmax = np.asarray(bounds_max, dtype=np.float64).reshape(3)
    res = float(resolution)
    if not (np.all(np.isfinite(bmin)) and np.all(np.isfinite(bmax)) and np.isfinite(res)):
        raise InvalidInputError('bounds and resolution must be finite')
    if res <= 0:
        raise InvalidInputError(f'resolution must be > 0, got {res}')
    if np.any(bmax <= bmin):
        raise EmptyMapError(f'empty bounds: min {bmin}, max {bmax}')
    # tolerance so that e.g. (10 - 0) / 0.1 gives 100 cells, not 101
    shape = np.ceil((bmax - bmin) / res - 1e-9).astype(np.int64)
    return bmin, tuple(int(max(1, s)) for s in shape), res


def _sample_cells(fn, bmin, res, lo, hi, subsamples, chunk_points):
    """bool array over cells lo <= index < hi: any of the cell's subsamples**3 sample points
    (evenly spaced, strictly inside the cell) is occupied by ``fn``; x-slabs of at most
    about ``chunk_points`` points per call."""
    s = int(subsamples)
    if s < 1:
        raise InvalidInputError('subsamples must be >= 1')
    sub = (np.arange(s) + 0.5) / s  # sample offsets inside a cell, in cells
    offs = np.stack(np.meshgrid(sub, sub, sub, indexing='ij'), -1).reshape(-1, 3)
    (x0, y0, z0), (x1, y1, z1) = (tuple(int(v) for v in lo), tuple(int(v) for v in hi))
    ny, nz = y1 - y0, z1 - z0
    occ = np.zeros((x1 - x0, ny, nz), dtype=bool)
    slab = max(1, max(1, chunk_points // len(offs)) // (ny * nz))  # whole x-slabs per call
    jj, kk = np.meshgrid(np.arange(y0, y1), np.arange(z0, z1), indexing='ij')
    for i0 in range(x0, x1, slab):
        ii = np.arange(i0, min(x1, i0 + slab))
        cells = np.stack(np.broadcast_arrays(ii[:, None, None], jj[None], kk[None]), -1)
        cells = cells.reshape(-1, 3).astype(np.float64)
        pts = bmin + (cells[:, None, :] + offs[None]) * res
        hit = np.asarray(fn(pts.reshape(-1, 3)), dtype=bool).reshape(len(cells), len(offs))
        occ[i0 - x0:i0 - x0 + len(ii)] = hit.any(axis=1).reshape(len(ii), ny, nz)
    return occ


def dilate_ball(mask: np.ndarray, radius: float) -> np.ndarray:
    """Cells whose centre lies within ``radius`` cells (1e-9 cells^2 tolerance) of a True cell's
    centre: the union of Euclidean balls, exactly as thresholding the squared distance transform.

    Why not the distance transform: inflation needs only the threshold, and the ball is a union of
    z-columns: for every (dx, dy) with dx^2 + dy^2 <= r^2 the offsets |dz| <= h(dx, dy) =
    floor(sqrt(r^2 - dx^2 - dy^2)).  The mask is packed along z into 64-bit words (1 bit per
    cell), dilated along z by 1 cell at a time (h = 0, 1, .. r), and after each step OR-ed,
    shifted by every (dx, dy) of that h, into the result: about (2r + 1)^2 whole-array word
    operations on 1/8 of the bytes of a bool grid.
    """
    m = np.asarray(mask, dtype=bool)
    nx, ny, nz = m.shape
    r2 = float(radius) ** 2 + 1e-9
    n = int(np.floor(np.sqrt(r2)))
    words = -(-nz // 64)
    padded = np.zeros((nx, ny, words * 64), dtype=bool)
    padded[:, :, :nz] = m
    col = np.packbits(padded, axis=2, bitorder='little').view('<u8')   # (nx, ny, words)
    del padded
    out = np.zeros_like(col)
    by_height = {}
    for dx in range(-n, n + 1):
        for dy in range(-n, n + 1):
            rest = r2 - dx * dx - dy * dy
            if rest >= 0:
                by_height.setdefault(int(np.floor(np.sqrt(rest))), []).append((dx, dy))
    one, top = np.uint64(1), np.uint64(63)
    for h in range(n + 1):
        if h:   # col |= col shifted by +-1 cell along z (bits carried across words)
            up = col << one
            up[:, :, 1:] |= col[:, :, :-1] >> top
            down = col >> one
            down[:, :, :-1] |= (col[:, :, 1:] & one) << top
            col |= up
            col |= down
            del up, down
        for dx, dy in by_height.get(h, ()):
            out[max(dx, 0):nx + min(dx, 0), max(dy, 0):ny + min(dy, 0)] |= \
                col[max(-dx, 0):nx - max(dx, 0), max(-dy, 0):ny - max(dy, 0)]
    bits = np.unpackbits(out.view(np.uint8), axis=2, bitorder='little')
    return np.ascontiguousarray(bits[:, :, :nz]).view(bool)


class GridBox:
    """The metric box of a voxel array: ``origin`` (its minimum corner, m, map frame),
    ``shape`` (cells per axis) and ``resolution`` (m), set by the subclass."""

    origin: np.ndarray
    shape: tuple
    resolution: float

    @property
    def bounds_min(self) -> np.ndarray:
        """Minimum corner of the grid box (m, map frame)."""
        return self.origin.copy()

    @property
    def bounds_max(self) -> np.ndarray:
        """Maximum corner of the grid box (m, map frame)."""
        return self.origin + np.array(self.shape) * self.resolution


class OccupancyGrid(GridBox):
    """Boolean voxel grid with metric placement; see the module docstring for conventions."""

    def __init__(self, occupied: np.ndarray, origin: tuple = (0.0, 0.0, 0.0),
                 resolution: float = 1.0, known: Optional[np.ndarray] = None,
                 unknown_is_occupied: bool = False, copy: bool = True) -> None:
        """``copy=False``: the grid takes over ``occupied`` (and ``known``), made read-only; the
        caller must not change them afterwards (an ``ObstacleMap`` handing over a grid it built)."""
        occ = np.array(occupied, dtype=bool, copy=copy)
        if occ.ndim != 3:
            raise InvalidInputError(f'occupied must be 3D, got shape {occ.shape}')
        if occ.size == 0:
            raise EmptyMapError(f'grid has no cells (shape {occ.shape})')
        origin = np.asarray(origin, dtype=np.float64).reshape(3)
        resolution = float(resolution)
        if not np.all(np.isfinite(origin)) or not np.isfinite(resolution) or resolution <= 0:
            raise InvalidInputError('origin must be finite and resolution > 0')
        occ.setflags(write=False)
        self.occupied = occ
        if known is not None:
            known = np.array(known, dtype=bool, copy=copy)
            if known.shape != occ.shape:
                raise InvalidInputError('known mask must have the shape of occupied')
            known.setflags(write=False)
        self.known = known
        self.unknown_is_occupied = bool(unknown_is_occupied)
        self.origin = origin
        self.origin.setflags(write=False)
        self.resolution = resolution
        self.shape = tuple(int(s) for s in occ.shape)
        if self.known is not None and self.unknown_is_occupied:
            blocked = occ | ~self.known
            blocked.setflags(write=False)
        else:
            blocked = occ
        self.blocked = blocked
        #: planners cache derived structures here (keyed by name and parameters)
        self.cache = {}

    # -- geometry ---------------------------------------------------------------------
    def world_to_cell(self, points: np.ndarray) -> np.ndarray:
        """Cell indices (N, 3) int64 of points (N, 3) m; points on the max face go to the last cell.

        No bounds check: use ``contains_points`` first.
        """
        p = np.asarray(points, dtype=np.float64)
        idx = np.floor((p - self.origin) / self.resolution).astype(np.int64)
        # a point exactly on the maximum face belongs to the last cell
        on_max = (idx == np.array(self.shape)) & (p <= self.bounds_max)
        return np.where(on_max, idx - 1, idx)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """Centres (N, 3) m of cells (N, 3)."""
        return self.origin + (np.asarray(cells, dtype=np.float64) + 0.5) * self.resolution

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """True where a point (N, 3) m lies in the closed grid box."""
        p = np.asarray(points, dtype=np.float64)
        return np.all((p >= self.origin) & (p <= self.bounds_max), axis=-1)

    def in_bounds(self, cells: np.ndarray) -> np.ndarray:
        c = np.asarray(cells)
        return np.all((c >= 0) & (c < np.array(self.shape)), axis=-1)

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_points(cls, points: np.ndarray, bounds_min: np.ndarray, bounds_max: np.ndarray,
                    resolution: float, sensor_origin: Optional[np.ndarray] = None,
                    unknown_is_occupied: bool = False) -> OccupancyGrid:
        """Grid whose occupied cells are those containing at least one point.

        ``points`` (N, 3) m, map frame -- e.g. a PointCloud2 of obstacle surfaces; points
        outside the bounds and non-finite points are ignored.  Known space: with
        ``sensor_origin=None`` every cell counts as known (a complete obstacle cloud, e.g.
        from a simulator).  With a ``sensor_origin`` (3,) m, only cells on the rays from
        the sensor to each point (free space seen through) and the hit cells are known;
        rays are sampled every resolution/4, so a cell grazed only at an edge may stay
        unknown -- the conservative side when ``unknown_is_occupied`` is set.
        """
        bmin, shape, res = _shape_from_bounds(bounds_min, bounds_max, resolution)
        grid_box = cls(np.zeros(shape, dtype=bool), bmin, res)
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        occ = np.zeros(shape, dtype=bool)
        inside = pts[grid_box.contains_points(pts)]
        if len(inside):
            idx = grid_box.world_to_cell(inside)
            occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        known = None
        if sensor_origin is not None:
            known = occ.copy()
            o = np.asarray(sensor_origin, dtype=np.float64).reshape(3)
            step = res / 4.0
            for chunk in range(0, len(pts), 4096):
                seg = pts[chunk:chunk + 4096] - o
                n = int(np.ceil(np.linalg.norm(seg, axis=1).max() / step)) + 1 if len(seg) else 0
                if n == 0:
                    continue
                t = np.linspace(0.0, 1.0, n)
                samples = (o + seg[:, None, :] * t[None, :, None]).reshape(-1, 3)
                samples = samples[grid_box.contains_points(samples)]
                idx = grid_box.world_to_cell(samples)
                known[idx[:, 0], idx[:, 1], idx[:, 2]] = True
        return cls(occ, bmin, res, known=known, unknown_is_occupied=unknown_is_occupied)

    @classmethod
    def from_occupancy_fn(cls, fn: Callable[[np.ndarray], np.ndarray], bounds_min: np.ndarray,
                          bounds_max: np.ndarray, resolution: float, subsamples: int = 1,
                          chunk_points: int = 1 << 20) -> OccupancyGrid:
        """Grid from ``fn(points (N, 3) m) -> bool (N,)`` (e.g. ``World.is_occupied``).

        Each cell is sampled at ``subsamples**3`` evenly spaced points (cell centres for
        ``subsamples=1``); it is occupied if any sample is.  Obstacles thinner than about
        ``resolution / subsamples`` can fall between samples and be missed: use
        ``subsamples >= 2`` for thin walls/poles, or inflate afterwards.
        """
        bmin, shape, res = _shape_from_bounds(bounds_min, bounds_max, resolution)
        occ = _sample_cells(fn, bmin, res, (0, 0, 0), shape, subsamples, chunk_points)
        return cls(occ, bmin, res)

    @classmethod
    def from_solids(cls, solids: Iterable, bounds_min: np.ndarray, bounds_max: np.ndarray,
                    resolution: float, subsamples: int = 1,
                    chunk_points: int = 1 << 20) -> OccupancyGrid:
        """The grid ``from_occupancy_fn`` gives for the union of ``solids``, sampling only the
        cells that overlap each solid's bounding box (a world's cells are mostly free).

        Each solid has ``contains(points (N, 3) m) -> bool (N,)`` and ``aabb() -> (lo, hi)``
        (m, map frame), e.g. the obstacles of a ``sim_pkg.sim.worlds.World``.
        """
        bmin, shape, res = _shape_from_bounds(bounds_min, bounds_max, resolution)
        occ = np.zeros(shape, dtype=bool)
        top = np.asarray(shape)
        for solid in solids:
            lo, hi = (np.asarray(b, dtype=np.float64) for b in solid.aabb())
            # every cell whose box meets [lo, hi]; samples lie strictly inside cells
            i0 = np.clip(np.floor((lo - bmin) / res).astype(np.int64), 0, top)
            i1 = np.clip(np.floor((hi - bmin) / res).astype(np.int64) + 1, 0, top)
            if np.any(i1 <= i0):
                continue
            block = _sample_cells(solid.contains, bmin, res, i0, i1, subsamples, chunk_points)
            occ[i0[0]:i1[0], i0[1]:i1[1], i0[2]:i1[2]] |= block
        return cls(occ, bmin, res)

    # -- derived grids ----------------------------------------------------------------
    def squared_distance_cells(self, max_cells: Optional[float] = None) -> np.ndarray:
        """Squared distance (cells^2) from each cell centre to the nearest blocked cell centre."""
        max_sq = None if max_cells is None else float(max_cells) ** 2 + 1e-6
        return squared_edt(self.blocked, max_sq=max_sq)

    def distance_to_obstacle(self) -> np.ndarray:
        """Distance (m) from each cell centre to the nearest blocked cell centre (inf if none)."""
        d2 = self.squared_distance_cells().astype(np.float64)
        d = np.sqrt(d2) * self.resolution
        d[d2 >= BIG / 2] = np.inf
        return d

    def inflate(self, d_safe: float) -> OccupancyGrid:
        """New grid: a cell is blocked iff its centre is within ``d_safe`` m of a blocked cell's
        centre.

        Precisely: cell c is blocked after inflation iff there is a blocked cell o with
        ``||centre(c) - centre(o)||_2 <= d_safe`` (1e-9 cell tolerance, so a radius of
        exactly 2 cells includes the cells at distance 2).  The shape is a discrete
        Euclidean ball (``dilate_ball``, equal to thresholding the exact distance transform).
        ``d_safe <= 0`` returns ``self``.  Note for clearance guarantees: a segment passing line
        of sight on the inflated grid stays at least ``d_safe - sqrt(3) * resolution`` m away
        from any obstacle point (both the path point and the obstacle can be anywhere in their
        cells), so inflate by ``clearance + sqrt(3) * resolution`` for a strict bound.
        """
        d = float(d_safe)
        if not np.isfinite(d):
            raise InvalidInputError(f'd_safe must be finite, got {d_safe}')
        if d <= 0:
            return self
        inflated = dilate_ball(self.blocked, d / self.resolution)
        return OccupancyGrid(inflated, self.origin, self.resolution, known=self.known,
                             unknown_is_occupied=self.unknown_is_occupied, copy=False)

    def __repr__(self):
        return (f'OccupancyGrid(shape={self.shape}, origin={self.origin.tolist()}, '
                f'resolution={self.resolution}, blocked={int(self.blocked.sum())})')

