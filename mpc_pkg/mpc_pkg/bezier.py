"""Bézier smoothing of planner waypoints (the paper's Eq. (1)), kept collision-free.

One Bézier of high degree through many waypoints strays far from them and can cut obstacles,
so the path is smoothed piecewise: straight pieces along the planner's free segments, and at
each interior waypoint w_i a quadratic Bézier with control polygon (a_i, w_i, b_i), where a_i
and b_i lie on the two free segments that meet at w_i. Each corner curve lies in the triangle
(a_i, w_i, b_i) (convex-hull property) and is tangent to both segments (G1 continuity). The
curve is then checked with an exact segment test on the planner's inflated map, finely
sampled; a corner that fails is tightened (a_i, b_i moved towards w_i) until it passes, which
always terminates: with zero corner distance the piece is the planner's own free polyline.

Points are in whatever frame the caller uses (the node uses map/ENU), in metres.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import comb
from typing import Callable, Optional

import numpy as np

from core_pkg.geometry.segment_check import nearest_segment

SegmentFree = Callable[[np.ndarray, np.ndarray], bool]


def bezier_points(control: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Eq. (1): P(t) = sum_i p_i B_{i,n}(t), B_{i,n}(t) = C(n,i) t^i (1-t)^(n-i); t in [0, 1]."""
    control = np.asarray(control, dtype=float)
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    n = len(control) - 1
    basis = np.hstack([comb(n, i) * t ** i * (1.0 - t) ** (n - i) for i in range(n + 1)])
    return basis @ control


def bezier_derivative(control: np.ndarray, t: np.ndarray) -> np.ndarray:
    """dP/dt: a Bézier of degree n-1 with control points n (p_{i+1} - p_i)."""
    control = np.asarray(control, dtype=float)
    n = len(control) - 1
    return bezier_points(n * np.diff(control, axis=0), t)


@dataclass(frozen=True)
class Piece:
    """One piece of the smoothed path: a Bézier control polygon (degree 1 or 2)."""

    control: np.ndarray

    @property
    def is_corner(self) -> bool:
        return len(self.control) == 3


class SmoothPath:
    """A G1-continuous chain of Bézier pieces, sampled by arc length."""

    def __init__(self, pieces: list[Piece], ds: float = 0.05) -> None:
        if not pieces:
            raise ValueError('a smooth path needs at least one piece')
        self.pieces = pieces
        pts = [pieces[0].control[:1]]
        for piece in pieces:
            length = float(np.sum(np.linalg.norm(np.diff(piece.control, axis=0), axis=1)))
            count = max(2, int(np.ceil(length / ds)) + 1)
            pts.append(bezier_points(piece.control, np.linspace(0.0, 1.0, count))[1:])
        points = np.vstack(pts)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-12])
        self.points = points[keep]                        # (M, 3) samples along the curve
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])   # arc length at each sample [m]

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def position(self, s) -> np.ndarray:
        """Point(s) at arc length s [m] (clamped to [0, length]), by linear interpolation."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.stack([np.interp(s, self.s, self.points[:, k]) for k in range(3)], axis=-1)

    def tangent(self, s) -> np.ndarray:
        """Unit tangent(s) at arc length s."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        idx = np.clip(np.searchsorted(self.s, s, side='right') - 1, 0, len(self.s) - 2)
        d = self.points[idx + 1] - self.points[idx]
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def curvature(self) -> np.ndarray:
        """Curvature [1/m] at each sample, from the turning angle between neighbouring chords."""
        d = np.diff(self.points, axis=0)
        seg = np.linalg.norm(d, axis=1)
        u = d / seg[:, None]
        cosang = np.clip(np.sum(u[1:] * u[:-1], axis=1), -1.0, 1.0)
        kappa_inner = np.arccos(cosang) / (0.5 * (seg[1:] + seg[:-1]))
        return np.concatenate([[0.0], kappa_inner, [0.0]])

    def nearest_s(self, point: np.ndarray, s_min: float = 0.0,
                  s_max: Optional[float] = None) -> float:
        """Arc length of the sample nearest to `point` within [s_min, s_max]."""
        s_max = self.length if s_max is None else s_max
        window = (self.s >= s_min - 1e-9) & (self.s <= s_max + 1e-9)
        if not np.any(window):
            return float(np.clip(s_min, 0.0, self.length))
        idx = np.flatnonzero(window)
        d = np.linalg.norm(self.points[idx] - np.asarray(point, dtype=float), axis=1)
        return float(self.s[idx[int(np.argmin(d))]])


