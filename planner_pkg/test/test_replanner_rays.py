"""The Replanner with map_update rays: synthetic first-surface scans (exact ray-box hits,
computed here) make the map clear a stray return and an obstacle that moved, and the planner
replans through the freed space."""
from dataclasses import replace

import numpy as np

from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import SHORTCUT_SCANS, Code, Replanner

# known_radius 0: these scans have gaps next to the start (its own tests are the last ones)
RAYS = replace(PlannerParameters(), map_update='rays', plan_without_map=True, known_radius=0.0)


def first_hits(origin, boxes, r_max=20.0, n_az=180, n_el=31, el_max=45.0):
    """Returns of a scanner at `origin`: for rays over azimuth 360 deg x elevation -el_max..
    el_max deg, the nearest intersection with the axis-aligned boxes (lo, hi) and the ground
    z = 0 within r_max (slab test)."""
    az = np.linspace(0, 2 * np.pi, n_az, endpoint=False)
    el = np.radians(np.linspace(-el_max, el_max, n_el))
    az, el = np.meshgrid(az, el)
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    t = np.full(len(d), np.inf)
    with np.errstate(divide='ignore', invalid='ignore'):
        down = d[:, 2] < 0
        t[down] = -origin[2] / d[down, 2]
        for lo, hi in boxes:
            t0, t1 = (np.asarray(lo) - origin) / d, (np.asarray(hi) - origin) / d
            near = np.nanmax(np.minimum(t0, t1), axis=1)
            far = np.nanmin(np.maximum(t0, t1), axis=1)
            hit = (near <= far) & (near > 0)
            t = np.where(hit & (near < t), near, t)
    keep = t <= r_max
    return origin + t[keep, None] * d[keep]


def length(path):
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def test_a_lone_return_is_dropped_by_the_outlier_filter():
    r = Replanner(RAYS)                                   # min_neighbours 1
    start = np.array([2.0, 10.0, 3.0])
    r.set_position(start)
    r.set_goal(np.array([18.0, 10.0, 3.0]))
    assert len(r.step()[0].waypoints) == 2
    r.add_sensed_points(np.array([[10.0, 10.0, 3.0]]), start)
    assert r.step() == [] and r.occupied_voxels == 0
    r.add_sensed_points(np.array([[10.0, 10.0, 3.0], [10.1, 10.2, 3.0]]), start)   # two: kept
    assert [o.code for o in r.step()][0] == Code.PATH_BLOCKED


def test_a_stray_return_blocks_then_clears_and_the_straight_route_comes_back():
    # no outlier filter (it would drop the lone return); the detour is only 0.1 m longer
    r = Replanner(replace(RAYS, shortcut_gain=0.05, min_neighbours=0))
    start, goal = np.array([2.0, 10.0, 3.0]), np.array([18.0, 10.0, 3.0])
    wall = ([21.0, 0.0, 0.0], [22.0, 20.0, 8.0])
    r.set_position(start)
    r.add_sensed_points(first_hits(start, [wall]), start)
    r.set_goal(goal)
    out = r.step()
    assert out[0].ok and len(out[0].waypoints) == 2               # straight: nothing between
    stray = np.array([[10.0, 10.0, 3.0]])
    r.add_sensed_points(stray, start)                             # one outlier on the path
    out = r.step()
    assert [o.code for o in out] == [Code.PATH_BLOCKED, Code.SUCCESS]
    assert len(out[1].waypoints) > 2 and length(out[1].waypoints) > 16.05   # around it
    # the next scans see through it: cleared after two, and the straight route is flown again
    flown = None
    for k in range(2 * SHORTCUT_SCANS):
        r.add_sensed_points(first_hits(start, [wall]), start)
        for o in r.step():
            flown = o if o.waypoints is not None else flown
        if flown is not None:
            break
    assert not r.obstacle_map().log_odds.occupied()[
        tuple(np.floor((stray[0] - r.obstacle_map().origin) / 0.25).astype(int))]
    assert flown is not None and flown.ok and 'shorter route' in flown.message
    assert len(flown.waypoints) == 2 and length(flown.waypoints) == 16.0


