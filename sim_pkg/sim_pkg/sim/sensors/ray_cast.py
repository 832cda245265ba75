"""Exact ray casting against a World's solids and the ground plane z = 0: the range to the first
surface along each ray from one origin, for the simulator's range sensors.

Frame: map (REP-103 ENU), metres. All rays of a cast start at one origin (the sensor's);
directions are unit vectors. A convex primitive gives each ray the interval [t_in, t_out] of the
line inside it: the slab test in the box's own (yawed) frame, the quadratic for the sphere and
the cylinder's side intersected with the slab of its caps. A voxel set is walked with
empty-space skipping (voxel_cast.py), exact as the cell-by-cell 3-D DDA. The range is t_in, or 0
when the origin is inside a solid; a surface farther than ``max_range`` is no return (``inf``).

Only the (primitive, ray) pairs that can meet are solved: the rays are binned by azimuth (one
int16 radix sort), a primitive's footprint circle seen from the origin names the bins it spans,
and of those rays the ones through its bounding sphere are kept (a cone test) unless the
ground stops them before that sphere begins. A scan costs about one exact solve per ray and
obstacle in its direction, and no N x M arrays.
Pure numpy (no rclpy).
"""
from __future__ import annotations

import numpy as np

from sim_pkg.sim.worlds.primitives import Box, Cylinder, Sphere
from sim_pkg.sim.sensors.voxel_cast import voxel_ranges
from sim_pkg.sim.worlds.voxel_set import VoxelSet

NO_RETURN = np.inf      # range of a ray that meets no surface within max_range
AZIMUTH_BINS = 1024     # rays are binned by azimuth to find the ones that can reach a primitive