def _corner_free(control: np.ndarray, segment_free: SegmentFree, check_step: float) -> bool:
    length = float(np.sum(np.linalg.norm(np.diff(control, axis=0), axis=1)))
    count = max(3, int(np.ceil(length / check_step)) + 1)
    samples = bezier_points(control, np.linspace(0.0, 1.0, count))
    return all(segment_free(samples[i], samples[i + 1]) for i in range(len(samples) - 1))


def join_from(position: np.ndarray, waypoints: np.ndarray,
              segment_free: Optional[SegmentFree] = None) -> np.ndarray:
    """The polyline to smooth when a path arrives while the vehicle is at `position`: from the
    position to the waypoint that ends the path segment nearest to it, then the rest.

    The planner plans from where the vehicle was; by the time the path arrives the vehicle may
    be past the first waypoints, and joining at waypoints[1] would fly it back. The shortcut is
    taken only if segment_free(position, that waypoint) holds (when a test is given); otherwise
    the path is joined at waypoints[1], its first segment, as planned.
    """
    p = np.asarray(position, dtype=float).reshape(3)
    w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    if len(w) < 2:
        return np.vstack([p, w])
    nearest, _ = nearest_segment(p, w)
    if nearest > 0 and (segment_free is None or segment_free(p, w[nearest + 1])):
        return np.vstack([p, w[nearest + 1:]])
    return np.vstack([p, w[1:]])


def smooth_waypoints(waypoints: np.ndarray, corner_distance: float = 1.5,
                     segment_free: Optional[SegmentFree] = None, check_step: float = 0.1,
                     min_corner_distance: float = 0.05, ds: float = 0.05) -> SmoothPath:
    """Round every interior corner of a free polyline with a quadratic Bézier.

    corner_distance [m]: how far before/after a waypoint the curve leaves/joins the polyline
    (at most half of each adjacent segment, so pieces never overlap). segment_free(a, b) is the
    exact line-of-sight test on the inflated map; corners whose sampled curve (every
    `check_step` m) fails it are tightened by halving, down to `min_corner_distance`, below which
    the sharp corner (the planner's free polyline) is kept.
    """
    w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(w)):
        raise ValueError('waypoints must be finite')
    keep = np.concatenate([[True], np.linalg.norm(np.diff(w, axis=0), axis=1) > 1e-9])
    w = w[keep]
    if len(w) == 1:
        return SmoothPath([Piece(np.vstack([w[0], w[0]]))], ds)
    seg_len = np.linalg.norm(np.diff(w, axis=0), axis=1)
    pieces: list[Piece] = []
    start = w[0]
    for i in range(1, len(w) - 1):
        u_in = (w[i] - w[i - 1]) / seg_len[i - 1]
        u_out = (w[i + 1] - w[i]) / seg_len[i]
        d = min(corner_distance, 0.5 * seg_len[i - 1], 0.5 * seg_len[i])
        corner = None
        if np.dot(u_in, u_out) < 1.0 - 1e-12:          # a real corner, not a collinear point
            while d >= min_corner_distance:
                control = np.vstack([w[i] - d * u_in, w[i], w[i] + d * u_out])
                if segment_free is None or _corner_free(control, segment_free, check_step):
                    corner = control
                    break
                d *= 0.5
        if corner is None:
            pieces.append(Piece(np.vstack([start, w[i]])))
            start = w[i]
        else:
            pieces.append(Piece(np.vstack([start, corner[0]])))
            pieces.append(Piece(corner))
            start = corner[2]
    pieces.append(Piece(np.vstack([start, w[-1]])))
    pieces = [p for p in pieces
              if p.is_corner or np.linalg.norm(p.control[1] - p.control[0]) > 1e-12]
    return SmoothPath(pieces, ds)