def test_an_obstacle_that_moved_is_cleared_and_the_freed_space_used():
    r = Replanner(RAYS)
    start, goal = np.array([2.0, 10.0, 3.0]), np.array([18.0, 10.0, 3.0])
    box = ([8.0, 6.0, 0.0], [10.0, 14.0, 8.0])               # across the straight line
    back = ([21.0, 0.0, 0.0], [22.0, 20.0, 8.0])
    r.set_position(start)
    for _ in range(10):                                        # saturated at the upper clamp
        r.add_sensed_points(first_hits(start, [box, back]), start)
    r.set_goal(goal)
    first = r.step()[0]
    assert first.ok and length(first.waypoints) > 17.0        # around the box
    moved = ([8.0, 26.0, 0.0], [10.0, 34.0, 8.0])             # teleported 20 m aside
    flown, scans = None, 0
    while flown is None and scans < 40:
        r.add_sensed_points(first_hits(start, [moved, back], n_az=720, n_el=121), start)
        scans += 1
        flown = next((o for o in r.step() if o.waypoints is not None), None)
    m = r.obstacle_map()
    lo = np.floor((np.array(box[0]) - m.origin) / 0.25).astype(int)
    hi = np.floor((np.array(box[1]) - m.origin) / 0.25).astype(int) - 1
    # the face the sensor saw through (x = 8; rays within r_max 20 m of the back wall reach
    # |dy|, |dz| < 1.25 m there) is gone; 5 scans clear a saturated voxel (the clamps)
    face = m.log_odds.occupied()[lo[0], lo[1]:hi[1], 1:hi[2]]
    assert face.any()                                          # the rest of the old face stays
    c = np.floor((np.array([8.0, 10.0, 3.0]) - m.origin) / 0.25).astype(int)
    assert not m.log_odds.occupied()[c[0], c[1] - 5:c[1] + 6, c[2] - 5:c[2] + 6].any()
    assert 5 <= scans <= 5 + SHORTCUT_SCANS
    assert flown.ok and len(flown.waypoints) == 2 and length(flown.waypoints) == 16.0
    assert r.occupied_voxels > 0 and r.map_bytes > 0


def test_a_new_obstacle_on_the_path_replans_around_it():
    r = Replanner(RAYS)
    start, goal = np.array([2.0, 10.0, 3.0]), np.array([18.0, 10.0, 3.0])
    back = ([21.0, 0.0, 0.0], [22.0, 20.0, 8.0])
    r.set_position(start)
    r.add_sensed_points(first_hits(start, [back]), start)
    r.set_goal(goal)
    assert len(r.step()[0].waypoints) == 2
    box = ([9.0, 9.0, 0.0], [10.0, 11.0, 5.0])
    r.add_sensed_points(first_hits(start, [box, back]), start)
    out = r.step()
    assert [o.code for o in out] == [Code.PATH_BLOCKED, Code.SUCCESS]
    assert r.obstacle_map().path_free(out[1].waypoints)


def test_unknown_space_occupied_plans_only_through_what_rays_saw():
    r = Replanner(replace(RAYS, unknown_space='occupied', ground_is_obstacle=False))
    start, goal = np.array([2.0, 10.0, 3.0]), np.array([12.0, 10.0, 3.0])
    r.set_position(start)
    r.set_goal(goal)
    r.add_sensed_points(np.array([[2.0, 10.0, 2.9]]), start)   # seen: a tiny patch only
    assert not r.step()[0].ok
    # a scan whose rays pass through the corridor to a wall behind the goal
    r.add_sensed_points(first_hits(start, [([15.0, 0.0, 0.0], [16.0, 20.0, 8.0])], n_az=720,
                                   n_el=121), start)
    r.set_goal(goal)
    assert r.step()[0].ok


def test_a_query_beyond_the_box_plans_on_the_rays_and_leaves_the_log_odds_as_they_were():
    """compute_path_to_pose with rays: the query's map carries the sensed wall (its path goes
    around it), while the flight's map, its box and its log-odds stay exactly as they were."""
    r = Replanner(RAYS)
    start = np.array([2.0, 10.0, 3.0])
    wall = ([10.0, 4.0, 0.0], [11.0, 16.0, 8.0])
    r.set_position(start)
    r.set_goal(np.array([6.0, 10.0, 3.0]))
    r.add_sensed_points(first_hits(start, [wall]), start)
    assert r.step()[0].ok
    flight, log_odds = r.map, r.memory._log_odds
    values, box = log_odds.log_odds.copy(), (flight.bounds_min.copy(), flight.bounds_max.copy())
    goal = np.array([40.0, 10.0, 3.0])                   # beyond the flight's box
    assert not flight.contains_points(goal[None])[0]
    out = r.plan_query(start, goal, 'a_star')
    assert out.ok and np.allclose(out.waypoints[-1], goal)
    assert out.grid.occupied[tuple(out.grid.world_to_cell(np.array([[10.5, 10.0, 3.0]]))[0])]
    assert length(out.waypoints) > 38.0 + 1e-6          # around the wall, not through it
    assert r.map is flight and r.memory._log_odds is log_odds
    assert np.array_equal(log_odds.log_odds, values)
    assert np.array_equal(flight.bounds_min, box[0]) and np.array_equal(flight.bounds_max, box[1])


