"""What the NMPC tracks and avoids, without ROS: the reference manager and the obstacle memory.

Everything in map (ENU) [m]; the controller's model frame (NED/FRD) is reached through
``reference.model_reference`` and ``core_pkg.model.frames`` in control_loop.py.

- ``ObstacleMemory``: the latest sensed cloud (thinned) whose k points nearest to the predicted
  trajectory enter the OCP, and every point ever sensed or mapped, on which the smoothed corners
  are checked (the planner-style inflated map, exact segment test). With a sensor model
  (map_update rays) the clouds update a log-odds map along their rays instead (``MemoryMap``),
  and both the OCP's points and the smoothing check use only the voxels occupied now: what the
  sensor has seen through since is gone.
- ``ReferenceManager``: the reference of each control step: the smoothed planned path
  (join_from + smooth_waypoints + TimedPath + PathFollower), the spiral of Section 4.1, or a
  hold at a fixed point when there is no path; and the GOAL_REACHED test. Taking up a path is
  split in ``prepare_path`` (slow for long paths, pure: may run in a worker thread) and
  ``adopt`` (instant, in the control step).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from mpc_pkg.bezier import SmoothPath, join_from, smooth_waypoints
from mpc_pkg.nmpc_config import NmpcStatus
from mpc_pkg.reference import PathFollower, SpeedLimits, TimedPath, helix
from core_pkg.geometry.log_odds import LogOddsGrid, SensorModel, isolated
from core_pkg.geometry.occupancy_map import ObstacleMap
from core_pkg.geometry.segment_check import segment_free

SegmentTest = Optional[Callable[[np.ndarray, np.ndarray], bool]]


_KEY_OFFSET = 1 << 20          # voxel keys: 21 bits per axis in one int64 (+-2^20 voxels)


def _voxel_keys(points: np.ndarray, spacing: float) -> Optional[np.ndarray]:
    """One int64 per point naming its voxel of `spacing` m, or None when an index lies beyond
    +-2^20 voxels (or a point is not finite): one key per voxel, so grouping by key is
    grouping by voxel."""
    idx = np.floor(points / spacing).astype(np.int64)
    if idx.size and (idx.min() < -_KEY_OFFSET or idx.max() >= _KEY_OFFSET):
        return None
    idx += _KEY_OFFSET
    return (idx[:, 0] << 42) | (idx[:, 1] << 21) | idx[:, 2]


def thin(points: np.ndarray, spacing: float) -> np.ndarray:
    """One point per voxel of `spacing` m (the first, in the points' order): nearby surface
    samples say little more."""
    if len(points) == 0 or spacing <= 0.0:
        return points
    keys = _voxel_keys(points, spacing)
    if keys is None:
        keys = np.floor(points / spacing).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
    else:
        _, first = np.unique(keys, return_index=True)
    return points[np.sort(first)]


class MemoryMap:
    """A log-odds map over a box that grows (by whole voxels of a lattice anchored at the map
    origin, plus MARGIN) to hold every scan: the NMPC's own, so it needs no planner."""

    MARGIN = 4.0            # [m] added around a scan when the box must grow

    def __init__(self, resolution: float, model: SensorModel) -> None:
        self.resolution, self.model = resolution, model
        self.grid: Optional[LogOddsGrid] = None

    def hold(self, lo: np.ndarray, hi: np.ndarray) -> LogOddsGrid:
        g, res = self.grid, self.resolution
        if g is not None:
            top = g.origin + np.array(g.shape) * res
            if np.all(lo >= g.origin) and np.all(hi <= top):
                return g
            lo, hi = np.minimum(lo, g.origin), np.maximum(hi, top)
        a = np.floor((lo - self.MARGIN) / res)
        b = np.ceil((hi + self.MARGIN) / res)
        grown = LogOddsGrid(a * res, tuple(int(n) for n in b - a), res, self.model)
        if g is not None:
            g.copy_into(grown)
        self.grid = grown
        return grown

    def integrate(self, origin: np.ndarray, points: np.ndarray) -> None:
        both = np.vstack([points, origin[None]])
        self.hold(both.min(axis=0), both.max(axis=0)).integrate(origin, points)

    def occupied_within(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Centres (N, 3) [m] of the occupied voxels in the box lo..hi [m]."""
        g = self.grid
        if g is None:
            return np.zeros((0, 3))
        a = np.clip(np.floor((lo - g.origin) / g.resolution).astype(int), 0, g.shape)
        b = np.clip(np.floor((hi - g.origin) / g.resolution).astype(int) + 1, 0, g.shape)
        block = g.log_odds[a[0]:b[0], a[1]:b[1], a[2]:b[2]]
        cells = np.argwhere(block >= np.float32(self.model.l_occ)) + a
        return g.origin + (cells + 0.5) * g.resolution


class ObstacleMemory:
    """The sensed cloud for the OCP and all known points for the smoothing check (map, m)."""

    def __init__(self, spacing: float, resolution: float,
                 model: Optional[SensorModel] = None, min_neighbours: int = 0) -> None:
        self.spacing = spacing              # thinning of the sensed cloud [m]
        self.resolution = resolution        # voxel of the smoothing map [m]
        self.sensed = np.zeros((0, 3))      # latest obstacles cloud, thinned
        self._columns: Optional[tuple] = None   # (sensed, its x, y, z columns) for nearest()
        self.known = np.zeros((0, 3))       # every point ever received, at resolution / 2
        self._keys: Optional[np.ndarray] = np.zeros(0, dtype=np.int64)   # of known, sorted
        # map_update rays: the log-odds map (None: points)
        self.map = None if model is None else MemoryMap(resolution, model)
        self.min_neighbours = min_neighbours      # rays: radius outlier removal

    def add_sensed(self, points: np.ndarray, origin: Optional[np.ndarray] = None) -> None:
        """An obstacles cloud; with a log-odds map and the cloud's sensor `origin` [m, map],
        its rays update the map, and `sensed` becomes the cloud's returns (exact surface points)
        and the centres of the voxels occupied now within its reach that hold none of them
        (what is out of view, e.g. beside a depth camera), thinned to the point nearest the
        sensor per voxel."""
        if self.map is None or origin is None:
            self.sensed = thin(points, self.spacing)
            self.add_known(points)
            return
        origin = np.asarray(origin, dtype=float).reshape(3)
        points = points[np.all(np.isfinite(points), axis=1)]
        points = points[~isolated(points, self.resolution, self.min_neighbours)]
        self.map.integrate(origin, points)
        g = self.map.grid
        reach = (float(np.max(np.linalg.norm(points - origin, axis=1))) if len(points)
                 else 0.0)
        near = self.map.occupied_within(origin - reach, origin + reach)
        near = near[np.linalg.norm(near - origin, axis=1) <= reach + self.resolution]
        # the grid holds the whole scan (MemoryMap.hold): every return has a voxel
        flat = np.ravel_multi_index(np.floor((points - g.origin) / g.resolution).astype(
            np.int64).T, g.shape)
        now = g.log_odds.reshape(-1)[flat] >= np.float32(self.map.model.l_occ)
        voxels = np.ravel_multi_index(np.floor((near - g.origin) / g.resolution).astype(
            np.int64).T, g.shape)
        near = np.vstack([points[now], near[~np.isin(voxels, flat[now])]])
        # each thinning voxel keeps its point nearest the vehicle: the one the OCP must respect
        near = near[np.argsort(np.einsum('ij,ij->i', near - origin, near - origin),
                               kind='stable')]
        self.sensed = thin(near, self.spacing)

    def add_known(self, points: np.ndarray) -> None:
        """Points for good (a map_cloud; with map_update points every sensed cloud too):
        ``known = thin(vstack([known, points]))``, incrementally: only the points of voxels
        not known yet are appended (the same array, without re-thinning every known point at
        each cloud). Replaces the array (never modifies it): a worker may hold the old one."""
        spacing = 0.5 * self.resolution
        new = thin(np.asarray(points, dtype=float).reshape(-1, 3), spacing)
        keys = _voxel_keys(new, spacing) if len(new) else np.zeros(0, dtype=np.int64)
        if keys is None or self._keys is None:
            self.known = thin(np.vstack([self.known, new]), spacing)
            self._keys = _voxel_keys(self.known, spacing) if len(self.known) else None
            if self._keys is not None:
                self._keys = np.sort(self._keys)
            return
        fresh = np.ones(len(keys), dtype=bool)
        if len(self._keys):
            at = np.minimum(np.searchsorted(self._keys, keys), len(self._keys) - 1)
            fresh = self._keys[at] != keys
        if np.any(fresh):
            self.known = np.vstack([self.known, new[fresh]])
            added = np.sort(keys[fresh])          # merged into the sorted keys, not re-sorted
            self._keys = np.insert(self._keys, np.searchsorted(self._keys, added), added)

    def nearest(self, along: np.ndarray, k: int) -> np.ndarray:
        """The k sensed points nearest to the trajectory `along` (n, 3) (every 5th point).
        The distances are norm(pts - a) to each of those points, their minimum, computed per
        coordinate column (sqrt of the smallest dx^2 + dy^2 + dz^2: the same numbers as the
        (n, m, 3) norm, without building it)."""
        pts = self.sensed
        if len(pts) <= k:
            return pts
        if self._columns is None or self._columns[0] is not pts:
            self._columns = (pts, np.ascontiguousarray(pts.T))
        x, y, z = self._columns[1]
        best = None
        for a in np.asarray(along, dtype=float)[::5]:
            dx, dy, dz = x - a[0], y - a[1], z - a[2]
            s = dx * dx
            s += dy * dy
            s += dz * dz
            best = s if best is None else np.minimum(best, s, out=best)
        return pts[np.argpartition(np.sqrt(best), k)[:k]]

    def nearest_distance(self, position: np.ndarray) -> float:
        """Distance to the nearest sensed point [m], inf without any."""
        if len(self.sensed) == 0:
            return float('inf')
        return float(np.min(np.linalg.norm(self.sensed - position, axis=1)))

    def segment_test(self, waypoints: np.ndarray, d_safe: float,
                     corner_distance: float) -> SegmentTest:
        """Exact segment test on the planner-style map (inflated by d_safe) of all known points
        around the waypoints, so the smoothed corners stay free; None when nothing is known."""
        margin = d_safe + 2.0 * corner_distance
        lo, hi = waypoints.min(axis=0) - margin, waypoints.max(axis=0) + margin
        known = self.known if self.map is None else np.vstack(
            [self.known, self.map.occupied_within(lo, hi)])
        if len(known) == 0:
            return None
        obstacle_map = ObstacleMap(lo, hi, self.resolution, d_safe)
        obstacle_map.add_points(known)
        grid = obstacle_map.inflated()
        return lambda a, b: segment_free(grid, a, b, outside_blocked=False)


@dataclass(frozen=True)
class PreparedPath:
    """A planned path smoothed and timed from where the vehicle was, ready to be adopted."""

    waypoints: np.ndarray          # the planner's waypoints as received (n, 3)
    joined: np.ndarray             # the polyline actually smoothed (from the vehicle)
    path: SmoothPath
    timed: TimedPath
    smoothing_ms: float            # wall time of prepare_path [ms] (log only)

    def is_hold(self, radius: float) -> bool:
        """A planner's hold (e.g. a FlyTo cancel): one pose within `radius` [m] of where the
        vehicle was when it was smoothed, or nothing to fly. One pose farther away is a goal
        like any other: flown smoothed from the vehicle."""
        return bool(self.path.length < 1e-6 or (
            len(self.waypoints) == 1
            and np.linalg.norm(self.waypoints[0] - self.joined[0]) <= radius))

    @property
    def goal(self) -> np.ndarray:
        return self.joined[-1]


@dataclass(frozen=True)
class Reference:
    """The reference of one control step: positions, velocities (N + 1, 3) of stages 0..N."""

    positions: np.ndarray
    velocities: np.ndarray
    status: NmpcStatus
    message: str = ''


class ReferenceManager:
    """The reference of each control step (see the module docstring). `values` is a
    NmpcParameters (or anything with its field names)."""

    def __init__(self, values) -> None:
        self.values = values
        self.limits: SpeedLimits = values.speed_limits()
        self.follower: Optional[PathFollower] = None
        self.prepared: Optional[PreparedPath] = None   # the path being flown
        self.hold_position: Optional[np.ndarray] = None
        self.spiral_t = 0.0
        self.spiral_center: Optional[np.ndarray] = None

    # --- paths -----------------------------------------------------------------------------
    def prepare_path(self, waypoints: np.ndarray, position: np.ndarray, velocity: np.ndarray,
                     segment_test: SegmentTest = None,
                     limits: Optional[SpeedLimits] = None) -> PreparedPath:
        """Smooth from `position` at the current speed, joining the path ahead of the vehicle
        (not at waypoints it has already passed): no jump, no turning back. Pure (no state of
        the manager is touched), so it may run in a worker thread."""
        t0 = time.monotonic()
        waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 3)
        joined = join_from(position, waypoints, segment_test)
        path = smooth_waypoints(joined, corner_distance=self.values.corner_distance,
                                segment_free=segment_test)
        direction = path.tangent(0.0)[0] if path.length > 0 else np.zeros(3)
        v_start = max(0.0, float(np.dot(velocity, direction)))
        timed = TimedPath(path, limits or self.limits, v_start=v_start)
        return PreparedPath(waypoints, joined, path, timed, 1e3 * (time.monotonic() - t0))

    def adopt(self, prepared: PreparedPath) -> None:
        """Fly `prepared` from now on."""
        self.prepared = prepared
        self.follower = PathFollower(prepared.timed, self.values.dt, self.values.max_lead)
        self.hold_position = None

    def set_values(self, values) -> None:
        """Live parameters: new speed limits re-time the path being flown from where its
        reference is now; goal_tolerance is read at each step."""
        self.values = values
        limits = values.speed_limits()
        if limits == self.limits:
            return
        self.limits = limits
        if self.follower is not None:
            old = self.follower
            s_ref = float(old.timed.s_at(old.t_ref))
            timed = TimedPath(old.timed.path, limits)
            follower = PathFollower(timed, values.dt, values.max_lead)
            follower.t_ref = timed.t_at(s_ref)
            follower.s_vehicle = old.s_vehicle
            self.follower = follower

    def hold(self, position: np.ndarray) -> None:
        """Stop the reference: hold `position` (not below the ground plane z = 0)."""
        self.follower = None
        self.hold_position = np.array([position[0], position[1], max(position[2], 0.0)])

    def shift_spiral(self, offset: np.ndarray) -> None:
        """The helix moves with an odometry jump of `offset` [m] (estimator reset)."""
        if self.spiral_center is not None:
            self.spiral_center = self.spiral_center + offset

    # --- one step --------------------------------------------------------------------------
    def step(self, position: np.ndarray) -> Reference:
        """The reference of this control step for the vehicle at `position` (map, m)."""
        v, n = self.values, self.values.horizon
        if v.mode == 'spiral' and self.hold_position is None:
            if self.spiral_center is None:
                self.spiral_center = (position - [v.spiral_radius, 0.0, 0.0]
                                      if v.spiral_center_from_start
                                      else np.asarray(v.spiral_center, dtype=float))
            t = np.minimum(self.spiral_t + v.dt * np.arange(n + 1), v.spiral_duration)
            self.spiral_t += v.dt
            pos, vel = helix(t, self.spiral_center, v.spiral_radius, v.spiral_angular_speed,
                             v.spiral_climb_rate)
            vel[t >= v.spiral_duration] = 0.0
            return Reference(pos, vel, NmpcStatus.OK)
        if self.follower is None:
            if self.hold_position is None:
                self.hold_position = position.copy()
            pos = np.tile(self.hold_position, (n + 1, 1))
            return Reference(pos, np.zeros((n + 1, 3)), NmpcStatus.NO_REFERENCE,
                             'no planned path: hovering')
        pos, vel = self.follower.step(position, n)
        goal = self.prepared.goal
        if self.follower.finished and np.linalg.norm(position - goal) <= v.goal_tolerance:
            return Reference(pos, vel, NmpcStatus.GOAL_REACHED, 'at the goal: hovering')
        return Reference(pos, vel, NmpcStatus.OK)
