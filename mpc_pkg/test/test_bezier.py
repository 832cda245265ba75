"""Bézier (Eq. (1)) properties and the collision-free piecewise smoothing."""
import math

import numpy as np
import pytest

from mpc_pkg.bezier import bezier_derivative, bezier_points, join_from, smooth_waypoints

rng = np.random.default_rng(0)


@pytest.mark.parametrize('degree', [1, 2, 3, 5, 8])
def test_endpoints_and_end_tangents(degree):
    p = rng.normal(size=(degree + 1, 3))
    ends = bezier_points(p, [0.0, 1.0])
    assert ends[0] == pytest.approx(p[0]) and ends[1] == pytest.approx(p[-1])
    d = bezier_derivative(p, [0.0, 1.0])
    assert d[0] == pytest.approx(degree * (p[1] - p[0]))
    assert d[1] == pytest.approx(degree * (p[-1] - p[-2]))


def test_bernstein_sum_matches_de_casteljau():
    p = rng.normal(size=(6, 3))
    for t in np.linspace(0, 1, 11):
        q = p.copy()
        while len(q) > 1:                   # de Casteljau, an independent evaluation
            q = (1 - t) * q[:-1] + t * q[1:]
        assert bezier_points(p, [t])[0] == pytest.approx(q[0])


def test_convex_hull_property_in_2d():
    """Every curve point is a convex combination of the control points (checked exactly in 2D:
    inside the convex polygon of the control points)."""
    p = rng.uniform(-1, 1, size=(5, 3))
    p[:, 2] = 0.0
    pts = bezier_points(p, np.linspace(0, 1, 200))[:, :2]
    hull = _convex_hull_2d(p[:, :2])
    for q in pts:
        for a, b in zip(hull, np.roll(hull, -1, axis=0)):
            cross = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
            assert cross >= -1e-12


def _convex_hull_2d(points):
    pts = sorted(map(tuple, points))
    def half(seq):
        out = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out[:-1]
    return np.array(half(pts) + half(pts[::-1]))     # counter-clockwise


def test_smoothing_keeps_ends_and_is_tangent_continuous():
    w = np.array([[0, 0, 1], [5, 0, 1], [5, 5, 3], [10, 5, 3.0]])
    path = smooth_waypoints(w, corner_distance=1.5)
    assert path.points[0] == pytest.approx(w[0]) and path.points[-1] == pytest.approx(w[-1])
    assert path.length < np.sum(np.linalg.norm(np.diff(w, axis=0), axis=1))   # corners cut
    assert path.length > np.linalg.norm(w[-1] - w[0])
    d = np.diff(path.points, axis=0)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    assert np.min(np.sum(u[1:] * u[:-1], axis=1)) > math.cos(math.radians(10))   # no kinks
    # Each corner piece lies in its triangle: never farther from the polyline corner than d.
    corners = [p for p in path.pieces if p.is_corner]
    assert len(corners) == 2
    for c in corners:
        assert np.linalg.norm(c.control[0] - c.control[1]) == pytest.approx(1.5)


def test_corner_that_would_hit_an_obstacle_is_tightened():
    """An obstacle sits inside the corner: the curve avoids it, tightening the corner."""
    w = np.array([[0, 0, 0], [4, 0, 0], [4, 4, 0.0]])
    obstacle, radius = np.array([3.5, 0.5, 0.0]), 0.3

    def free(a, b):
        t = np.clip(np.dot(obstacle - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0, 1)
        return np.linalg.norm(a + t * (b - a) - obstacle) > radius

    assert free(w[0], w[1]) and free(w[1], w[2])
    loose = smooth_waypoints(w, corner_distance=2.0)
    assert not all(free(a, b) for a, b in zip(loose.points[:-1], loose.points[1:]))
    tight = smooth_waypoints(w, corner_distance=2.0, segment_free=free, check_step=0.02)
    assert all(free(a, b) for a, b in zip(tight.points[:-1], tight.points[1:]))
    assert tight.pieces[1].is_corner
    assert np.linalg.norm(tight.pieces[1].control[0] - w[1]) < 2.0


def test_blocked_corner_falls_back_to_the_free_polyline():
    w = np.array([[0, 0, 0], [4, 0, 0], [4, 4, 0.0]])

    def free(a, b):            # only the two planner segments themselves are free
        return any(np.allclose(np.cross(b - a, seg_b - seg_a), 0) and
                   np.allclose(np.cross(a - seg_a, seg_b - seg_a), 0)
                   for seg_a, seg_b in ((w[0], w[1]), (w[1], w[2])))

    path = smooth_waypoints(w, corner_distance=2.0, segment_free=free)
    assert not any(p.is_corner for p in path.pieces)
    assert path.length == pytest.approx(8.0)


def test_degenerate_inputs():
    single = smooth_waypoints(np.array([[1.0, 2.0, 3.0]]))
    assert single.length == 0.0
    line = smooth_waypoints(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]))
    assert line.length == pytest.approx(2.0)
    with pytest.raises(ValueError):
        smooth_waypoints(np.array([[0, 0, 0], [np.nan, 0, 0]]))


def test_new_path_joins_ahead_of_the_vehicle_not_behind():
    # the planner planned from (0, 0, 0); the vehicle is now 0.1 m beside the second segment
    waypoints = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [5.0, 0.0, 0.0], [5.0, 4.0, 0.0]])
    here = np.array([3.0, 0.1, 0.0])
    np.testing.assert_allclose(join_from(here, waypoints), [here, [5, 0, 0], [5, 4, 0]])
    # on the first segment: joined at waypoints[1], as planned
    early = np.array([0.5, 0.1, 0.0])
    np.testing.assert_allclose(join_from(early, waypoints), [early, *waypoints[1:]])
    # past the end: straight to the goal
    np.testing.assert_allclose(join_from([5.2, 4.5, 0.0], waypoints), [[5.2, 4.5, 0], [5, 4, 0]])
    # a blocked shortcut keeps the planned first segment
    blocked = join_from(here, waypoints, segment_free=lambda a, b: False)
    np.testing.assert_allclose(blocked, [here, *waypoints[1:]])
    checked = []
    join_from(here, waypoints, segment_free=lambda a, b: checked.append((a, b)) or True)
    np.testing.assert_allclose(checked[0][1], [5, 0, 0])      # the shortcut was tested
    # degenerate: a single waypoint
    np.testing.assert_allclose(join_from(here, waypoints[:1]), [here, [0, 0, 0]])