def test_unseen_voxels_next_to_the_vehicle_block_the_plan():
    """known_radius (city, LiDAR, no map): after one scan of a +-15 deg fan the goal lies
    steeply above, a tall wall 1.2 m aside, seen only in the band of the fan. With 1.5 m no
    path point within 1.5 m of the start lies in a blind voxel (never observed, within 1.5 m
    of a return: the wall above and below the band); with 0 the straight climb runs through
    them."""
    start, goal = np.array([2.1, 10.1, 3.1]), np.array([6.1, 10.1, 9.1])
    wall = ([-5.0, 11.3, 0.0], [12.0, 12.3, 14.0])

    def blind_near_start(known_radius):
        r = Replanner(replace(RAYS, known_radius=known_radius))
        r.set_position(start)
        r.add_sensed_points(first_hits(start, [wall], n_az=720, n_el=61, el_max=15.0), start)
        r.set_goal(goal)
        path = r.step()[0].waypoints
        m = r.obstacle_map()
        pts = np.vstack([a + np.linspace(0, 1, 200)[:, None] * (b - a)
                         for a, b in zip(path[:-1], path[1:])])
        pts = pts[np.linalg.norm(pts - start, axis=1) <= 1.5]
        idx = np.floor((pts - m.origin) / m.resolution).astype(int)
        idx = idx[~np.all(idx == np.floor((start - m.origin) / m.resolution), axis=1)]
        returns = m.origin + (np.argwhere(m.log_odds.occupied()) + 0.5) * m.resolution
        centres = m.origin + (idx + 0.5) * m.resolution
        near = (np.linalg.norm(centres[:, None] - returns[None], axis=2) <= 1.5).any(axis=1)
        unseen = ~m.log_odds.known()[tuple(idx.T)]
        return int(np.count_nonzero(unseen & near)), len(idx)

    blind, near = blind_near_start(1.5)
    assert near > 0 and blind == 0
    blind, near = blind_near_start(0.0)
    assert blind > 0


def test_open_space_without_returns_is_no_blind_zone():
    """Flight 181 of paper_density: rays without a return observe nothing, so in open space
    nearly all of the ball of known_radius is never observed; blocking it made each plan leave
    through the few voxels the rays to a column had seen (up, down, toward the column), and
    the newly seen column blocked it again. The blind zone is only where a return is within
    known_radius: with a lone column 2 m aside, the path to a goal 10 m ahead is straight."""
    start, goal = np.array([2.1, 10.1, 3.1]), np.array([12.1, 10.1, 3.1])
    column = ([1.6, 12.1, 0.0], [2.6, 13.1, 8.0])
    r = Replanner(replace(RAYS, known_radius=1.5))
    r.set_position(start)
    r.add_sensed_points(first_hits(start, [column], n_az=720, n_el=61, el_max=15.0), start)
    r.set_goal(goal)
    out = r.step()[0]
    assert out.code == Code.SUCCESS and 'blind zone' not in out.message
    assert len(out.waypoints) == 2 and np.isclose(length(out.waypoints), 10.0)


def test_a_goal_in_the_blind_zone_is_planned_through_it_and_said_so():
    """Flight 353 of paper_density hovered after NO_PATH at step 0: no path avoided its blind
    zone. The zone is a preference: here the goal, 1 m above the start, lies in it (never
    observed, 1.46 m from the returns of a wall 1.2 m ahead, so within known_radius of both);
    without a path around it the plan goes through it and the message says so."""
    start, goal = np.array([2.1, 10.1, 3.1]), np.array([2.1, 10.1, 4.1])
    wall = ([3.3, 0.0, 0.0], [4.3, 20.0, 12.0])
    r = Replanner(replace(RAYS, known_radius=1.5, snap_radius=0.0))
    r.set_position(start)
    r.add_sensed_points(first_hits(start, [wall], n_az=720, n_el=61, el_max=15.0), start)
    m = r.obstacle_map()
    cell = tuple(np.floor((goal - m.origin) / m.resolution).astype(int))
    assert not m.log_odds.known()[cell] and not m.inflated().occupied[cell]
    r.set_goal(goal)
    out = r.step()[0]
    assert out.ok and 'through the blind zone' in out.message
    assert len(out.waypoints) == 2 and np.isclose(length(out.waypoints), 1.0)


def test_a_failed_plan_is_retried_when_the_map_changes():
    """A vehicle that found no path hovers while scans come in: once they clear a way (here
    the east wall of the room around it, gone), the goal is planned again without a new goal
    (SHORTCUT_SCANS scans after the change at most)."""
    start, goal = np.array([5.0, 10.0, 3.0]), np.array([18.0, 10.0, 3.0])
    room = [([2.5, 7.5, 0.0], [3.0, 12.5, 6.5]), ([2.5, 7.5, 0.0], [7.5, 8.0, 6.5]),
            ([2.5, 12.0, 0.0], [7.5, 12.5, 6.5]), ([2.5, 7.5, 6.0], [7.5, 12.5, 6.5])]
    east = ([7.0, 7.5, 0.0], [7.5, 12.5, 6.5])
    back = ([21.0, 0.0, 0.0], [22.0, 20.0, 8.0])
    r = Replanner(RAYS)
    r.set_position(start)
    for _ in range(10):
        r.add_sensed_points(first_hits(start, room + [east], n_el=61, el_max=89.0), start)
    r.set_goal(goal)
    first = r.step()[0]
    assert not first.ok and first.waypoints is None
    flown, scans = None, 0
    while flown is None and scans < 40:
        r.add_sensed_points(first_hits(start, room + [back], n_az=720, n_el=121, el_max=89.0),
                            start)
        scans += 1
        flown = next((o for o in r.step() if o.waypoints is not None), None)
    assert flown is not None and flown.ok and scans <= 5 + SHORTCUT_SCANS
    assert r.obstacle_map().path_free(flown.waypoints)