def _unit_rows(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``v`` scaled to unit length (zero rows stay zero) and their lengths."""
    n = np.linalg.norm(v, axis=1)
    return np.divide(v, n[:, None], out=np.zeros_like(v), where=n[:, None] > 0.0), n


def _slab(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    """Interval [t0, t1] (elementwise) of o + t d inside lo <= x <= hi along one axis; a ray
    parallel to the slab is inside for every t or for none."""
    with np.errstate(divide='ignore', invalid='ignore'):
        a = (lo - o) / d
        b = (hi - o) / d
    t0, t1 = np.minimum(a, b), np.maximum(a, b)
    parallel = d == 0.0
    if parallel.any():
        inside = (o >= lo) & (o <= hi)
        t0 = np.where(parallel, np.where(inside, -np.inf, np.inf), t0)
        t1 = np.where(parallel, np.where(inside, np.inf, -np.inf), t1)
    return t0, t1


def _slabs(o: np.ndarray, d: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval of rays o + t d (K, 3 each) inside the centred boxes |x| <= half (K, 3): the
    intersection of the three slabs, axis by axis on 1-D arrays."""
    t_in, t_out = _slab(o[:, 0], d[:, 0], -half[:, 0], half[:, 0])
    for a in (1, 2):
        t0, t1 = _slab(o[:, a], d[:, a], -half[:, a], half[:, a])
        np.maximum(t_in, t0, out=t_in)
        np.minimum(t_out, t1, out=t_out)
    return t_in, t_out


def _entry(t_in: np.ndarray, t_out: np.ndarray) -> np.ndarray:
    """Range of the first surface from an interval: t_in, 0 if the origin is inside, else inf."""
    hit = (t_in <= t_out) & (t_out >= 0.0)
    return np.where(hit, np.maximum(t_in, 0.0), np.inf)


def _cone_limits(origin: np.ndarray, centres: np.ndarray, radii: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit directions (M, D) from ``origin`` to ``centres`` (2-D or 3-D), the cosine a ray's
    angle to them must reach to pass within ``radii`` (-2: the origin is within, every ray
    passes) and the half-angle [rad] of that cone (pi when within)."""
    u, dist = _unit_rows(centres - origin)
    ratio = np.divide(radii, dist, out=np.full_like(radii, 2.0), where=dist > 0.0)
    inside = ratio >= 1.0
    limit = np.where(inside, -2.0, np.sqrt(np.maximum(1.0 - ratio * ratio, 0.0)))
    return u, limit, np.where(inside, np.pi, np.arcsin(np.minimum(ratio, 1.0)))


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (K, D) arrays."""
    out = a[:, 0] * b[:, 0]
    for k in range(1, a.shape[1]):
        out += a[:, k] * b[:, k]
    return out


def _azimuth_bins(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rays sorted by azimuth bin (order (N,)) and where each bin starts in that order
    (AZIMUTH_BINS + 1,): a ray of azimuth bin k is order[starts[k]:starts[k + 1]]."""
    az = np.arctan2(d[:, 1], d[:, 0])
    bins = np.minimum(((az + np.pi) * (AZIMUTH_BINS / (2.0 * np.pi))).astype(np.int16),
                      AZIMUTH_BINS - 1)
    order = np.argsort(bins, kind='stable')          # a radix sort for int16
    starts = np.concatenate([[0], np.cumsum(np.bincount(bins, minlength=AZIMUTH_BINS))])
    return order, starts


def _pairs(d: np.ndarray, origin: np.ndarray, centre: np.ndarray, radius: np.ndarray,
           footprint: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ray, primitive) index pairs whose ray may pass through the primitive: its azimuth lies
    in the bins that the primitive's footprint circle spans seen from the origin (one bin of
    margin each side), it passes through the primitive's bounding sphere (exact test), and the
    sphere begins before the ray's ``reach`` (N,) [m] (the range limit or a nearer ground)."""
    u2, _, half = _cone_limits(origin[:2], centre[:, :2], footprint)
    u3, lim3, _ = _cone_limits(origin, centre, radius)
    nearest = np.linalg.norm(centre - origin, axis=1) - radius
    order, starts = _azimuth_bins(d)
    bins = AZIMUTH_BINS
    scale = bins / (2.0 * np.pi)
    az = np.arctan2(u2[:, 1], u2[:, 0]) + np.pi
    lo = np.floor((az - half) * scale).astype(np.int64) - 1
    hi = np.floor((az + half) * scale).astype(np.int64) + 1
    every = hi - lo + 1 >= bins
    lo, hi = np.where(every, 0, lo), np.where(every, bins - 1, hi)
    # bin ranges that wrap around +-pi are split in two
    seg_lo = np.concatenate([np.maximum(lo, 0), np.where(lo < 0, lo + bins, 0)])
    seg_hi = np.concatenate([np.minimum(hi, bins - 1), np.where(lo < 0, bins - 1, hi - bins)])
    seg_prim = np.concatenate([np.arange(len(lo)), np.arange(len(lo))])
    used = seg_hi >= seg_lo
    seg_lo, seg_hi, seg_prim = seg_lo[used], seg_hi[used], seg_prim[used]
    first, length = starts[seg_lo], starts[seg_hi + 1] - starts[seg_lo]
    offset = np.repeat(first - (np.cumsum(length) - length), length)
    rays = order[np.arange(int(length.sum())) + offset]
    prim = np.repeat(seg_prim, length)
    keep = nearest[prim] <= reach[rays]
    rays, prim = rays[keep], prim[keep]
    keep = _dot(d[rays], u3[prim]) >= lim3[prim] - 1e-12
    return rays[keep], prim[keep]


class RayCaster:
    """Casts rays against one World (and the ground plane when ``ground``). The world's
    primitives are packed into arrays here: build a new caster when the world changes."""

    def __init__(self, world, ground: bool = False) -> None:
        self.ground = bool(ground)
        obs = world.obstacles
        boxes = [o for o in obs if isinstance(o, Box)]
        spheres = [o for o in obs if isinstance(o, Sphere)]
        cyls = [o for o in obs if isinstance(o, Cylinder)]
        self.voxel_sets = [o for o in obs if isinstance(o, VoxelSet)]
        self.box_centre = np.array([b.center for b in boxes]).reshape(-1, 3)
        self.box_half = 0.5 * np.array([b.size for b in boxes]).reshape(-1, 3)
        yaw = np.array([b.yaw for b in boxes])
        self.box_cos, self.box_sin = np.cos(yaw), np.sin(yaw)
        self.box_yawed = bool(np.any(yaw != 0.0))
        self.sphere_centre = np.array([s.center for s in spheres]).reshape(-1, 3)
        self.sphere_radius = np.array([s.radius for s in spheres])
        self.cyl_xy = np.array([c.center for c in cyls]).reshape(-1, 2)
        self.cyl_radius = np.array([c.radius for c in cyls])
        self.cyl_z = np.array([(c.z_min, c.z_max) for c in cyls]).reshape(-1, 2)
        # every primitive's bounding sphere (3-D) and footprint circle (xy), for the culling,
        # and which solver (0 box, 1 sphere, 2 cylinder) and row of its arrays it is
        self._centre = np.vstack([self.box_centre, self.sphere_centre,
                                  np.column_stack([self.cyl_xy, self.cyl_z.mean(axis=1)])])
        self._radius = np.concatenate([
            np.linalg.norm(self.box_half, axis=1), self.sphere_radius,
            np.hypot(self.cyl_radius, 0.5 * (self.cyl_z[:, 1] - self.cyl_z[:, 0]))])
        self._footprint = np.concatenate([np.linalg.norm(self.box_half[:, :2], axis=1),
                                          self.sphere_radius, self.cyl_radius])
        counts = (len(boxes), len(spheres), len(cyls))
        self._kind = np.repeat(np.arange(3), counts)
        self._row = np.concatenate([np.arange(n) for n in counts])
        self._solvers = (self._boxes, self._spheres, self._cylinders)

    def cast(self, origin, directions, max_range: float) -> np.ndarray:
        """(N,) range [m] along each unit direction (N, 3) from ``origin`` (3,) [m, map] to the
        first surface, ``NO_RETURN`` (inf) when none is within ``max_range``."""
        o = np.asarray(origin, dtype=np.float64).reshape(3)
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        best = np.full(len(d), NO_RETURN)
        if self.ground:
            with np.errstate(divide='ignore'):
                t = np.where(d[:, 2] < 0.0, -o[2] / d[:, 2], np.inf)
            best = np.minimum(best, 0.0 if o[2] <= 0.0 else t)
        near = np.flatnonzero(np.linalg.norm(self._centre - o, axis=1) - self._radius
                              <= max_range)
        if len(near):
            rays, k = _pairs(d, o, self._centre[near], self._radius[near], self._footprint[near],
                             np.minimum(best, max_range))
            kind, row = self._kind[near[k]], self._row[near[k]]
            for n, solve in enumerate(self._solvers):
                sel = kind == n
                if sel.any():
                    np.minimum.at(best, rays[sel], solve(o, d[rays[sel]], row[sel]))
        for vs in self.voxel_sets:
            best = np.minimum(best, voxel_ranges(vs, o, d, max_range))
        best[best > max_range] = NO_RETURN
        return best

    def _boxes(self, o: np.ndarray, d: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Slab test of rays d (K, 3) against boxes j (K,), in each box's own frame."""
        rel = o - self.box_centre[j]
        if not self.box_yawed:
            return _entry(*_slabs(rel, d, self.box_half[j]))
        c, s = self.box_cos[j], self.box_sin[j]
        local_o = np.empty_like(rel)
        local_o[:, 0] = c * rel[:, 0] + s * rel[:, 1]
        local_o[:, 1] = c * rel[:, 1] - s * rel[:, 0]
        local_o[:, 2] = rel[:, 2]
        local_d = np.empty_like(d)
        local_d[:, 0] = c * d[:, 0] + s * d[:, 1]
        local_d[:, 1] = c * d[:, 1] - s * d[:, 0]
        local_d[:, 2] = d[:, 2]
        return _entry(*_slabs(local_o, local_d, self.box_half[j]))

    def _spheres(self, o: np.ndarray, d: np.ndarray, j: np.ndarray) -> np.ndarray:
        """|o + t d - c| = r: t = -b -+ sqrt(b^2 - (|o - c|^2 - r^2)) with b = d . (o - c)."""
        rel = o - self.sphere_centre[j]
        b = np.einsum('ij,ij->i', d, rel)
        disc = b * b - (np.einsum('ij,ij->i', rel, rel) - self.sphere_radius[j] ** 2)
        root = np.sqrt(np.maximum(disc, 0.0))
        t_in = np.where(disc >= 0.0, -b - root, np.inf)
        return _entry(t_in, np.where(disc >= 0.0, -b + root, -np.inf))

    def _cylinders(self, o: np.ndarray, d: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Side: a t^2 + 2 b t + c = 0 in xy (a = dx^2 + dy^2); caps: the slab z_min..z_max."""
        rel = o[:2] - self.cyl_xy[j]
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = d[:, 0] * rel[:, 0] + d[:, 1] * rel[:, 1]
        cc = rel[:, 0] ** 2 + rel[:, 1] ** 2 - self.cyl_radius[j] ** 2
        disc = b * b - a * cc
        root = np.sqrt(np.maximum(disc, 0.0))
        vertical = a == 0.0
        safe_a = np.where(vertical, 1.0, a)
        s0 = np.where(disc >= 0.0, (-b - root) / safe_a, np.inf)
        s1 = np.where(disc >= 0.0, (-b + root) / safe_a, -np.inf)
        s0 = np.where(vertical, np.where(cc <= 0.0, -np.inf, np.inf), s0)
        s1 = np.where(vertical, np.where(cc <= 0.0, np.inf, -np.inf), s1)
        z0, z1 = _slab(np.full(len(d), o[2]), d[:, 2], self.cyl_z[j, 0], self.cyl_z[j, 1])
        return _entry(np.maximum(s0, z0), np.minimum(s1, z1))

