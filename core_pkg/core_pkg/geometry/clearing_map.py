"""An obstacle map that clears: log-odds occupancy from sensor rays, inflated both ways.

``ClearingMap`` is an ``ObstacleMap`` (same API: ``inflated``, ``segment_free``, ``path_free``)
whose occupancy is a ``LogOddsGrid`` (log_odds.py) updated by ``integrate(origin, points)``
with the rays of a first-surface sensor (LiDAR, depth camera), so voxels become free again.
The inflated grid follows in both directions: ``count[c]`` is the number of occupied voxels
whose centre lies within d_safe of c's centre (the same ball, with the same tolerance, as
``OccupancyGrid.inflate``); c is blocked iff count[c] > 0 (or below the floor, or unknown with
``unknown_is_occupied``). A voxel that becomes occupied adds 1 over its ball, one that is
cleared subtracts 1, so an update costs (changed voxels) x (ball) whatever the map size, and the
inflated grid equals a full inflation of the current occupancy at every moment.

Memory: 4 (log-odds, float32) + 2 (count, uint16) + 1 (occupancy) + 1 (inflated grid, and one
copy while a plan holds it) bytes per voxel, about 9 per voxel against today's 1.3 + 1.
Unknown space: a voxel is known once a ray touched it (L != 0); with ``unknown_is_occupied``
the cache is rebuilt (full inflation) whenever a scan reveals voxels, the conservative and
expensive mode.
Frame: map (ENU), metres.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from core_pkg.geometry.grid import OccupancyGrid
from core_pkg.geometry.log_odds import LogOddsGrid
from core_pkg.geometry.occupancy_map import ObstacleMap, ball_offsets


def ball_counts(occupied: np.ndarray, ball: np.ndarray) -> np.ndarray:
    """count[c] = occupied voxels within `ball` (M, 3 offsets, symmetric) of c, uint16: the ball
    is a union of z-columns |dz| <= h(dx, dy), so it is a sum over (dx, dy) of shifted window
    sums of the z-prefix sums (about (2r + 1)^2 whole-array additions)."""
    occ = np.asarray(occupied, dtype=bool)
    nx, ny, nz = occ.shape
    prefix = np.zeros((nx, ny, nz + 1), dtype=np.uint16)
    np.cumsum(occ, axis=2, dtype=np.uint16, out=prefix[:, :, 1:])
    heights: dict[tuple[int, int], int] = {}
    for dx, dy, dz in ball.tolist():
        heights[(dx, dy)] = max(heights.get((dx, dy), 0), abs(dz))
    z = np.arange(nz)
    counts = np.zeros(occ.shape, dtype=np.uint16)
    windows: dict[int, np.ndarray] = {}
    for (dx, dy), h in heights.items():
        if h not in windows:
            hi = np.minimum(z + h + 1, nz)
            lo = np.maximum(z - h, 0)
            windows[h] = prefix[:, :, hi] - prefix[:, :, lo]
        w = windows[h]
        counts[max(-dx, 0):nx - max(dx, 0), max(-dy, 0):ny - max(dy, 0)] += \
            w[max(dx, 0):nx + min(dx, 0), max(dy, 0):ny + min(dy, 0)]
    return counts


class ClearingMap(ObstacleMap):
    """Log-odds occupancy from rays, inflated both ways (module docstring). `log_odds` covers
    exactly this map's box (the caller keeps it across maps, e.g. when d_safe changes)."""

    def __init__(self, log_odds: LogOddsGrid, d_safe: float, unknown_is_occupied: bool = False,
                 floor: Optional[float] = None) -> None:
        top = log_odds.origin + np.array(log_odds.shape) * log_odds.resolution
        super().__init__(log_odds.origin, top, log_odds.resolution, d_safe,
                         unknown_is_occupied=unknown_is_occupied, floor=floor)
        assert self.shape == log_odds.shape, (self.shape, log_odds.shape)
        self.log_odds = log_odds
        self._occupied = log_odds.occupied()
        self._known = log_odds.known() if unknown_is_occupied else None
        self._counts = ball_counts(self._occupied, self._ball())
        bottoms = self.origin[2] + np.arange(self.shape[2]) * self.resolution
        self._first_free_layer = (0 if self.floor is None
                                  else int(np.count_nonzero(bottoms < self.floor - 1e-9)))
        self.cleared_total = 0          # voxels that stopped being occupied, for diagnostics

    def add_points(self, points: np.ndarray, sensor_origin: Optional[np.ndarray] = None,
                   sensor_range: float = 0.0) -> int:
        """Known obstacle points (a map_cloud): their voxels occupied at the upper clamp (later
        rays may still clear them). Returns how many voxels became occupied."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        pts = pts[self.contains_points(pts)]
        if not len(pts):
            return 0
        idx = np.floor((pts - self.origin) / self.resolution).astype(np.int64)
        idx = np.minimum(idx, np.array(self.shape) - 1)
        new = self.log_odds.set_occupied(np.ravel_multi_index(idx.T, self.shape))
        self._update(new, np.zeros(0, np.int64))
        return int(len(new))

    def integrate(self, origin: np.ndarray, points: np.ndarray) -> tuple[int, int, int]:
        """One scan from the sensor `origin` (3,) of returns `points` (N, 3) [m, map]: returns
        (voxels that became occupied, voxels cleared, ray voxels walked)."""
        became, cleared, walked = self.log_odds.integrate(origin, points)
        self._update(became, cleared)
        if self._known is not None and walked:
            known = self.log_odds.known()
            if np.any(known & ~self._known):
                self._known = known
                self._changed()
        return int(len(became)), int(len(cleared)), walked

    def _update(self, became: np.ndarray, cleared: np.ndarray) -> None:
        occupied = self._occupied.reshape(-1)
        occupied[became] = True
        occupied[cleared] = False
        self.cleared_total += int(len(cleared))
        if not len(became) and not len(cleared):
            return
        ball = self._ball()
        counts = self._counts.reshape(-1)
        blocked, freed = [], []
        for cells, sign in ((became, 1), (cleared, -1)):
            if not len(cells):
                continue
            targets, n = self._targets(cells, ball)
            if sign > 0:
                blocked.append(targets[counts[targets] == 0])
                counts[targets] += n.astype(np.uint16)
            else:
                counts[targets] -= n.astype(np.uint16)
                freed.append(targets[counts[targets] == 0])
        if self._inflated is None:
            return
        self._write_inflated(np.concatenate(blocked) if blocked else None,
                             np.concatenate(freed) if freed else None)

    def _targets(self, cells: np.ndarray, ball: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The voxels of the balls around `cells` (flat) in the box, unique, with multiplicity."""
        top = np.array(self.shape)
        xyz = np.stack(np.unravel_index(cells, self.shape), axis=1)
        out, step = [], max(1, (1 << 20) // len(ball))
        for i in range(0, len(xyz), step):
            t = (xyz[i:i + step, None, :] + ball[None]).reshape(-1, 3)
            out.append(np.ravel_multi_index(t[np.all((t >= 0) & (t < top), axis=1)].T,
                                            self.shape))
        return np.unique(np.concatenate(out), return_counts=True)

    def _write_inflated(self, blocked: Optional[np.ndarray], freed: Optional[np.ndarray]) -> None:
        """Set / clear cells of the cached inflated grid (copied first if it was handed out);
        freed cells below the floor or unknown (when that blocks) stay blocked."""
        if freed is not None and len(freed):
            z = freed % self.shape[2]
            freed = freed[z >= self._first_free_layer]
            if self._known is not None:
                freed = freed[self._known.reshape(-1)[freed]]
        if not (blocked is not None and len(blocked)) and not (freed is not None and len(freed)):
            return
        old = self._inflated
        if self._shared:
            self._inflated = OccupancyGrid(old.occupied, self.origin, self.resolution,
                                           known=old.known,
                                           unknown_is_occupied=old.unknown_is_occupied)
            self._shared = False
        grid = self._inflated
        targets = [grid.occupied] + ([grid.blocked] if grid.blocked is not grid.occupied else [])
        for arr in targets:
            arr.setflags(write=True)
            if blocked is not None:
                arr.reshape(-1)[blocked] = True
            if freed is not None:
                arr.reshape(-1)[freed] = False
            arr.setflags(write=False)
        grid.cache.clear()

    def _current(self) -> OccupancyGrid:
        if self._inflated is None:
            blocked = self._counts > 0
            blocked[:, :, :self._first_free_layer] = True
            self._inflated = OccupancyGrid(blocked, self.origin, self.resolution,
                                           known=self._known,
                                           unknown_is_occupied=self.unknown_is_occupied,
                                           copy=False)
        return self._inflated

    def _mark_known(self, origin: np.ndarray, radius: float) -> None:
        """Known space comes from the rays here, not from a radius around the sensor."""

    def near_unknown_blocked(self, position: np.ndarray, radius: float) -> OccupancyGrid:
        """The inflated grid with the never-observed voxels whose centre lies within `radius`
        [m] of `position` [m, map] blocked too (the voxel holding `position` excepted): the
        sensor's blind zones next to the vehicle (above and below a LiDAR's fan, beside a
        camera's cone) are not flown into before they are seen. Before any ray touched a voxel
        within `radius` it is the inflated grid itself. Read-only, not cached."""
        grid = self._current()
        p = np.asarray(position, dtype=float).reshape(3)
        res, top = self.resolution, np.array(self.shape)
        lo = np.clip(np.floor((p - radius - self.origin) / res).astype(int), 0, top)
        hi = np.clip(np.ceil((p + radius - self.origin) / res).astype(int), 0, top)
        if np.any(hi <= lo):
            return self.inflated()
        axes = [self.origin[k] + (np.arange(lo[k], hi[k]) + 0.5) * res - p[k] for k in range(3)]
        near = (axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2
                + axes[2][None, None, :] ** 2) <= radius * radius
        window = tuple(slice(a, b) for a, b in zip(lo, hi))
        unseen = self.log_odds.log_odds[window] == 0.0
        if np.all(unseen | ~near):      # no scan near here yet: nothing tells blind from seen
            return self.inflated()
        blind = near & unseen & self._near_occupied(lo, hi, radius)
        own = np.floor((p - self.origin) / res).astype(int) - lo
        if np.all((own >= 0) & (own < hi - lo)):
            blind[tuple(own)] = False
        if not blind.any():
            return self.inflated()
        blocked = np.array(grid.occupied)
        blocked[window] |= blind
        return OccupancyGrid(blocked, self.origin, res, known=grid.known,
                             unknown_is_occupied=grid.unknown_is_occupied, copy=False)

    def _near_occupied(self, lo: np.ndarray, hi: np.ndarray, radius: float) -> np.ndarray:
        """Which voxels of the window [lo, hi) lie within `radius` [m] (centre to centre) of an
        occupied voxel (one the sensor returned from): ``ball_counts`` over the window padded
        by the radius."""
        pad = int(np.ceil(radius / self.resolution))
        a, b = np.maximum(lo - pad, 0), np.minimum(hi + pad, np.array(self.shape))
        occ = self._occupied[tuple(slice(i, j) for i, j in zip(a, b))]
        if not occ.any():
            return np.zeros(tuple(hi - lo), dtype=bool)
        counts = ball_counts(occ, ball_offsets(radius / self.resolution))
        return counts[tuple(slice(i, j) for i, j in zip(lo - a, hi - a))] > 0

    @property
    def nbytes(self) -> int:
        """Bytes held by the map's arrays (log-odds, counts, occupancy, inflated grid)."""
        inflated = 0 if self._inflated is None else self._inflated.occupied.nbytes
        return int(self.log_odds.nbytes + self._counts.nbytes + self._occupied.nbytes + inflated)
